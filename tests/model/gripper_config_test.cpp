// Configuration loading: the preset, and every class of bad input producing a
// message that names the source, line, key, value and what was expected.
#include "ropegrip/model/gripper_config.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <regex>
#include <string>

namespace ropegrip::model {
namespace {

std::string preset() {
  return std::string(preset_text("paper"));
}

// The preset with the line starting with `key =` replaced (or removed).
std::string with_line(const std::string& key, const std::string& replacement) {
  const std::regex line("(^|\n)" + key + " = [^\n]*");
  std::string text = preset();
  EXPECT_TRUE(std::regex_search(text, line)) << key;
  return std::regex_replace(text, line, "$1" + replacement,
                            std::regex_constants::format_first_only);
}

std::string error_of(const std::string& text) {
  try {
    parse_gripper_config(text, "my.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no ConfigError for:\n" << text;
  return {};
}

int line_number_of(const std::string& text, const std::string& needle) {
  const auto pos = text.find(needle);
  EXPECT_NE(pos, std::string::npos) << needle;
  return 1 +
         static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(pos), '\n'));
}

TEST(GripperConfig, PaperPresetHoldsTheDesignDefaults) {
  const GripperConfig c = load_preset("paper");
  EXPECT_EQ(c.source, "preset:paper");
  EXPECT_DOUBLE_EQ(c.finger.height_mm, 100.0);
  EXPECT_DOUBLE_EQ(c.finger.base_width_mm, 48.5);
  EXPECT_EQ(c.finger.crossbeams, 7);
  EXPECT_DOUBLE_EQ(c.finger.flank_thickness_mm, 3.0);
  EXPECT_DOUBLE_EQ(c.finger.crossbeam_thickness_mm, 2.0);
  EXPECT_DOUBLE_EQ(c.finger.width_mm, 20.0);
  EXPECT_DOUBLE_EQ(c.material.youngs_modulus_mpa, 35.0);
  EXPECT_DOUBLE_EQ(c.material.poisson_ratio, 0.45);
  EXPECT_EQ(c.mesh.elements_per_segment, 1);
  EXPECT_EQ(c.rope.routing, RopeRouting::kZigzag);
  EXPECT_DOUBLE_EQ(c.rope.pulley_radius_mm, 6.0);
  EXPECT_DOUBLE_EQ(c.rope.spring_tension_n, 0.5);
  EXPECT_EQ(c.sensor.adc_bits, 12);
  EXPECT_DOUBLE_EQ(c.sensor.range_deg, 360.0);
  EXPECT_DOUBLE_EQ(c.sensor.noise_lsb, 0.5);
  EXPECT_EQ(c.drive.steps_per_rev, 200);
  EXPECT_EQ(c.drive.microsteps, 16);
  EXPECT_DOUBLE_EQ(c.drive.lead_mm_per_rev, 8.0);
  EXPECT_DOUBLE_EQ(c.grasp.final_force_n, 10.0);
  EXPECT_DOUBLE_EQ(c.grasp.control_rate_hz, 1000.0);
  EXPECT_EQ(preset_names(), std::vector<std::string>{"paper"});
}

TEST(GripperConfig, EveryTableIsRequired) {
  for (const char* table :
       {"finger", "material", "mesh", "rope", "sensor", "drive", "linkage", "grasp", "twin"}) {
    std::string text = preset();
    const std::string header = std::string("[") + table + "]";
    text.replace(text.find(header), header.size(), std::string("[") + table + "_renamed]");
    const std::string e = error_of(text);
    EXPECT_NE(e.find(std::string("missing table [") + table + "]"), std::string::npos) << e;
  }
}

TEST(GripperConfig, PresetTextIsCommented) {
  const std::string text = preset();
  EXPECT_NE(text.find("# "), std::string::npos);
  EXPECT_NE(text.find("[finger]"), std::string::npos);
}

TEST(GripperConfig, TomlRoundTrip) {
  const GripperConfig c = load_preset("paper");
  const GripperConfig d = parse_gripper_config(to_toml(c), "round-trip");
  EXPECT_EQ(to_toml(c), to_toml(d));
}

TEST(GripperConfig, MissingKeyNamesKeyAndExpectation) {
  const std::string e = error_of(with_line("height_mm", ""));
  EXPECT_NE(e.find("my.toml:"), std::string::npos) << e;
  EXPECT_NE(e.find("missing key finger.height_mm"), std::string::npos) << e;
  EXPECT_NE(e.find("expected a finite number >= 10 and <= 1000 (mm)"), std::string::npos) << e;
}

TEST(GripperConfig, OutOfRangeNamesFileLineKeyValueAndRange) {
  const std::string text = with_line("height_mm", "height_mm = -3.5");
  const std::string e = error_of(text);
  const std::string where = "my.toml:" + std::to_string(line_number_of(text, "height_mm = -3.5"));
  EXPECT_EQ(e,
            where + ": finger.height_mm = -3.5: expected a finite number >= 10 and <= 1000 (mm)");
}

TEST(GripperConfig, MistypedValues) {
  EXPECT_NE(error_of(with_line("height_mm", "height_mm = \"100\""))
                .find("finger.height_mm = '100': expected a finite number"),
            std::string::npos);
  const std::string e = error_of(with_line("crossbeams", "crossbeams = 7.5"));
  EXPECT_NE(e.find("finger.crossbeams = 7.5: expected an integer from 1 to 30"), std::string::npos)
      << e;
  EXPECT_NE(
      error_of(with_line("routing", "routing = \"spiral\"")).find("one of \"zigzag\" \"custom\""),
      std::string::npos);
}

TEST(GripperConfig, EachFingersModulusFactorIsReadAndChecked) {
  const GripperConfig c = parse_gripper_config(
      with_line("finger_modulus_factors", "finger_modulus_factors = [0.98, 1, 1.025]"), "my.toml");
  EXPECT_EQ(c.material.finger_modulus_factors[0], 0.98);
  EXPECT_EQ(c.material.finger_modulus_factors[1], 1.0);  // an integer is a number
  EXPECT_EQ(c.material.finger_modulus_factors[2], 1.025);
  const std::string expected =
      ": expected an array of 3 numbers, each a finite number >= 0.5 and <= 2";
  for (const char* bad : {"[1.0, 1.0]", "[1.0, 1.0, 1.0, 1.0]", "[1.0, 0.4, 1.0]",
                          "[1.0, nan, 1.0]", "[1.0, \"x\", 1.0]", "1.0"}) {
    const std::string e = error_of(
        with_line("finger_modulus_factors", std::string("finger_modulus_factors = ") + bad));
    EXPECT_NE(e.find("material.finger_modulus_factors = "), std::string::npos) << e;
    EXPECT_NE(e.find(expected), std::string::npos) << e;
  }
  const std::string second =
      error_of(with_line("finger_modulus_factors", "finger_modulus_factors = [1.0, 0.4, 1.0]"));
  EXPECT_NE(second.find("(element 2 is 0.4"), std::string::npos) << second;
  // A factor other than 1 survives the TOML round trip.
  GripperConfig round = c;
  round.material.finger_modulus_factors = {0.9871, 1.0122, 1.0007};
  EXPECT_EQ(parse_gripper_config(to_toml(round), "again.toml").material.finger_modulus_factors,
            round.material.finger_modulus_factors);
  EXPECT_NE(error_of(with_line("finger_modulus_factors", ""))
                .find("missing key material.finger_modulus_factors"),
            std::string::npos);
}

TEST(GripperConfig, NonFiniteValues) {
  for (const char* v : {"nan", "inf", "-inf"}) {
    const std::string e =
        error_of(with_line("youngs_modulus_mpa", std::string("youngs_modulus_mpa = ") + v));
    EXPECT_NE(e.find("material.youngs_modulus_mpa = "), std::string::npos) << e;
    EXPECT_NE(e.find("expected a finite number > 0"), std::string::npos) << e;
  }
}

// Values that used to pass and then gave silent nonsense: a 1e-300 degree
// sensor read every code as 0, a 1e-300 mm pulley likewise.
// A mesh the dense models cannot hold, and files that are no
// configuration, are refused up front (they ran out of memory before).
TEST(GripperConfig, TooManyElementsAndFilesThatAreNoConfigAreRefused) {
  model::GripperConfig c = load_preset("paper");
  c.mesh.elements_per_segment = 44;
  try {
    parse_gripper_config(to_toml(c), "big.toml");
    ADD_FAILURE();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("mesh.elements_per_segment = 44 with finger.crossbeams = "
                                         "7 makes 1012 elements"),
              std::string::npos)
        << e.what();
  }
  c = load_preset("paper");
  c.twin.mesh = MeshRefinement::uniform(44);
  try {
    parse_gripper_config(to_toml(c), "big.toml");
    ADD_FAILURE();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("twin.contact_flank_elements_per_segment = 44, "
                                         "back_flank_elements_per_segment = 44 and "
                                         "crossbeam_elements = 44 with finger.crossbeams = 7 make "
                                         "1012 elements"),
              std::string::npos)
        << e.what();
  }
  // A config of the uniform twin mesh says what the key became.
  std::string text = to_toml(load_preset("paper"));
  const std::string graded = "contact_flank_elements_per_segment = 4";
  ASSERT_NE(text.find(graded), std::string::npos);
  text.replace(text.find(graded), graded.size(), "elements_per_segment = 4\n" + graded);
  try {
    parse_gripper_config(text, "old.toml");
    ADD_FAILURE();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("twin.elements_per_segment = 4: not allowed here (the "
                                         "twin's mesh is graded"),
              std::string::npos)
        << e.what();
  }
  try {
    load_gripper_config("/dev/zero");
    ADD_FAILURE();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("more than 1048576 bytes"), std::string::npos) << e.what();
  }
  try {
    load_gripper_config(::testing::TempDir());
    ADD_FAILURE();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos) << e.what();
  }
}

