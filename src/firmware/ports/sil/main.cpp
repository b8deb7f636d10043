// ropegrip-sil: the virtual gripper. The firmware core and its serial link,
// unchanged, against the digital twin in one process, speaking the protocol
// on a pseudo-terminal (which the studio opens like the board's USB serial
// port) or on stdin/stdout; in real time or as fast as the reader allows.
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <exception>
#include <fstream>
#include <iterator>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "ropegrip/firmware/core/core_link.hpp"
#include "ropegrip/firmware/core/gripper_core.hpp"
#include "ropegrip/firmware/default_tables.hpp"
#include "ropegrip/firmware/ports/sil/fd_serial.hpp"
#include "ropegrip/firmware/ports/sil/twin_hal.hpp"
#include "ropegrip/sensing/offline/table_generator.hpp"

namespace {

using namespace ropegrip;
namespace fw = ropegrip::firmware;

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

struct Options {
  std::string config_path;
  std::string tables_path;
  twin::GraspCase grasp;
  bool pty = false;
  bool stdio = false;
  bool fast = false;
  int telemetry_every = 10;
  long start_closed_microsteps = 400;
  long heartbeat_ms = -1;  // < 0: the core's default in real time, off when fast
  double max_seconds = 0.0;
};

class RamTableStore : public fw::core::TableStore {
 public:
  virtual ~RamTableStore() = default;
  std::size_t capacity() const override { return bytes_.size(); }
  bool begin(std::size_t total_bytes) override {
    committed_ = false;
    return total_bytes <= bytes_.size();
  }
  bool write(std::size_t offset, const std::uint8_t* data, std::size_t size) override {
    if (offset > bytes_.size() || size > bytes_.size() - offset) return false;
    std::copy(data, data + size, bytes_.begin() + static_cast<std::ptrdiff_t>(offset));
    return true;
  }
  bool finish() override { return true; }
  bool commit() override { return committed_ = true; }
  bool committed() const override { return committed_; }
  const std::uint8_t* data() const override { return bytes_.data(); }

 private:
  std::vector<std::uint8_t> bytes_ = std::vector<std::uint8_t>(16384);
  bool committed_ = false;
};

// The tables the virtual board boots with: a blob file, the config's
// (generated now), or the committed defaults of the paper preset.
sensing::SensingTables boot_tables(const Options& o, const model::GripperConfig& config) {
  sensing::SensingTables t;
  if (!o.tables_path.empty()) {
    std::ifstream in(o.tables_path, std::ios::binary);
    if (!in) throw std::invalid_argument("--tables " + o.tables_path + ": cannot read the file");
    const std::vector<std::uint8_t> blob{std::istreambuf_iterator<char>(in),
                                         std::istreambuf_iterator<char>()};
    const sensing::TablesCheck c = sensing::parse_tables(blob.data(), blob.size(), &t);
    if (c.status != sensing::TablesStatus::kOk) {
      throw std::invalid_argument("--tables " + o.tables_path +
                                  ": not a valid sensing-table blob (" +
                                  sensing::to_string(c.status) +
                                  (c.field[0] ? std::string(", field ") + c.field : "") + ")");
    }
    return t;
  }
  if (o.config_path.empty()) return fw::kDefaultTables;
  std::fprintf(stderr, "ropegrip-sil: building the sensing tables of %s\n", o.config_path.c_str());
  return sensing::build_sensing_tables(config);
}

void sleep_until(const timespec& deadline) {
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &deadline, nullptr) == EINTR && !g_stop) {
  }
}

timespec add_ns(timespec t, long long ns) {
  const long long total = t.tv_nsec + ns;
  t.tv_sec += static_cast<time_t>(total / 1000000000LL);
  t.tv_nsec = static_cast<long>(total % 1000000000LL);
  return t;
}

