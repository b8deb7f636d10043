// The `ropegrip` program end to end: outputs, JSON keys and exit status 2 with
// a message on stderr for bad input.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace {

struct CliRun {
  int status = -1;
  std::string out;
  std::string err;
};

CliRun run(const std::string& args) {
  // One file per test process: ctest runs the tests side by side.
  const std::string err_path =
      ::testing::TempDir() + "/ropegrip_cli_stderr_" + std::to_string(::getpid()) + ".txt";
  const std::string command = std::string(ROPEGRIP_EXE) + " " + args + " 2>" + err_path;
  CliRun r;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return r;
  std::array<char, 4096> buffer{};
  size_t n = 0;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) r.out.append(buffer.data(), n);
  const int raw = pclose(pipe);
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  std::ifstream err(err_path);
  std::ostringstream text;
  text << err.rdbuf();
  r.err = text.str();
  return r;
}

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(Cli, ConfigPrintsTheCommentedPresetWhichChecksClean) {
  const CliRun r = run("config --preset paper");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("# ropegrip gripper configuration"), std::string::npos);
  const std::string path = write_temp("paper_copy.toml", r.out);
  const CliRun check = run("config --check " + path);
  EXPECT_EQ(check.status, 0) << check.err;
  EXPECT_NE(check.out.find("ok (7 crossbeams, 17 interface nodes)"), std::string::npos);
}

TEST(Cli, ModelJsonHasTheDocumentedTables) {
  const CliRun r = run("model --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["nodes"].size(), 17u);
  EXPECT_EQ(j["nodes"][8]["id"], 9);
  EXPECT_DOUBLE_EQ(j["nodes"][8]["y_mm"].get<double>(), 100.0);
  EXPECT_EQ(j["elements"].size(), 23u);
  ASSERT_EQ(j["contact_nodes"].size(), 7u);
  for (const char* key :
       {"node", "s_mm", "k_i9_n_per_mm", "c_n_mm_per_n", "c_L_mm_per_n", "counts_per_n"}) {
    EXPECT_TRUE(j["contact_nodes"][0].contains(key)) << key;
  }
  EXPECT_EQ(j["along_s"].size(), 201u);
  EXPECT_GT(j["rope"]["length_mm"].get<double>(), 0.0);
  EXPECT_TRUE(j["blind_spots"].contains("weak"));
  EXPECT_TRUE(j["blind_spots"].contains("sign_changes_s_mm"));
}

TEST(Cli, ModelTextAndSvg) {
  const std::string svg = ::testing::TempDir() + "/finger.svg";
  const CliRun r = run("model --svg " + svg);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("sensing at the contact nodes"), std::string::npos);
  EXPECT_NE(r.out.find("blind spots"), std::string::npos);
  std::ifstream in(svg);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_NE(text.str().find("<svg"), std::string::npos);
  EXPECT_NE(text.str().find("<polyline"), std::string::npos);
}

