// A solver thread that cannot start: the twin is refused with a clear
// error naming the thread, the threads already started are joined (else
// std::thread's destructor would terminate the process), and the next twin
// starts normally (src/twin/gripper_twin.cpp, FingerWorkers).
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "ropegrip/model/gripper_config.hpp"
#include "ropegrip/twin/gripper_twin.hpp"
#include "thread_start_fault.hpp"

namespace ropegrip::twin {
namespace {

model::GripperConfig paper() {
  return model::load_preset("paper");
}

std::string failure_of(int threads, int successful_starts) {
  GraspCase g;
  g.diameter_mm = 90.0;
  g.contact_node = 13;
  test::fail_thread_starts_after(successful_starts);
  std::string what;
  try {
    GripperTwin twin(paper(), g, threads);
  } catch (const std::runtime_error& e) {
    what = e.what();
  }
  test::fail_thread_starts_after(-1);
  return what;
}

TEST(SolverThreads, AThreadThatCannotStartIsNamedAndTheStartedOnesAreJoined) {
  const std::string second = failure_of(3, 1);  // worker 1 starts, worker 2 does not
  EXPECT_NE(second.find("could not start solver thread 3 of 3"), std::string::npos) << second;
  EXPECT_NE(second.find("expected fewer solver threads"), std::string::npos) << second;
  const std::string first = failure_of(2, 0);
  EXPECT_NE(first.find("could not start solver thread 2 of 2"), std::string::npos) << first;
  // One solver thread starts none: nothing to fail.
  EXPECT_EQ(failure_of(1, 0), "");
  // Starts work again: a two-thread grasp runs to its force.
  GraspCase g;
  g.diameter_mm = 90.0;
  g.contact_node = 11;
  const GraspRun run = simulate_grasp(paper(), g, 2);
  EXPECT_GE(run.force_reached_tick, 0);
}

}  // namespace
}  // namespace ropegrip::twin