TEST(GripperConfig, ASensorRangeOrPulleyTooSmallToMeanAnythingIsRejected) {
  const std::string range = error_of(with_line("range_deg", "range_deg = 1e-300"));
  EXPECT_NE(range.find("sensor.range_deg = 1e-300: expected a finite number >= 1"),
            std::string::npos)
      << range;
  const std::string pulley = error_of(with_line("pulley_radius_mm", "pulley_radius_mm = 0.25"));
  EXPECT_NE(pulley.find("rope.pulley_radius_mm = 0.25: expected a finite number >= 0.5"),
            std::string::npos)
      << pulley;
}

TEST(GripperConfig, ZeroThicknessIsRejected) {
  const std::string e = error_of(with_line("flank_thickness_mm", "flank_thickness_mm = 0"));
  EXPECT_NE(e.find("finger.flank_thickness_mm = 0: expected a finite number > 0"),
            std::string::npos)
      << e;
}

TEST(GripperConfig, UnknownKeysAndTables) {
  std::string e = error_of(with_line("width_mm", "width_mm = 20.0\nheigth_mm = 3"));
  EXPECT_NE(e.find("unknown key finger.heigth_mm = 3"), std::string::npos) << e;
  EXPECT_NE(e.find("height_mm"), std::string::npos) << "lists the known keys: " << e;
  e = error_of(preset() + "\n[gripper]\nfingers = 3\n");
  EXPECT_NE(e.find("unknown key gripper"), std::string::npos) << e;
}