TEST(Cli, SolveReportsDisplacementsReactionsAndRope) {
  const CliRun r = run("solve --load 13:-1,0 --load 9:0,0.5,2 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["nodes"].size(), 17u);
  for (const char* key : {"ux_mm", "uy_mm", "rz_rad"}) EXPECT_TRUE(j["nodes"][0].contains(key));
  EXPECT_DOUBLE_EQ(j["nodes"][0]["ux_mm"].get<double>(), 0.0);  // clamped
  ASSERT_EQ(j["reactions"].size(), 2u);
  const double fx =
      j["reactions"][0]["fx_n"].get<double>() + j["reactions"][1]["fx_n"].get<double>();
  const double fy =
      j["reactions"][0]["fy_n"].get<double>() + j["reactions"][1]["fy_n"].get<double>();
  EXPECT_NEAR(fx, 1.0, 1e-9);
  EXPECT_NEAR(fy, -0.5, 1e-9);
  EXPECT_TRUE(j.contains("rope_length_change_mm"));
}

TEST(Cli, NonlinearSolveAndIndenter) {
  const CliRun r = run("solve --load 9:2,0 --nonlinear --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["solver"], "nonlinear");
  EXPECT_GT(j["nodes"][8]["ux_mm"].get<double>(), 0.5);
  EXPECT_GT(j["newton"]["iterations"].get<int>(), 0);
  const CliRun i = run("solve --indenter-radius-mm 45 --indent-node 13 --indent-mm 3 --json");
  ASSERT_EQ(i.status, 0) << i.err;
  const auto k = nlohmann::json::parse(i.out);
  EXPECT_GT(k["contact"]["force_n"].get<double>(), 0.5);
  EXPECT_EQ(k["contact"]["span_s_mm"].size(), 2u);
}

TEST(Cli, SimulateWritesOneCsvRowPerTick) {
  const std::string csv = ::testing::TempDir() + "/grasp.csv";
  const CliRun r = run("simulate --diameter-mm 100 --contact-node 11 --seed 2 --json --out " + csv);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  std::ifstream in(csv);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("time_s,microsteps,sleeve_travel_mm,f1_angle_deg,f1_adc_code,", 0), 0u);
  size_t rows = 0;
  for (std::string line; std::getline(in, line);) ++rows;
  EXPECT_EQ(rows, j["ticks"].get<size_t>());
  EXPECT_GT(j["fingers"][0]["final_force_n"].get<double>(), 9.9);
}

TEST(Cli, SimulateEstimateSaysTheObjectsStiffness) {
  // A 5 N/mm object: each finger's estimate and the fingers combined.
  const CliRun r =
      run("simulate --diameter-mm 90 --contact-node 13 --seed 3 --estimate "
          "--object-stiffness-n-per-mm 5 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["estimate"].size(), 3u);
  const auto& object = j["estimate_object"];
  EXPECT_NEAR(object["stiffness_n_per_mm"].get<double>(), 5.0, 0.5);
  EXPECT_GT(object["total_sigma_mm_per_n"].get<double>(),
            object["compliance_sigma_mm_per_n"].get<double>());
  // A rigid one, in text.
  const CliRun rigid = run("simulate --diameter-mm 90 --contact-node 13 --seed 3 --estimate");
  ASSERT_EQ(rigid.status, 0) << rigid.err;
  EXPECT_NE(rigid.out.find("the object (fingers combined):"), std::string::npos) << rigid.out;
  EXPECT_NE(rigid.out.find("rigid (stiffer than"), std::string::npos) << rigid.out;
}

TEST(Cli, ExperimentWithTablesForTheObjectsDiameter) {
  // The estimator's tables for the 80 mm object itself (docs/sensing.md §6).
  const CliRun r = run("experiment --diameters-mm 80 --nodes 11 --table-diameter-mm 80 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_DOUBLE_EQ(j["table_diameter_mm"].get<double>(), 80.0);
  ASSERT_EQ(j["cases"].size(), 2u);
  EXPECT_LT(j["overall"]["model"]["mean_rel_error"].get<double>(), 0.06);
  // The paper's measure beside ours, overall and per case.
  const auto& average = j["overall"]["finger_average"]["model"];
  EXPECT_GT(average["samples"].get<long>(), 100);
  EXPECT_LT(average["mean_rel_error"].get<double>(), 0.06);
  EXPECT_FALSE(average.contains("node_hit_rate"));
  EXPECT_TRUE(j["cases"][1]["finger_average"].contains("stage_rel_error"));
  EXPECT_FALSE(j["one_gripper"].get<bool>());
  const CliRun text =
      run("experiment --diameters-mm 80 --nodes 11 --table-diameter-mm 80 --one-gripper");
  ASSERT_EQ(text.status, 0) << text.err;
  EXPECT_NE(text.out.find("1 grasps x 3 fingers (one gripper); tables for a 80.0 mm circle"),
            std::string::npos)
      << text.out;
  EXPECT_NE(text.out.find("avg%"), std::string::npos) << text.out;
}

TEST(Cli, CalibrateFitsTheModulusFromSimulatedLogsAndWritesACheckedConfig) {
  // Two grasps of a twin whose TPU is 15 % stiffer than the config.
  std::string logs;
  for (const char* args : {"--diameter-mm 85 --contact-node 12 --seed 11",
                           "--diameter-mm 95 --contact-node 14 --seed 12"}) {
    const std::string csv = ::testing::TempDir() + "/cal_" + std::to_string(logs.size()) + ".csv";
    const CliRun sim = run(std::string("simulate --modulus-error 0.15 ") + args + " --out " + csv);
    ASSERT_EQ(sim.status, 0) << sim.err;
    logs += " " + csv;
  }
  const std::string out = ::testing::TempDir() + "/calibrated.toml";
  const CliRun r = run("calibrate" + logs + " --json --out " + out);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j["modulus_factor"].get<double>(), 1.15, 0.02 * 1.15);
  EXPECT_LT(j["mean_rel_error_after"].get<double>(),
            0.5 * j["mean_rel_error_before"].get<double>());
  EXPECT_EQ(j["finger_factors"].size(), 6u);
  const CliRun check = run("config --check " + out);
  EXPECT_EQ(check.status, 0) << check.err;
  std::ifstream in(out);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_NE(text.str().find("# Calibrated by `ropegrip calibrate`"), std::string::npos);
  EXPECT_NE(text.str().find("# Printed TPU spans"), std::string::npos);  // comments kept

  // One gripper's logs (the same --gripper-seed), each finger fitted too:
  // the factors find the twin's hidden moduli over the fitted one.
  std::string one_gripper;
  std::vector<nlohmann::json> sims;
  for (const char* args : {"--diameter-mm 85 --contact-node 12 --seed 11",
                           "--diameter-mm 95 --contact-node 14 --seed 12"}) {
    const std::string csv = ::testing::TempDir() + "/one_" + std::to_string(sims.size()) + ".csv";
    const CliRun sim =
        run(std::string("simulate --gripper-seed 5 --json ") + args + " --out " + csv);
    ASSERT_EQ(sim.status, 0) << sim.err;
    sims.push_back(nlohmann::json::parse(sim.out));
    one_gripper += " " + csv;
  }
  const std::string per_finger_toml = ::testing::TempDir() + "/per_finger.toml";
  const CliRun pf =
      run("calibrate" + one_gripper + " --per-finger --json --out " + per_finger_toml);
  ASSERT_EQ(pf.status, 0) << pf.err;
  const auto fitted = nlohmann::json::parse(pf.out);
  ASSERT_TRUE(fitted["per_finger_fitted"].get<bool>());
  for (size_t f = 0; f < 3; ++f) {
    const double hidden = sims[0]["fingers"][f]["hidden"]["modulus_mpa"].get<double>();
    EXPECT_EQ(hidden, sims[1]["fingers"][f]["hidden"]["modulus_mpa"].get<double>());
    EXPECT_NEAR(fitted["finger_modulus_factors"][f].get<double>(),
                hidden / fitted["modulus_mpa"].get<double>(), 0.008)
        << "finger " << f + 1;
  }
  // The twin's finger 2 is 1.6 % stiffer than 1 and 3: the fit resolves it.
  EXPECT_GT(fitted["finger_modulus_factors"][1].get<double>() -
                fitted["finger_modulus_factors"][0].get<double>(),
            0.01);
  EXPECT_EQ(run("config --check " + per_finger_toml).status, 0);
  std::ifstream pf_in(per_finger_toml);
  std::stringstream pf_text;
  pf_text << pf_in.rdbuf();
  EXPECT_NE(pf_text.str().find("# Calibrated by `ropegrip calibrate --per-finger`"),
            std::string::npos);
  EXPECT_EQ(run("calibrate" + one_gripper + " --per-finger --object-stiffness-n-per-mm 2").status,
            2);
  // From the calibrated config the same logs change nothing: the fit starts
  // from the factors its tables already carry.
  const CliRun again =
      run("calibrate" + one_gripper + " --per-finger --json --config " + per_finger_toml);
  ASSERT_EQ(again.status, 0) << again.err;
  const auto refit = nlohmann::json::parse(again.out);
  for (size_t f = 0; f < 3; ++f) {
    EXPECT_NEAR(refit["finger_modulus_factors"][f].get<double>(),
                fitted["finger_modulus_factors"][f].get<double>(), 1e-3)
        << "finger " << f + 1;
  }
  // One log gives no standard error: refused, named.
  const CliRun one =
      run("calibrate " + one_gripper.substr(1, one_gripper.find(' ', 1) - 1) + " --per-finger");
  EXPECT_EQ(one.status, 2);
  EXPECT_NE(one.err.find("expected at least two"), std::string::npos) << one.err;

  // With the pulley radius: both keys rewritten, and said so.
  const std::string both = ::testing::TempDir() + "/calibrated_pulley.toml";
  const CliRun p = run("calibrate" + logs + " --fit-pulley-radius --out " + both);
  ASSERT_EQ(p.status, 0) << p.err;
  EXPECT_NE(p.out.find("pulley radius (the rope's effective radius): 6.0000 mm -> "),
            std::string::npos)
      << p.out;
  std::ifstream in_both(both);
  std::stringstream both_text;
  both_text << in_both.rdbuf();
  EXPECT_NE(both_text.str().find("# Calibrated by `ropegrip calibrate --fit-pulley-radius`"),
            std::string::npos);
  EXPECT_EQ(run("config --check " + both).status, 0);
}

TEST(Cli, CalibrateAgainstARigidObjectOfKnownDiameter) {
  // The twin's rope 5 % further out on the pulley; the logs' reference
  // force is not used.
  std::string logs;
  for (const char* args : {"--contact-node 12 --seed 21", "--contact-node 14 --seed 23"}) {
    const std::string csv = ::testing::TempDir() + "/pipe_" + std::to_string(logs.size()) + ".csv";
    const CliRun sim = run(std::string("simulate --diameter-mm 90 --pulley-radius-error 0.05 ") +
                           args + " --out " + csv);
    ASSERT_EQ(sim.status, 0) << sim.err;
    logs += " " + csv;
  }
  const std::string out = ::testing::TempDir() + "/calibrated_pipe.toml";
  const CliRun r = run("calibrate" + logs + " --object-diameter-mm 90 --json --out " + out);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j["pulley_radius_factor"].get<double>(), 1.05, 0.015);
  EXPECT_FALSE(j["modulus_fitted"].get<bool>());
  EXPECT_EQ(j["object_diameter_mm"].get<double>(), 90.0);
  EXPECT_EQ(run("config --check " + out).status, 0);
}

TEST(Cli, BadInputExitsWithStatusTwoAndSaysWhy) {
  struct Case {
    std::string args;
    std::string message;
  };
  const std::string bad_config = write_temp("bad.toml", "[finger]\nheight_mm = -1\n");
  const std::vector<Case> cases = {
      {"solve --load 13", "--load 13: no ':'"},
      {"solve --load 99:1,0", "node = '99': expected an interface node id from 1 to 17"},
      {"solve --load 1:1,0", "node 1 is clamped"},
      {"solve --load 13:1", "1 components"},
      {"solve --load 13:1,x", "FY = 'x': expected a finite number"},
      {"solve --load 13:1,nan", "FY = 'nan': expected a finite number"},
      {"solve", "expected --load NODE:FX,FY[,MZ], or --indenter-radius-mm R"},
      {"solve --indenter-radius-mm 45 --indent-node 9 --indent-mm 3",
       "--indent-node 9: expected a contact node from 10 to 16"},
      {"solve --indenter-radius-mm 45 --indent-node 13", "expected a positive indentation"},
      {"solve --load 13:1,0 --indenter-radius-mm 45 --indent-node 13 --indent-mm 2",
       "--load cannot be combined with an indenter"},
      {"solve --load 13:1,0 --nonlinear --steps 0", "--steps"},
      {"simulate --diameter-mm 90 --contact-node 9", "contact node 9 is not on the contact flank"},
      {"simulate --diameter-mm 300 --contact-node 13", "cannot open around a 300.0 mm object"},
      {"simulate --diameter-mm -5 --contact-node 13", "object diameter -5.000 mm"},
      {"simulate --contact-node 13", "--diameter-mm is required"},
      {"simulate --diameter-mm 90 --contact-node 13 --modulus-error -2", "modulus error"},
      {"simulate --diameter-mm 90 --contact-node 13 --pulley-radius-error 0.6",
       "pulley radius error 0.600: expected a fraction in (-0.5, 0.5)"},
      {"experiment --pulley-radius-error -0.5", "--pulley-radius-error -0.5"},
      {"experiment --fit-pulley-radius", "--fit-pulley-radius requires --calibrate"},
      {"experiment --table-diameter-mm 80 --calibrate", "--calibrate excludes --table-diameter-mm"},
      {"experiment --table-diameter-mm 0.5", "--table-diameter-mm"},
      {"experiment --table-diameter-mm 300 --diameters-mm 90 --nodes 13",
       "table diameter 300.0 mm: the fingers press such a circle"},
      {"tables --table-diameter-mm 300", "table diameter 300.0 mm"},
      {"calibrate /dev/null --object-diameter-mm 90 --object-stiffness-n-per-mm 5", "excludes"},
      {"calibrate /dev/null --object-diameter-mm -90", "--object-diameter-mm"},
      {"calibrate /dev/null --fit-pulley-radius --object-stiffness-n-per-mm 5",
       "--object-stiffness-n-per-mm excludes --fit-pulley-radius"},
      {"model --config /nonexistent.toml", "/nonexistent.toml: cannot open"},
      {"model --config " + bad_config, "finger.height_mm = -1: expected a finite number >= 10"},
      {"model --samples 1", "--samples"},
      {"model --preset nope", "preset 'nope' does not exist"},
      {"frobnicate",
       "unknown subcommand 'frobnicate' (expected one of: config, model, solve, simulate, "
       "experiment, calibrate, tables)"},
      {"calibrate /nonexistent.csv", "/nonexistent.csv"},
      {"calibrate " + write_temp("no_ref.csv", "time_s,microsteps,f1_adc_code\n0,0,2048\n"),
       "no_ref.csv line 1: no column 'f1_reference_force_n' in the header"},
      {"calibrate " + write_temp("bad_code.csv",
                                 "time_s,microsteps,f1_adc_code,f1_reference_force_n,f2_adc_code,"
                                 "f2_reference_force_n,f3_adc_code,f3_reference_force_n\n"
                                 "0,0,2048,0,2048,0,2048,0\n0.001,0,20x8,0,2048,0,2048,0\n"),
       "bad_code.csv line 3, column f1_adc_code: '20x8' is not a finite number"},
      {"calibrate " + write_temp("k.csv", "time_s,microsteps,f1_adc_code\n0,0,2048\n") +
           " --object-stiffness-n-per-mm 0",
       "--object-stiffness-n-per-mm"},
      {"calibrate " +
           write_temp("short.csv",
                      "time_s,microsteps,f1_adc_code,f2_adc_code,f3_adc_code\n"
                      "0,0,2048,2048,2048\n") +
           " --object-stiffness-n-per-mm 2",
       "short.csv: 1 samples, expected a whole grasp"},
      {"experiment --nodes 9", "--nodes: node 9 is not on the contact flank"},
      {"experiment --diameters-mm -5", "--diameters-mm"},
      {"experiment --modulus-error -2", "--modulus-error -2"},
      {"experiment --threads 0", "--threads"},
      {"experiment --final-force-n 0", "--final-force-n"},
      {"experiment --out /proc/ropegrip-no", "--out /proc/ropegrip-no: cannot create"},
      {"tables --table-diameter-mm 0", "--table-diameter-mm"},
      {"experiment --diameters-mm 90,90.02", "--diameters-mm: 90.020000 repeats"},
      {"experiment --nodes 13,13", "--nodes: node 13 repeats"},
      {"", "A subcommand is required"},
  };
  for (const Case& c : cases) {
    const CliRun r = run(c.args);
    EXPECT_EQ(r.status, 2) << c.args;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << "\nstderr: " << r.err;
    EXPECT_TRUE(r.out.empty()) << c.args;
  }
}

}  // namespace

