// ropegrip: command-line front end to the model (and later the twin, the
// sensing and the experiment).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <iostream>

#include "commands.hpp"
#include "ropegrip/twin/gripper_twin.hpp"

namespace {

// CLI11's ranges let NaN through (every comparison with it is false), and
// its unsigned conversion saturates or wraps ("-1" became 2^64 − 1): these
// refuse what the ranges would not.
const CLI::Validator kFinite(
    [](std::string& text) -> std::string {
      double value = 0.0;
      if (!CLI::detail::lexical_cast(text, value)) return std::string();  // CLI11 names the type
      return std::isfinite(value) ? std::string() : "expected a finite number, got " + text;
    },
    "FINITE", "FINITE");

const CLI::Validator kSeed(
    [](std::string& text) -> std::string {
      const bool digits =
          !text.empty() && text.size() <= 20 &&
          std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
      errno = 0;
      if (digits) std::strtoull(text.c_str(), nullptr, 10);
      if (!digits || errno == ERANGE)
        return "expected a whole number from 0 to 18446744073709551615, got " + text;
      return std::string();
    },
    "SEED", "SEED");

void add_config_options(CLI::App& cmd, ropegrip::cli::ConfigSource& source) {
  auto* config = cmd.add_option("--config", source.config_path, "gripper configuration (TOML)");
  cmd.add_option("--preset", source.preset_name, "built-in preset, used without --config")
      ->excludes(config);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace ropegrip;
  CLI::App app{"ropegrip: rope-driven force-sensing fin-ray gripper"};
  app.require_subcommand(1);

  std::string preset = "paper";
  std::string check_path;
  auto* config_cmd = app.add_subcommand(
      "config", "print a preset's commented TOML (to copy and edit), or check a file");
  config_cmd->add_option("--preset", preset, "preset to print");
  config_cmd->add_option("--check", check_path, "validate this configuration file and exit");

  cli::ModelOptions model_options;
  auto* model_cmd =
      app.add_subcommand("model", "nodes, elements and the linear sensing map of the finger");
  add_config_options(*model_cmd, model_options.source);
  model_cmd->add_flag("--json", model_options.json, "print one JSON document on stdout");
  model_cmd->add_option("--svg", model_options.svg_path, "draw the finger, rope and sensing map");
  model_cmd->add_option("--samples", model_options.samples, "positions along the contact flank")
      ->check(CLI::Range(2, 100000));
  model_cmd->add_option("--rows", model_options.text_rows, "rows of the along-s table in text")
      ->check(CLI::Range(2, 100000));

  cli::SolveOptions solve_options;
  auto* solve_cmd =
      app.add_subcommand("solve", "static solve: linear, --nonlinear, or a rigid indenter");
  add_config_options(*solve_cmd, solve_options.source);
  solve_cmd->add_option("--load", solve_options.loads,
                        "NODE:FX,FY[,MZ] in N and N·mm, finger axes (repeatable)");
  solve_cmd->add_flag("--json", solve_options.json, "print one JSON document on stdout");
  solve_cmd->add_flag("--nonlinear", solve_options.nonlinear,
                      "large deflection (co-rotational), loads keep their direction");
  solve_cmd->add_option("--steps", solve_options.steps, "load increments of a nonlinear solve")
      ->check(CLI::Range(1, 100000));
  solve_cmd
      ->add_option(
          "--elements-per-segment", solve_options.elements_per_segment,
          "elements per segment, every segment alike, of a nonlinear solve (default: the twin's "
          "graded mesh)")
      ->check(CLI::Range(1, 64));
  solve_cmd
      ->add_option("--indenter-radius-mm", solve_options.indenter_radius_mm,
                   "rigid circular indenter (nonlinear, with contact)")
      ->check(kFinite);
  solve_cmd->add_option("--indent-node", solve_options.indent_node,
                        "contact node the indenter first touches");
  solve_cmd
      ->add_option("--indent-mm", solve_options.indent_mm,
                   "indenter travel along the node's inward normal")
      ->check(kFinite);

  cli::SimulateOptions sim;
  auto* simulate_cmd =
      app.add_subcommand("simulate", "one grasp on the digital twin: open, close, contact, hold");
  add_config_options(*simulate_cmd, sim.source);
  simulate_cmd->add_option("--diameter-mm", sim.diameter_mm, "object diameter")
      ->check(kFinite)
      ->required();
  simulate_cmd->add_option("--contact-node", sim.contact_node, "node of first contact")->required();
  simulate_cmd->add_option("--seed", sim.seed, "seed of the twin's spreads and noise")
      ->check(kSeed);
  simulate_cmd
      ->add_option("--gripper-seed", sim.gripper_seed,
                   "draw the fingers' spreads from this seed instead (the same gripper "
                   "for every grasp that names it; noise still from --seed)")
      ->check(kSeed);
  simulate_cmd
      ->add_option("--modulus-error", sim.modulus_error,
                   "twin TPU stiffer than the config by this fraction")
      ->check(kFinite);
  simulate_cmd
      ->add_option("--pulley-radius-error", sim.pulley_radius_error,
                   "twin's rope radius on the pulley larger than the config's by this "
                   "fraction")
      ->check(kFinite);
  simulate_cmd
      ->add_option("--object-stiffness-n-per-mm", sim.object_stiffness_n_per_mm,
                   "compliant object (default: rigid)")
      ->check(kFinite);
  simulate_cmd->add_option("--out", sim.csv_path, "write every control tick as CSV");
  simulate_cmd
      ->add_option("--threads", sim.threads,
                   "threads settling the three fingers side by side (the same grasp for any)")
      ->check(CLI::Range(1, 3));
  simulate_cmd->add_flag("--estimate", sim.estimate,
                         "run the firmware's sensing on the grasp (tables built from the config) "
                         "and print its force, location and object stiffness per finger");
  simulate_cmd
      ->add_option("--table-diameter-mm", sim.table_diameter_mm,
                   "with --estimate: tables for a rigid circle of this diameter (default 90)")
      ->check(kFinite)
      ->check(CLI::Range(1.0, 10000.0));
  simulate_cmd->add_flag("--json", sim.json, "print one JSON document on stdout");

  cli::ExperimentOptions exp;
  auto* experiment_cmd = app.add_subcommand(
      "experiment", "the paper's grasp experiment on the twin, both sensing methods scored");
  add_config_options(*experiment_cmd, exp.source);
  experiment_cmd->add_option("--diameters-mm", exp.diameters_mm, "object diameters")
      ->check(kFinite)
      ->delimiter(',');
  experiment_cmd->add_option("--nodes", exp.nodes, "first-contact nodes")->delimiter(',');
  experiment_cmd
      ->add_option("--modulus-error", exp.modulus_error,
                   "twin TPU stiffer than the config by this fraction")
      ->check(kFinite);
  experiment_cmd
      ->add_option("--pulley-radius-error", exp.pulley_radius_error,
                   "twin's rope radius on the pulley larger than the config's by this "
                   "fraction")
      ->check(kFinite);
  experiment_cmd->add_option("--seed", exp.seed, "seed of the twin's spreads and noise")
      ->check(kSeed);
  experiment_cmd->add_flag("--one-gripper", exp.one_gripper,
                           "every case with the same gripper (its fingers' spreads drawn once); "
                           "with --calibrate, each finger's force is calibrated too");
  experiment_cmd->add_option("--final-force-n", exp.final_force_n, "per-finger force to stop at")
      ->check(kFinite)
      ->check(CLI::Range(0.1, 100.0));
  experiment_cmd->add_option("--noise-lsb", exp.noise_lsb, "angle-sensor noise (counts, σ)")
      ->check(kFinite)
      ->check(CLI::Range(0.0, 100.0));
  experiment_cmd
      ->add_option("--object-stiffness-n-per-mm", exp.object_stiffness_n_per_mm,
                   "compliant objects (default: rigid)")
      ->check(kFinite)
      ->check(CLI::Range(0.001, 1e6));
  experiment_cmd->add_option("--threads", exp.threads, "worker threads")->check(CLI::Range(1, 64));
  experiment_cmd->add_flag("--json", exp.json, "print one JSON document on stdout");
  experiment_cmd->add_option("--out", exp.out_dir,
                             "write each grasp's CSV and the Figs. 7-9 PNGs here");
  auto* calibrate_flag = experiment_cmd->add_flag(
      "--calibrate", exp.calibrate, "also fit the modulus on separate grasps and score again");
  experiment_cmd
      ->add_flag("--fit-pulley-radius", exp.fit_pulley_radius,
                 "with --calibrate: fit the rope's effective pulley radius too")
      ->needs(calibrate_flag);
  experiment_cmd
      ->add_option("--table-diameter-mm", exp.table_diameter_mm,
                   "the estimator's tables for a rigid circle of this diameter (default 90)")
      ->check(kFinite)
      ->check(CLI::Range(1.0, 10000.0))
      ->excludes(calibrate_flag);

  cli::CalibrateOptions cal;
  auto* calibrate_cmd = app.add_subcommand(
      "calibrate", "fit the TPU modulus to recorded grasps with a reference force");
  add_config_options(*calibrate_cmd, cal.source);
  calibrate_cmd->add_option("logs", cal.logs, "grasp CSV files (simulate, experiment or studio)")
      ->required()
      ->check(CLI::ExistingFile);
  calibrate_cmd->add_option("--out", cal.out_path, "write the calibrated config (TOML) here");
  calibrate_cmd
      ->add_option("--object-stiffness-n-per-mm", cal.object_stiffness_n_per_mm,
                   "reference-free: the logs grasp (and hold) an object of this known contact "
                   "stiffness; no reference force needed")
      ->check(kFinite)
      ->check(CLI::PositiveNumber);
  calibrate_cmd
      ->add_flag("--fit-pulley-radius", cal.fit_pulley_radius,
                 "also fit the rope's effective radius on the pulley (needs the reference force)")
      ->excludes("--object-stiffness-n-per-mm");
  calibrate_cmd
      ->add_option("--object-diameter-mm", cal.object_diameter_mm,
                   "reference-free: the logs grasp (and hold) a rigid object of this diameter; "
                   "fits the rope's effective pulley radius alone")
      ->check(kFinite)
      ->check(CLI::PositiveNumber)
      ->excludes("--object-stiffness-n-per-mm")
      ->excludes("--fit-pulley-radius");
  calibrate_cmd
      ->add_flag("--per-finger", cal.per_finger,
                 "also each finger's own modulus (material.finger_modulus_factors); the logs "
                 "must all be of one gripper (needs the reference force)")
      ->excludes("--object-stiffness-n-per-mm")
      ->excludes("--object-diameter-mm");
  calibrate_cmd->add_option("--threads", cal.threads, "worker threads")->check(CLI::Range(1, 64));
  calibrate_cmd->add_flag("--json", cal.json, "print one JSON document on stdout");

  cli::TablesOptions tab;
  auto* tables_cmd = app.add_subcommand(
      "tables", "build the sensing tables from a config: firmware header and upload blob");
  add_config_options(*tables_cmd, tab.source);
  tables_cmd
      ->add_option("--table-diameter-mm", tab.table_diameter_mm,
                   "rigid circle the table's responses are computed for")
      ->check(kFinite)
      ->check(CLI::Range(1.0, 10000.0));
  tables_cmd->add_option("--header", tab.header_path, "write a C++ header for the firmware");
  tables_cmd->add_option("--blob", tab.blob_path, "write the binary blob (version, CRC-32)");
  tables_cmd->add_flag("--json", tab.json, "print one JSON summary on stdout");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string names;
    for (const auto* sub : app.get_subcommands({}))
      names += (names.empty() ? "" : ", ") + sub->get_name();
    if (argc > 1 && app.get_subcommands().empty() && argv[1][0] != '-') {
      std::cerr << "ropegrip: unknown subcommand '" << argv[1] << "' (expected one of: " << names
                << ")\n";
    } else {
      std::cerr << "ropegrip: " << e.what()
                << (app.get_subcommands().empty() ? " (expected one of: " + names + ")"
                                                  : std::string())
                << "\n";
    }
    return 2;
  }