TEST(GripperConfig, MissingTableAndBrokenToml) {
  std::string text = preset();
  text = std::regex_replace(text,
                            std::regex("\\[mesh\\]\n[^\n]*\n[^\n]*\nelements_per_segment = 1"), "");
  EXPECT_NE(error_of(text).find("missing table [mesh]"), std::string::npos) << error_of(text);
  const std::string broken = with_line("height_mm", "height_mm = = 3");
  const std::string e = error_of(broken);
  EXPECT_NE(e.find("my.toml:" + std::to_string(line_number_of(broken, "height_mm = = 3"))),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("not valid TOML"), std::string::npos) << e;
}

TEST(GripperConfig, ImpossibleGeometryIsRejectedWithTheReason) {
  std::string e = error_of(with_line("crossbeam_thickness_mm", "crossbeam_thickness_mm = 12.5"));
  EXPECT_NE(e.find("neighbouring crossbeams overlap"), std::string::npos) << e;
  e = error_of(with_line("flank_thickness_mm", "flank_thickness_mm = 6.5"));
  EXPECT_NE(e.find("top crossbeam"), std::string::npos) << e;
  e = error_of(with_line("hole_inset_mm", "hole_inset_mm = 1.0"));  // inside the back flank
  EXPECT_NE(e.find("rope segment"), std::string::npos) << e;
  e = error_of(with_line("eyelet_standoff_mm", "eyelet_standoff_mm = 1.0"));
  EXPECT_NE(e.find("rope.eyelet_standoff_mm = 1 mm: the eyelets would sit inside the back flank"),
            std::string::npos)
      << e;
  e = error_of(with_line("exit_above_top_crossbeam_mm", "exit_above_top_crossbeam_mm = 30.0"));
  EXPECT_NE(e.find("rope segment"), std::string::npos) << e;
}