namespace {

// NaN passes CLI11's ranges and its unsigned conversion saturates: both are
// refused by name.
TEST(Cli, NonFiniteNumbersAndSeedsOutOfRangeAreRefusedByName) {
  const struct {
    const char* args;
    const char* option;
  } cases[] = {
      {"experiment --diameters-mm 90 --nodes 13 --final-force-n nan", "--final-force-n"},
      {"experiment --diameters-mm 90 --nodes 13 --noise-lsb nan", "--noise-lsb"},
      {"experiment --diameters-mm 90,nan --nodes 13", "--diameters-mm"},
      {"simulate --diameter-mm 90 --contact-node 13 --estimate --table-diameter-mm nan",
       "--table-diameter-mm"},
      {"simulate --diameter-mm 90 --contact-node 13 --seed -1", "--seed"},
      {"simulate --diameter-mm 90 --contact-node 13 --seed 18446744073709551616", "--seed"},
      {"experiment --diameters-mm 90 --nodes 13 --seed 99999999999999999999999", "--seed"},
      {"calibrate /dev/null --object-diameter-mm nan", "--object-diameter-mm"},
      {"calibrate /dev/null --object-stiffness-n-per-mm nan", "--object-stiffness-n-per-mm"},
  };
  for (const auto& c : cases) {
    const CliRun r = run(c.args);
    EXPECT_EQ(r.status, 2) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.option), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_TRUE(r.out.empty()) << c.args;
  }
  EXPECT_EQ(
      run("simulate --diameter-mm 90 --contact-node 13 --seed 18446744073709551615 --json").status,
      0);
}