  try {
    if (*config_cmd) {
      if (!check_path.empty()) {
        const model::GripperConfig c = model::load_gripper_config(check_path);
        std::cout << check_path << ": ok (" << c.finger.crossbeams << " crossbeams, "
                  << 2 * c.finger.crossbeams + 3 << " interface nodes)\n";
        return 0;
      }
      std::cout << model::preset_text(preset);
      return 0;
    }
    if (*model_cmd) return cli::run_model(model_options);
    if (*solve_cmd) return cli::run_solve(solve_options);
    if (*simulate_cmd) return cli::run_simulate(sim);
    if (*experiment_cmd) return cli::run_experiment(exp);
    if (*calibrate_cmd) return cli::run_calibrate(cal);
    if (*tables_cmd) return cli::run_tables(tab);
  } catch (const model::ConfigError& e) {
    std::cerr << "ropegrip: " << e.what() << "\n";
    return 2;
  } catch (const cli::UsageError& e) {
    std::cerr << "ropegrip: " << e.what() << "\n";
    return 2;
  } catch (const twin::GraspFailure& e) {
    // The input asks for a grasp the twin cannot follow: the user's to change.
    std::cerr << "ropegrip: the twin cannot run this grasp: " << e.what()
              << " (the configuration or the case asks for more than the model follows: a "
                 "smaller final force, another object or node, or the finger's geometry)\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "ropegrip: internal error: " << e.what() << "\n";
    return 1;
  }
  return 2;
}