TEST(GripperConfig, CustomRoutingIsParsedAndChecked) {
  std::string text = preset();
  for (const char* key :
       {"anchor_inset_mm", "hole_inset_mm", "exit_above_top_crossbeam_mm", "eyelet_standoff_mm"}) {
    text = std::regex_replace(text, std::regex(std::string("\n") + key + " = [^\n]*"), "");
  }
  text = std::regex_replace(text, std::regex("routing = \"zigzag\""), "routing = \"custom\"");
  const std::string good =
      text +
      "\n[[rope.waypoint]]\nattach = \"base\"\nx_mm = 40.0\ny_mm = 0.0\n"
      "[[rope.waypoint]]\nattach = \"node\"\nnode = 2\ndx_mm = 3.0\ndy_mm = 0.0\n"
      "label = \"hole 1\"\n";
  const GripperConfig c = parse_gripper_config(good, "custom.toml");
  ASSERT_EQ(c.rope.custom_waypoints.size(), 2u);
  EXPECT_EQ(c.rope.custom_waypoints[1].label, "hole 1");
  EXPECT_EQ(c.rope.custom_waypoints[1].node, 2);
  // A segment straight through crossbeam 1 and the back flank.
  const std::string through = text +
                              "\n[[rope.waypoint]]\nattach = \"base\"\nx_mm = 40.0\ny_mm = 0.0\n"
                              "[[rope.waypoint]]\nattach = \"base\"\nx_mm = -5.0\ny_mm = 30.0\n";
  const std::string e = error_of(through);
  EXPECT_NE(e.find("passes through"), std::string::npos) << e;
  // Node ids beyond the finger.
  const std::string far =
      text +
      "\n[[rope.waypoint]]\nattach = \"base\"\nx_mm = 40.0\ny_mm = 0.0\n"
      "[[rope.waypoint]]\nattach = \"node\"\nnode = 40\ndx_mm = 0.0\ndy_mm = 0.0\n";
  EXPECT_NE(error_of(far).find("node = 40: expected an interface node id from 1 to 17"),
            std::string::npos)
      << error_of(far);
  // Zigzag keys are not silently ignored with a custom routing.
  const std::string mixed = std::regex_replace(good, std::regex("routing = \"custom\""),
                                               "routing = \"custom\"\nhole_inset_mm = 3.0");
  EXPECT_NE(error_of(mixed).find("rope.hole_inset_mm = 3.0: not allowed here"), std::string::npos)
      << error_of(mixed);
}

TEST(GripperConfig, FilesAndPresetsThatDoNotExist) {
  try {
    load_gripper_config("/nonexistent/gripper.toml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()),
              "/nonexistent/gripper.toml: cannot open the configuration file");
  }
  try {
    load_preset("lab");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), "preset 'lab' does not exist (expected one of: paper)");
  }
}

TEST(GripperConfig, LoadsFromAFile) {
  const std::string path = ::testing::TempDir() + "/gripper.toml";
  {
    std::ofstream out(path);
    out << with_line("crossbeams", "crossbeams = 5");
  }
  const GripperConfig c = load_gripper_config(path);
  EXPECT_EQ(c.finger.crossbeams, 5);
  EXPECT_EQ(c.source, path);
}

TEST(GripperConfig, AnEditReplacesTheValueWhereverAndHoweverItIsWritten) {
  // Every way TOML allows: a plain key (with a comment after the value), a
  // dotted key, an inline table with a non-ASCII string before the value,
  // and an array over several lines.
  const std::string text =
      "# top\n"
      "[material]\n"
      "youngs_modulus_mpa = 35.0   # MPa, from the datasheet\n"
      "finger_modulus_factors = [\n"
      "  1.0,  # finger 1\n"
      "  1.0,\n"
      "  1.0,\n"
      "]\n"
      "[rope]\n"
      "spring = { name = \"Federstahl \u00b5 \u00b0\", pulley_radius_mm = 6.0 } # µ\n"
      "[twin]\n"
      "drive.backlash_mm = 0.1\n";
  const std::string out = edit_config_text(
      text, "lab.toml",
      {{"material.youngs_modulus_mpa", "31.5000", "# calibrated"},
       {"material.finger_modulus_factors", "[0.9900, 1.0100, 1.0000]", "# per finger"},
       {"rope.spring.pulley_radius_mm", "6.2500", ""},
       {"twin.drive.backlash_mm", "0.2500", "# measured"}});
  EXPECT_EQ(out,
            "# top\n"
            "[material]\n"
            "# calibrated\n"
            "youngs_modulus_mpa = 31.5000   # MPa, from the datasheet\n"
            "# per finger\n"
            "finger_modulus_factors = [0.9900, 1.0100, 1.0000]\n"
            "[rope]\n"
            "spring = { name = \"Federstahl \u00b5 \u00b0\", pulley_radius_mm = 6.2500 } # µ\n"
            "[twin]\n"
            "# measured\n"
            "drive.backlash_mm = 0.2500\n");
  // No edits: the text as it was.
  EXPECT_EQ(edit_config_text(text, "lab.toml", {}), text);
}