// An output file is written whole or not at all: cut short by a file size
// limit, the old file stays as it was and no partial file is left.
TEST(Cli, AnOutputCutShortLeavesTheOldFileWhole) {
  const std::string path =
      write_temp("ropegrip_cli_kept_" + std::to_string(::getpid()) + ".csv", "the old file\n");
  const std::string command = "sh -c \"trap '' XFSZ; ulimit -f 16; " + std::string(ROPEGRIP_EXE) +
                              " simulate --diameter-mm 90 --contact-node 13 --out " + path +
                              "\" 2>/dev/null";
  const int raw = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(raw));
  EXPECT_EQ(WEXITSTATUS(raw), 2);
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(), "the old file\n");
  EXPECT_FALSE(std::ifstream(path + ".partial").good());
}

TEST(Cli, TablesRefusesOnePathForTheBlobAndTheHeader) {
  const std::string path =
      ::testing::TempDir() + "/ropegrip_cli_same_" + std::to_string(::getpid()) + ".out";
  const CliRun r = run("tables --blob " + path + " --header " + path);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("same file"), std::string::npos) << r.err;
  EXPECT_FALSE(std::ifstream(path).good());
}

}  // namespace

namespace {

// Inputs that used to give an answer that was no answer, now refused by
// name: a load that overflows the solve to NaN, an indenter smaller than the
// twin's contact samples (0 N), one log counted twice.
TEST(Cli, InputsThatGaveNoAnswerAreRefused) {
  const CliRun load = run("solve --load 9:1e308,1e308");
  EXPECT_EQ(load.status, 2);
  EXPECT_NE(load.err.find("expected at most 1e6"), std::string::npos) << load.err;
  const CliRun small = run("solve --indenter-radius-mm 0.1 --indent-node 13 --indent-mm 2");
  EXPECT_EQ(small.status, 2);
  EXPECT_NE(small.err.find("--indenter-radius-mm"), std::string::npos) << small.err;
  EXPECT_NE(small.err.find("at least 1 mm"), std::string::npos) << small.err;
  const std::string log =
      ::testing::TempDir() + "/ropegrip_cli_twice_" + std::to_string(::getpid()) + ".csv";
  ASSERT_EQ(run("simulate --diameter-mm 90 --contact-node 13 --out " + log).status, 0);
  const CliRun twice = run("calibrate " + log + " " + log);
  EXPECT_EQ(twice.status, 2);
  EXPECT_NE(twice.err.find("is given twice"), std::string::npos) << twice.err;
  // A case the twin cannot place names its diameter as written.
  const CliRun place = run("experiment --diameters-mm 60 --nodes 14");
  EXPECT_EQ(place.status, 2);
  EXPECT_NE(place.err.find("case D = 60 mm, node 14"), std::string::npos) << place.err;
}

}  // namespace

namespace {

// A grasp the twin cannot follow (60 N from a finger made for 10) is the
// input's doing: status 2 and what to change, not "internal error".
TEST(Cli, AGraspTheTwinCannotFollowIsNamedAsTheInputs) {
  const CliRun preset = run("config --preset paper");
  ASSERT_EQ(preset.status, 0);
  std::string text = preset.out;
  const std::size_t at = text.find("final_force_n = ");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, text.find('\n', at) - at, "final_force_n = 60.0");
  const std::string path = write_temp("ropegrip_cli_60n.toml", text);
  const CliRun r = run("simulate --config " + path + " --diameter-mm 90 --contact-node 13");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("the twin cannot run this grasp"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no equilibrium"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
}

}  // namespace