int run(const Options& o) {
  const model::GripperConfig config = o.config_path.empty()
                                          ? model::load_preset("paper")
                                          : model::load_gripper_config(o.config_path);
  sensing::SensingTables active = boot_tables(o, config);
  sensing::SensingTables staging;
  RamTableStore store;

  fw::sil::TwinHal hal(config, o.grasp, o.start_closed_microsteps);
  fw::core::CoreParams params = fw::sil::core_params(config);
  if (o.heartbeat_ms >= 0) {
    params.heartbeat_timeout_ms = static_cast<std::uint32_t>(o.heartbeat_ms);
  } else if (o.fast) {
    params.heartbeat_timeout_ms = 0;  // virtual time outruns the host's wall clock
  }

  fw::sil::Pty pty;
  int in_fd = 0;
  int out_fd = 1;
  if (o.pty) {
    pty = fw::sil::open_raw_pty();
    in_fd = out_fd = pty.master_fd;
  }
  fw::sil::FdSerialPort port(in_fd, out_fd, o.fast);
  port.set_abort_flag(&g_stop);  // SIGTERM ends a wait for a reader that went away
  fw::core::GripperCore core(hal, params);
  fw::core::CoreLink link(core, port, static_cast<std::uint16_t>(o.telemetry_every),
                          fw::core::TableUpload{&store, &staging, &active});
  if (o.pty) {
    std::printf("pty: %s\n", pty.slave_path.c_str());
    std::fflush(stdout);
  }
  std::fprintf(stderr, "ropegrip-sil: D = %.1f mm, first contact at node %d, seed %llu, %s\n",
               o.grasp.diameter_mm, o.grasp.contact_node,
               static_cast<unsigned long long>(o.grasp.seed),
               o.fast ? "as fast as the reader allows" : "real time");

  core.boot(active);
  const long long period_ns = std::llround(hal.control_period_s() * 1e9);
  const std::uint64_t max_ticks =
      o.max_seconds > 0.0
          ? static_cast<std::uint64_t>(std::llround(o.max_seconds / hal.control_period_s()))
          : 0;
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  while (!g_stop && (max_ticks == 0 || hal.tick() < max_ticks)) {
    link.poll(1 << 16);
    core.tick();
    const std::uint32_t now = hal.now_us();
    if (link.after_tick(now)) link.send(hal.truth(now));
    if (!port.flush()) {
      std::fprintf(stderr, "ropegrip-sil: the serial line closed\n");
      break;
    }
    if (!o.pty && port.input_closed()) break;  // stdin ended
    hal.advance_clock();
    if (!o.fast) {
      next = add_ns(next, period_ns);
      sleep_until(next);
    } else {
      const fw::core::State s = core.state();
      const bool waiting = s == fw::core::State::kIdle || s == fw::core::State::kHolding ||
                           s == fw::core::State::kFault;
      // Nothing moves until the host says so: wait for it at the real-time pace.
      if (waiting) (void)port.wait_for_input(static_cast<int>(period_ns / 1000000));
    }
  }
  const auto& c = link.counters();
  std::fprintf(stderr,
               "ropegrip-sil: %llu ticks (%.3f s), state %s; rx %llu bytes, %u frames, %u "
               "errors; tx %llu bytes, %llu frames dropped\n",
               static_cast<unsigned long long>(hal.tick()),
               static_cast<double>(hal.tick()) * hal.control_period_s(),
               fw::core::to_string(core.state()), static_cast<unsigned long long>(port.bytes_in()),
               static_cast<unsigned>(c.frames), static_cast<unsigned>(c.errors()),
               static_cast<unsigned long long>(port.bytes_out()),
               static_cast<unsigned long long>(port.dropped_frames()));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "ropegrip-sil: the virtual gripper (firmware core + digital twin) on a pty or stdio"};
  Options o;
  o.grasp.diameter_mm = 90.0;
  o.grasp.contact_node = 13;
  auto* config = app.add_option("--config", o.config_path, "gripper configuration (TOML)");
  app.add_option("--tables", o.tables_path,
                 "sensing-table blob to boot with (default: generated from the config)")
      ->excludes(config);
  app.add_option("--diameter-mm", o.grasp.diameter_mm, "object diameter")
      ->check(CLI::PositiveNumber);
  app.add_option("--contact-node", o.grasp.contact_node, "node of first contact (10 … 16)");
  app.add_option("--seed", o.grasp.seed, "seed of the twin's spreads and noise");
  app.add_option("--modulus-error", o.grasp.modulus_error,
                 "twin TPU stiffer than the config by this fraction")
      ->check(CLI::Range(-0.9, 10.0));
  app.add_option("--object-stiffness-n-per-mm", o.grasp.object_stiffness_n_per_mm,
                 "compliant object (default: rigid)")
      ->check(CLI::NonNegativeNumber);
  auto* pty = app.add_flag("--pty", o.pty, "serve on a new pseudo-terminal (prints 'pty: PATH')");
  auto* stdio = app.add_flag("--stdio", o.stdio, "serve on stdin/stdout (logs on stderr)");
  pty->excludes(stdio);
  app.add_flag("--fast", o.fast,
               "no real-time pacing while the drive moves (heartbeat off unless --heartbeat-ms)");
  app.add_option("--telemetry-every", o.telemetry_every, "telemetry period in control ticks")
      ->check(CLI::Range(0, 65535));
  app.add_option("--start-closed-microsteps", o.start_closed_microsteps,
                 "how far short of the open-limit switch the gripper boots")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--heartbeat-ms", o.heartbeat_ms, "link-lost timeout (0 off)")
      ->check(CLI::Range(0L, 600000L));
  app.add_option("--max-seconds", o.max_seconds, "stop after this much virtual time (0: never)")
      ->check(CLI::NonNegativeNumber);
  CLI11_PARSE(app, argc, argv);
  if (!o.pty && !o.stdio) {
    std::fprintf(stderr, "ropegrip-sil: choose --pty or --stdio\n");
    return 2;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGPIPE, SIG_IGN);
  try {
    return run(o);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "ropegrip-sil: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ropegrip-sil: %s\n", e.what());
    return 3;
  }
}
