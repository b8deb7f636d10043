// ropegrip-qemu-run: the emulated run (issue 6 item 2, docs/qemu.md). Starts
// qemu-system-arm with ropegrip-qemu.elf, runs the plant (the twin) and the
// host in lock-step with it over the hil_* messages, runs the same cases
// through the SIL in-process, and compares: events, per-tick force
// estimates, final state. Cases: a 10 N force-limit grasp, a stuck sensor
// stream, a lost link. Prints the image's instructions per sensing update,
// its sizes and the run times. Exit code 0 all passed, 1 a check or the
// comparison failed, 2 bad usage, 3 the harness could not run a case.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "ropegrip/firmware/default_tables.hpp"
#include "ropegrip/firmware/ports/qemu/count_histogram.hpp"
#include "ropegrip/firmware/ports/qemu/harness.hpp"
#include "ropegrip/firmware/ports/qemu/hil_firmware.hpp"
#include "ropegrip/firmware/ports/qemu/qemu_process.hpp"
#include "ropegrip/firmware/ports/sil/twin_hal.hpp"
#include "ropegrip/model/drive_train.hpp"
#include "ropegrip/model/gripper_config.hpp"

namespace {

using namespace ropegrip;
namespace fw = ropegrip::firmware;
namespace h = ropegrip::firmware::qemu::harness;

struct Options {
  std::string elf;
  std::string qemu = "qemu-system-arm";
  std::string firmware = "qemu";
  std::string cases = "all";
  double timeout_s = 300.0;
  twin::GraspCase grasp;
  long start_closed_microsteps = 400;
  float force_limit_n = 10.0f;
  int hold_ticks = 300;
  h::Tolerances tolerances;
  long max_median_instructions = 0;
  std::string csv;
  bool verbose = false;
};

// "ropegrip-qemu: stats k=v k=v" lines of the image's console.
std::map<std::string, long> parse_stats(const std::string& console) {
  std::map<std::string, long> stats;
  std::istringstream in(console);
  std::string line;
  const std::string tag = "ropegrip-qemu: stats ";
  while (std::getline(in, line)) {
    const std::size_t at = line.find(tag);
    if (at == std::string::npos) continue;
    std::istringstream words(line.substr(at + tag.size()));
    std::string word;
    while (words >> word) {
      const std::size_t eq = word.find('=');
      if (eq == std::string::npos) continue;
      stats[word.substr(0, eq)] = std::strtol(word.c_str() + eq + 1, nullptr, 10);
    }
  }
  return stats;
}

const char* exit_meaning(int code) {
  switch (code) {
    case 0:
      return "ok";
    case 2:
      return "no sensor sample came";
    case 3:
      return "CPU fault, unexpected interrupt or pure virtual call";
    case 4:
      return "stack exhausted";
    case 5:
      return "bytes or frames lost on the UART or the link";
    case 6:
      return "UART setup failed";
    default:
      return "unexpected exit code";
  }
}

void write_csv(const std::string& path, const h::RunLog& a, const h::RunLog& b) {
  std::ofstream out(path);
  if (!out) throw std::invalid_argument("--csv " + path + ": cannot write the file");
  out << "time_s,state_" << a.device << ",state_" << b.device;
  for (int i = 0; i < 3; ++i)
    out << ",force" << i << "_" << a.device << "_n,force" << i << "_" << b.device << "_n";
  out << ",plant_microsteps_" << a.device << ",plant_microsteps_" << b.device << "\n";
  out.precision(9);
  const std::size_t n = std::min(a.ticks.size(), b.ticks.size());
  for (std::size_t k = 0; k < n; ++k) {
    const h::TickLog &x = a.ticks[k], &y = b.ticks[k];
    out << x.time_us * 1e-6 << "," << static_cast<int>(x.telemetry.state) << ","
        << static_cast<int>(y.telemetry.state);
    for (std::size_t i = 0; i < 3; ++i)
      out << "," << x.telemetry.fingers[i].force_n << "," << y.telemetry.fingers[i].force_n;
    out << "," << x.plant_microsteps << "," << y.plant_microsteps << "\n";
  }
}

struct CaseResult {
  std::vector<std::string> failures;
};

CaseResult run_one(const Options& o, h::CaseKind kind, const model::GripperConfig& config,
                   h::Clock::time_point hard) {
  CaseResult result;
  h::CaseSpec spec;
  spec.kind = kind;
  spec.grasp = o.grasp;
  spec.start_closed_microsteps = o.start_closed_microsteps;
  spec.force_limit_n = o.force_limit_n;
  spec.hold_ticks = o.hold_ticks;
  h::ExpectedParams expected;
  expected.core = fw::sil::core_params(config);

  std::printf(
      "== case %s: D %.1f mm, first contact at node %d, seed %llu; %.1f N force limit; "
      "boots %ld microsteps short of the switch\n",
      h::to_string(kind), o.grasp.diameter_mm, o.grasp.contact_node,
      static_cast<unsigned long long>(o.grasp.seed), o.force_limit_n, o.start_closed_microsteps);
  std::fflush(stdout);

  // 1. The SIL, in-process.
  h::Plant sil_plant(config, o.grasp, o.start_closed_microsteps);
  h::SilDevice sil(sil_plant, fw::kDefaultTables, expected.core);
  h::RunLog sil_log = h::run_case(sil, sil_plant, spec, expected, hard);
  h::check_case(spec, &sil_log);
  std::printf("  SIL : %zu ticks (%.3f s virtual) in %.2f s; events: %s\n        final: %s\n",
              sil_log.ticks.size(), sil_log.ticks.size() * 1e-3, sil_log.wall_s,
              h::describe_events(sil_log).c_str(), h::describe_final(sil_log).c_str());

  // 2. The same case against the firmware image.
  h::Plant plant(config, o.grasp, o.start_closed_microsteps);
  h::RunLog hil_log;
  std::map<std::string, long> stats;
  if (o.firmware == "host") {
    h::InProcessHil stream(fw::kDefaultTables, fw::qemu::paper_core_params(fw::kDefaultTables));
    h::HilDevice device(stream, "HIL-host");
    hil_log = h::run_case(device, plant, spec, expected, hard);
    h::check_case(spec, &hil_log);
    std::printf(
        "  HIL (image's application on the host): %zu ticks in %.2f s; events: %s\n"
        "        final: %s\n",
        hil_log.ticks.size(), hil_log.wall_s, h::describe_events(hil_log).c_str(),
        h::describe_final(hil_log).c_str());
  } else {
    h::QemuOptions qo;
    qo.qemu = o.qemu;
    qo.elf = o.elf;
    qo.echo_console = o.verbose;
    h::QemuProcess qemu(qo, h::deadline_in(hard, 30000));
    if (o.verbose) {
      std::printf("  $");
      for (const std::string& a : h::qemu_command(qo, qemu.port())) std::printf(" %s", a.c_str());
      std::printf("\n");
    }
    h::HilDevice device(qemu, "QEMU");
    hil_log = h::run_case(device, plant, spec, expected, hard);
    h::check_case(spec, &hil_log);
    const auto t_end = h::Clock::now();
    const int code = qemu.wait_exit(h::deadline_in(hard, 20000));
    const double exit_wait_s = std::chrono::duration<double>(h::Clock::now() - t_end).count();
    stats = parse_stats(qemu.console());
    std::printf(
        "  QEMU: %zu ticks in %.2f s (QEMU up and connected in %.2f s; it exited %.1f s "
        "after the last sample with code %d, %s); events: %s\n        final: %s\n",
        hil_log.ticks.size(), hil_log.wall_s, qemu.boot_s(), exit_wait_s, code, exit_meaning(code),
        h::describe_events(hil_log).c_str(), h::describe_final(hil_log).c_str());
    if (code != 0)
      result.failures.push_back(std::string("QEMU ") + h::to_string(kind) + ": the image exited " +
                                std::to_string(code) + " (" + exit_meaning(code) + ")\n" +
                                qemu.console());
    if (stats.count("instructions_median") == 0) {
      result.failures.push_back(std::string("QEMU ") + h::to_string(kind) +
                                ": no stats lines on the console:\n" + qemu.console());
    } else {
      const long updates = stats["sensing_updates"];
      std::printf(
          "  sensing update (3 fingers), Cortex-M3 instructions over %ld updates: min %ld / "
          "median %ld / max %ld (p90 %ld, p99 %ld); %ld above 2,000\n",
          updates, stats["instructions_min"], stats["instructions_median"],
          stats["instructions_max"], stats["instructions_p90"], stats["instructions_p99"],
          stats["over_2000"]);
      for (const char* phase : {"still", "moving", "contact"}) {
        const std::string k = phase;
        std::printf("        %-7s %5ld updates: min %ld / mean %ld / max %ld\n", phase,
                    stats[k + "_updates"], stats[k + "_min"], stats[k + "_mean"],
                    stats[k + "_max"]);
      }
      // The background work beside the updates (docs/sensing.md §8).
      for (const char* work : {"location_fit", "readout", "object_sweep"}) {
        const std::string k = work;
        if (stats[k + "_steps"] == 0) continue;
        std::printf(
            "  background %-12s %4ld jobs: mean %ld / max %ld instructions, in %ld steps of mean "
            "%ld / max %ld\n",
            work, stats[k + "_jobs"], stats[k + "_job_mean"], stats[k + "_job_max"],
            stats[k + "_steps"], stats[k + "_step_mean"], stats[k + "_step_max"]);
      }
      std::printf(
          "  two ticks for a fit or a read-out (the update that asks, the job, the next "
          "update): mean %ld / max %ld instructions over %ld jobs\n",
          stats["two_ticks_mean"], stats["two_ticks_max"], stats["two_ticks_jobs"]);
      std::printf("  background results late (never in lock-step): %ld\n", stats["late_results"]);
      if (stats["late_results"] != 0)
        result.failures.push_back("QEMU: " + std::to_string(stats["late_results"]) +
                                  " background results came after their update");
      std::printf(
          "        (SysTick counts %ld / %ld / %ld at %.2f instructions each, ±1 count; probe "
          "overhead %ld counts taken off; %ld windows cut by a SysTick wrap left out; a "
          "%ld-instruction loop read %ld counts)\n",
          stats["counts_min"], stats["counts_median"], stats["counts_max"],
          1e9 / fw::qemu::kCoreClockHz, stats["overhead_counts"], stats["interrupted"],
          stats["calibration_instructions"], stats["calibration_counts"]);
      const double want_counts =
          static_cast<double>(stats["calibration_instructions"]) * fw::qemu::kCoreClockHz / 1e9;
      if (std::fabs(static_cast<double>(stats["calibration_counts"]) - want_counts) > 2.0)
        result.failures.push_back(
            "QEMU: SysTick read " + std::to_string(stats["calibration_counts"]) + " counts for " +
            std::to_string(stats["calibration_instructions"]) + " instructions, expected " +
            std::to_string(static_cast<long>(want_counts)) +
            ": it does not count instructions (is -icount shift=0 on?)");
      std::printf(
          "  image: flash %ld B (budget 49152), RAM %ld B static + %ld B stack = %ld B "
          "(budget 8192); stack used %ld B\n",
          stats["flash_bytes"], stats["ram_static_bytes"], stats["stack_bytes"],
          stats["ram_static_bytes"] + stats["stack_bytes"], stats["stack_used_bytes"]);
      if (stats["ticks"] != static_cast<long>(hil_log.ticks.size()))
        result.failures.push_back("QEMU: the image ran " + std::to_string(stats["ticks"]) +
                                  " ticks, the harness sent " +
                                  std::to_string(hil_log.ticks.size()) + " samples");
      if (o.max_median_instructions > 0 && stats["instructions_median"] > o.max_median_instructions)
        result.failures.push_back("QEMU: median sensing update " +
                                  std::to_string(stats["instructions_median"]) +
                                  " instructions, above --max-median-instructions " +
                                  std::to_string(o.max_median_instructions));
    }
  }

  const h::Comparison c = h::compare_runs(hil_log, sil_log, o.tolerances);
  std::printf(
      "  %s vs SIL: events %s (max shift %d ticks); %zu ticks compared: states differ in "
      "%d, max |ΔF| %.3g N per finger, max |Δ drive| %ld microsteps; final state %s\n",
      hil_log.device.c_str(), c.same_events ? "the same" : "DIFFER", c.max_event_shift_ticks,
      c.ticks_compared, c.state_mismatches, c.max_force_diff_n, c.max_microsteps_diff,
      c.same_final_state ? "the same" : "DIFFERS");
  if (!o.csv.empty() && kind == h::CaseKind::kGrasp) {
    write_csv(o.csv, hil_log, sil_log);
    std::printf("  per-tick comparison written to %s\n", o.csv.c_str());
  }
  for (const std::string& f : sil_log.failures) result.failures.push_back(f);
  for (const std::string& f : hil_log.failures) result.failures.push_back(f);
  for (const std::string& f : c.failures) result.failures.push_back(f);
  std::printf("  %s\n", result.failures.empty() ? "passed" : "FAILED");
  std::fflush(stdout);
  return result;
}

int run(const Options& o) {
  std::vector<h::CaseKind> kinds;
  if (o.cases == "all") {
    kinds = {h::CaseKind::kGrasp, h::CaseKind::kStuckSensor, h::CaseKind::kLostLink};
  } else if (o.cases == "grasp") {
    kinds = {h::CaseKind::kGrasp};
  } else if (o.cases == "stuck-sensor") {
    kinds = {h::CaseKind::kStuckSensor};
  } else if (o.cases == "lost-link") {
    kinds = {h::CaseKind::kLostLink};
  } else {
    std::fprintf(stderr,
                 "ropegrip-qemu-run: --case %s: expected all, grasp, stuck-sensor or "
                 "lost-link\n",
                 o.cases.c_str());
    return 2;
  }
  if (o.firmware != "qemu" && o.firmware != "host") {
    std::fprintf(stderr, "ropegrip-qemu-run: --firmware %s: expected qemu or host\n",
                 o.firmware.c_str());
    return 2;
  }
  if (o.firmware == "qemu" && o.elf.empty()) {
    std::fprintf(stderr, "ropegrip-qemu-run: --elf is required (the ropegrip-qemu.elf image)\n");
    return 2;
  }
  if (o.firmware == "qemu" && access(o.elf.c_str(), R_OK) != 0) {
    std::fprintf(stderr, "ropegrip-qemu-run: --elf %s: cannot read the file (%s)\n", o.elf.c_str(),
                 std::strerror(errno));
    return 2;
  }
  // Last resort: the harness and QEMU (PR_SET_PDEATHSIG) end after this.
  alarm(static_cast<unsigned>(std::ceil(o.timeout_s)) + 30);
  const auto start = h::Clock::now();
  const auto hard = start + std::chrono::milliseconds(static_cast<long long>(o.timeout_s * 1000));
  const model::GripperConfig config = model::load_preset("paper");
  std::vector<std::string> failures;
  // Both devices run on the committed default tables: the paper preset's.
  const double per_mm = model::microsteps_per_mm(config.drive);
  if (static_cast<float>(per_mm) != fw::kDefaultTables.microsteps_per_mm) {
    std::fprintf(stderr,
                 "ropegrip-qemu-run: the default tables have %.6g microsteps/mm, the "
                 "paper preset %.6g: regenerate the tables (docs/firmware.md)\n",
                 static_cast<double>(fw::kDefaultTables.microsteps_per_mm), per_mm);
    return 1;
  }
  for (const h::CaseKind kind : kinds) {
    const CaseResult r = run_one(o, kind, config, hard);
    failures.insert(failures.end(), r.failures.begin(), r.failures.end());
  }
  const double total = std::chrono::duration<double>(h::Clock::now() - start).count();
  if (!failures.empty()) {
    std::fprintf(stderr, "ropegrip-qemu-run: %zu failure(s):\n", failures.size());
    for (const std::string& f : failures) std::fprintf(stderr, "  - %s\n", f.c_str());
    std::fprintf(stderr, "ropegrip-qemu-run: FAILED after %.1f s\n", total);
    return 1;
  }
  std::printf("ropegrip-qemu-run: %zu case(s) passed in %.1f s\n", kinds.size(), total);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "ropegrip-qemu-run: the firmware image under QEMU against the twin, in lock-step, "
      "compared with the SIL"};
  Options o;
  o.grasp.diameter_mm = 90.0;
  o.grasp.contact_node = 13;
  o.grasp.seed = 1;
  app.add_option("--elf", o.elf, "the QEMU image (ropegrip-qemu.elf)");
  app.add_option("--qemu", o.qemu, "qemu-system-arm to run");
  app.add_option("--firmware", o.firmware,
                 "qemu (default), or host: the image's application in this process, no QEMU");
  app.add_option("--case", o.cases, "all (default), grasp, stuck-sensor or lost-link");
  app.add_option("--timeout-s", o.timeout_s, "hard limit for the whole run")
      ->check(CLI::Range(1.0, 86400.0));
  app.add_option("--diameter-mm", o.grasp.diameter_mm, "object diameter")
      ->check(CLI::PositiveNumber);
  app.add_option("--contact-node", o.grasp.contact_node, "node of first contact (10 … 16)")
      ->check(CLI::Range(10, 16));
  app.add_option("--seed", o.grasp.seed, "seed of the twin's spreads and noise");
  app.add_option("--start-closed-microsteps", o.start_closed_microsteps,
                 "how far short of the open-limit switch the gripper boots")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--force-limit-n", o.force_limit_n, "start_grasp force limit")
      ->check(CLI::Range(0.1f, 100.0f));
  app.add_option("--hold-ticks", o.hold_ticks, "grasp: ticks held before the end")
      ->check(CLI::Range(1, 100000));
  app.add_option("--force-tolerance-n", o.tolerances.force_n,
                 "largest per-tick force difference QEMU vs SIL")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--event-tolerance-ticks", o.tolerances.event_ticks,
                 "largest event time difference QEMU vs SIL")
      ->check(CLI::Range(0, 1000));
  app.add_option("--max-median-instructions", o.max_median_instructions,
                 "fail if the median sensing update takes more (0: report only)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--csv", o.csv, "write the grasp's per-tick QEMU/SIL comparison here");
  app.add_flag("--verbose", o.verbose, "echo the image's console and the QEMU command");
  CLI11_PARSE(app, argc, argv);
  try {
    return run(o);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "ropegrip-qemu-run: %s\n", e.what());
    return 2;
  } catch (const h::HarnessError& e) {
    std::fprintf(stderr, "ropegrip-qemu-run: could not run: %s\n", e.what());
    return 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ropegrip-qemu-run: %s\n", e.what());
    return 3;
  }
}