TEST(GripperConfig, AnEditsNoteGoesAboveTheStatementInTheFilesOwnLineEndings) {
  // The value starts two lines below its statement (after a multi-line
  // string): the note must not land inside the string.
  const std::string text =
      "rope = { name = \"\"\"a\nb\"\"\", pulley_radius_mm = 6.0 }\n"
      "material = { factors = [1.0,\n  1.0], youngs = 30.0 }\n";
  EXPECT_EQ(edit_config_text(text, "lab.toml",
                             {{"rope.pulley_radius_mm", "6.5", "# n1"},
                              {"material.factors", "[0.9, 1.1]", "# n2"},
                              {"material.youngs", "31.0", "# n3"}}),
            "# n1\n"
            "rope = { name = \"\"\"a\nb\"\"\", pulley_radius_mm = 6.5 }\n"
            "# n2\n# n3\n"
            "material = { factors = [0.9, 1.1], youngs = 31.0 }\n");
  // A byte-order mark: not counted in toml++'s columns, kept in front.
  const std::string bom = "\xEF\xBB\xBFmaterial.youngs_modulus_mpa = 35.5\n";
  EXPECT_EQ(edit_config_text(bom, "lab.toml", {{"material.youngs_modulus_mpa", "40.25", "# n"}}),
            "\xEF\xBB\xBF# n\nmaterial.youngs_modulus_mpa = 40.25\n");
  // CRLF lines: the note's lines end the same way.
  EXPECT_EQ(edit_config_text("[rope]\r\nr = 1.0\r\n", "lab.toml", {{"rope.r", "2.0", "# a\n# b"}}),
            "[rope]\r\n# a\r\n# b\r\nr = 2.0\r\n");
}

TEST(GripperConfig, AnEditOfAKeyThatIsNotThereOrOfBrokenTomlIsRefused) {
  const auto error_of_edit = [](const std::string& text, const std::string& path) {
    try {
      edit_config_text(text, "lab.toml", {{path, "1.0", ""}});
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error_of_edit("[material]\nyoungs = 1\n", "material.youngs_modulus_mpa"),
            "lab.toml: no key material.youngs_modulus_mpa to set");
  EXPECT_NE(error_of_edit("[material\n", "material.youngs_modulus_mpa")
                .find("lab.toml:1: not valid TOML"),
            std::string::npos);
  // A table is no value to set (its region would swallow its keys), nor an
  // array of tables.
  EXPECT_EQ(error_of_edit("[material]\nyoungs_modulus_mpa = 1\n", "material"),
            "lab.toml: material is a table, not a value to set");
  EXPECT_EQ(error_of_edit("[[fingers]]\na = 1\n[[fingers]]\na = 2\n", "fingers"),
            "lab.toml: fingers is a table, not a value to set");
  // Neither the value nor the note may bring keys of their own.
  const std::string plain = "[rope]\nr = 1.0\n";
  const auto refused = [&](const ConfigEdit& e) {
    try {
      edit_config_text(plain, "lab.toml", {e});
    } catch (const ConfigError& error) {
      return std::string(error.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(refused({"rope.r", "2\nb = 3", ""}),
            "lab.toml: the new value of rope.r (2\nb = 3) is not one TOML value");
  EXPECT_EQ(refused({"rope.r", "", ""}),
            "lab.toml: the new value of rope.r () is not one TOML value");
  EXPECT_EQ(refused({"rope.r", "2.0", "# fine\nb = 3"}),
            "lab.toml: the note for rope.r must be comment lines, each starting with '#'");
  // Two edits of one value are named.
  EXPECT_EQ(
      [&] {
        try {
          edit_config_text(plain, "lab.toml", {{"rope.r", "2.0", ""}, {"rope.r", "3.0", ""}});
        } catch (const ConfigError& error) {
          return std::string(error.what());
        }
        return std::string("no error");
      }(),
      "lab.toml: the edits of rope.r and rope.r overlap");
}

}  // namespace
}  // namespace ropegrip::model
