// The sensing tables: generated from the paper preset, serialised with a
// version and CRC, and every corrupted or inconsistent blob refused without
// touching the tables in use.
#include "ropegrip/sensing/sensing_tables.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "ropegrip/model/gripper_config.hpp"
#include "ropegrip/sensing/offline/table_generator.hpp"
#include "synthetic_tables.hpp"

namespace ropegrip::sensing {
namespace {

// The blob tests run on hand-made tables (fast under the sanitizers); the
// generator is exercised on the preset once.
const SensingTables& blob_tables() {
  static const SensingTables tables = testing::synthetic_tables();
  return tables;
}

const SensingTables& paper_tables() {
  // A coarse table keeps the test fast; the generator's code path is the same.
  static const SensingTables tables = [] {
    TableOptions o;
    o.columns = 10;
    o.levels = 12;
    o.elements_per_segment = 2;
    return build_sensing_tables(model::load_preset("paper"), o);
  }();
  return tables;
}

TEST(Crc32, MatchesTheStandardCheckValue) {
  const char* text = "123456789";
  EXPECT_EQ(crc32(reinterpret_cast<const std::uint8_t*>(text), 9), 0xCBF43926u);
  // Chained calls equal one call over the whole.
  const auto* p = reinterpret_cast<const std::uint8_t*>(text);
  EXPECT_EQ(crc32(p + 4, 5, crc32(p, 4)), 0xCBF43926u);
}

TEST(SensingTables, GeneratedFromThePresetAreValidAndCoverTheContactNodes) {
  const SensingTables& t = paper_tables();
  EXPECT_EQ(check_tables(t).status, TablesStatus::kOk);
  EXPECT_EQ(t.node_count, 7);
  EXPECT_EQ(t.nodes[0].node_id, 10);
  EXPECT_EQ(t.nodes[6].node_id, 16);
  EXPECT_GE(t.column_count, 6);
  EXPECT_EQ(t.level_count, 12);
  EXPECT_EQ(t.rope_sign, -1);  // the rope shortens when the finger is pressed
  // 12-bit ADC over 360° on the pulley: counts per mm of rope.
  EXPECT_NEAR(t.counts_per_rope_mm, 4096.0 / (2.0 * 3.14159265358979) / 6.0, 1.0);
  // Deeper columns reach the top level with more turn (a longer lever).
  for (int j = 1; j < t.column_count; ++j) EXPECT_GT(t.column_s_mm[j], t.column_s_mm[j - 1]);
  EXPECT_GT(t.level_counts[t.level_count - 1], 10.0f * t.level_counts[0]);
}

TEST(SensingTables, BlobRoundTripsBitExactly) {
  const SensingTables& t = blob_tables();
  const std::vector<std::uint8_t> blob = tables_blob(t);
  EXPECT_EQ(blob.size(), tables_blob_size());
  SensingTables parsed;
  SensingTables staging;
  const TablesCheck c = parse_tables(blob.data(), blob.size(), &staging, &parsed);
  ASSERT_EQ(c.status, TablesStatus::kOk) << c.field;
  EXPECT_EQ(tables_blob(parsed), blob);
  EXPECT_EQ(std::memcmp(&parsed.force, &t.force, sizeof t.force), 0);
  // The last field, a calibration's per-finger scale, travels too.
  SensingTables scaled = t;
  scaled.finger_force_correction[2] = -0.03f;
  const std::vector<std::uint8_t> scaled_blob = tables_blob(scaled);
  ASSERT_EQ(parse_tables(scaled_blob.data(), scaled_blob.size(), &parsed).status,
            TablesStatus::kOk);
  EXPECT_EQ(parsed.finger_force_correction[0], 0.0f);
  EXPECT_EQ(parsed.finger_force_correction[2], -0.03f);
}

TEST(SensingTables, EveryCorruptedByteIsRefusedAndLeavesTheTablesAlone) {
  const std::vector<std::uint8_t> good = tables_blob(blob_tables());
  SensingTables in_use = blob_tables();
  const std::vector<std::uint8_t> before = tables_blob(in_use);
  for (size_t i = 0; i < good.size(); i += 7) {
    std::vector<std::uint8_t> bad = good;
    bad[i] ^= 0x5A;
    const TablesCheck c = parse_tables(bad.data(), bad.size(), &in_use);
    EXPECT_NE(c.status, TablesStatus::kOk) << "byte " << i;
  }
  EXPECT_EQ(tables_blob(in_use), before);
}

TEST(SensingTables, TruncatedWrongMagicVersionOrLengthAreNamed) {
  const std::vector<std::uint8_t> good = tables_blob(blob_tables());
  SensingTables out;
  EXPECT_EQ(parse_tables(good.data(), 5, &out).status, TablesStatus::kTooShort);
  EXPECT_EQ(parse_tables(good.data(), good.size() - 1, &out).status, TablesStatus::kTooShort);
  std::vector<std::uint8_t> b = good;
  b[0] = 'X';
  EXPECT_EQ(parse_tables(b.data(), b.size(), &out).status, TablesStatus::kBadMagic);
  b = good;
  b[4] = static_cast<std::uint8_t>(kTablesFormatVersion + 1);
  EXPECT_EQ(parse_tables(b.data(), b.size(), &out).status, TablesStatus::kBadVersion);
  b = good;
  b[6] ^= 1;
  EXPECT_EQ(parse_tables(b.data(), b.size(), &out).status, TablesStatus::kBadLength);
  std::uint8_t small[16];
  std::size_t written = 0;
  EXPECT_EQ(serialize_tables(blob_tables(), small, sizeof small, &written),
            TablesStatus::kBufferTooSmall);
}

TEST(SensingTables, AValidCrcOverInconsistentValuesIsRefusedByField) {
  SensingTables t = blob_tables();
  t.level_counts[3] = t.level_counts[2];  // levels must rise
  std::vector<std::uint8_t> blob(tables_blob_size());
  std::size_t written = 0;
  ASSERT_EQ(serialize_tables(t, blob.data(), blob.size(), &written), TablesStatus::kOk);
  SensingTables out;
  TablesCheck c = parse_tables(blob.data(), blob.size(), &out);
  EXPECT_EQ(c.status, TablesStatus::kBadValue);
  EXPECT_STREQ(c.field, "level_counts");
  EXPECT_EQ(c.index, 3);

  t = blob_tables();
  t.counts_per_rope_mm = std::numeric_limits<float>::quiet_NaN();
  c = check_tables(t);
  EXPECT_STREQ(c.field, "counts_per_rope_mm");
  t = blob_tables();
  t.nodes[1].rope_mm_per_n = 0.0f;  // the paper's method divides by it
  c = check_tables(t);
  EXPECT_STREQ(c.field, "nodes.rope_mm_per_n");
  EXPECT_EQ(c.index, 1);
  t = blob_tables();
  t.smoothing_readings = 3.0f;  // its line would never be readable (weight 4)
  EXPECT_STREQ(check_tables(t).field, "smoothing_readings");
  t = blob_tables();
  t.column_count = kMaxColumns + 1;
  EXPECT_STREQ(check_tables(t).field, "column_count");
  t = blob_tables();
  t.finger_force_correction[1] = -0.6f;  // under half the config's modulus: a wrong config
  c = check_tables(t);
  EXPECT_STREQ(c.field, "finger_force_correction");
  EXPECT_EQ(c.index, 1);
  // The paper method's lengths are integers of 2^-20 mm: a finger up to 2 m.
  t = blob_tables();
  t.tip_y_mm = 2500.0f;
  EXPECT_STREQ(check_tables(t).field, "tip_y_mm");
  t = blob_tables();
  t.tip_x_mm = -2500.0f;
  EXPECT_STREQ(check_tables(t).field, "tip_x_mm");
  // Nodes the MCU's 2^-16 mm cannot tell apart (its nearest-node walk).
  t = blob_tables();
  ASSERT_GE(t.node_count, 3);
  t.nodes[2].s_mm = t.nodes[1].s_mm + 1e-5f;
  c = check_tables(t);
  EXPECT_STREQ(c.field, "nodes.s_mm");
  EXPECT_EQ(c.index, 2);
  t = blob_tables();
  t.nodes[2].distance_to_tip_mm = 2001.0f;
  c = check_tables(t);
  EXPECT_STREQ(c.field, "nodes.distance_to_tip_mm");
  EXPECT_EQ(c.index, 2);
  // The read-outs' Lagrange weights stay small: levels at least 1/16 count
  // apart, each gap within 64 times the one before (a review's tables had
  // two levels a float's step apart, and weights of ±10⁶).
  t = blob_tables();
  t.level_counts[2] = t.level_counts[1] + 0.05f;
  c = check_tables(t);
  EXPECT_STREQ(c.field, "level_counts");
  EXPECT_EQ(c.index, 2);
  t = blob_tables();
  const int last = t.level_count - 1;
  t.level_counts[last] =
      t.level_counts[last - 1] + 65.0f * (t.level_counts[last - 1] - t.level_counts[last - 2]);
  c = check_tables(t);
  EXPECT_STREQ(c.field, "level_counts");
  EXPECT_EQ(c.index, last);
  t.level_counts[last] =
      t.level_counts[last - 1] + 63.0f * (t.level_counts[last - 1] - t.level_counts[last - 2]);
  EXPECT_EQ(check_tables(t).status, TablesStatus::kOk);
}

TEST(SensingTables, TheConfigsFingerModuliBecomeTheForceCorrections) {
  model::GripperConfig c = model::load_preset("paper");
  c.material.finger_modulus_factors = {0.98, 1.0, 1.03};
  TableOptions o;
  o.columns = 4;
  o.levels = 6;
  o.elements_per_segment = 1;
  const SensingTables t = build_sensing_tables(c, o);
  EXPECT_FLOAT_EQ(t.finger_force_correction[0], -0.02f);
  EXPECT_EQ(t.finger_force_correction[1], 0.0f);
  EXPECT_FLOAT_EQ(t.finger_force_correction[2], 0.03f);
  // The responses stay the nominal finger's: the factors are in the
  // correction alone.
  c.material.finger_modulus_factors = {1.0, 1.0, 1.0};
  SensingTables nominal = build_sensing_tables(c, o);
  EXPECT_EQ(nominal.finger_force_correction[0], 0.0f);
  for (int i = 0; i < kFingerCount; ++i)
    nominal.finger_force_correction[i] = t.finger_force_correction[i];
  EXPECT_EQ(tables_blob(nominal), tables_blob(t));
}

TEST(SensingTables, HeaderCarriesTheSameBytes) {
  const std::vector<std::uint8_t> blob = tables_blob(blob_tables());
  const std::string h = tables_header(blob_tables(), "preset:paper");
  EXPECT_NE(h.find("kSensingTablesBlob[" + std::to_string(blob.size()) + "]"), std::string::npos);
  EXPECT_NE(h.find("0x52, 0x47, 0x53, 0x54"), std::string::npos);  // "RGST"
  char last[8];
  std::snprintf(last, sizeof last, "0x%02x,", blob.back());
  EXPECT_NE(h.rfind(last), std::string::npos);
}

// The header's constant (what an MCU keeps in flash) holds every field the
// blob does, the per-finger corrections last: its numbers, read in order,
// end with them (the default tables' test compares the whole constant for
// the preset, whose corrections are all 0).
TEST(SensingTables, TheHeadersConstantCarriesTheForceCorrections) {
  SensingTables t = blob_tables();
  t.finger_force_correction[0] = 0.0f;
  t.finger_force_correction[1] = -0.125f;
  t.finger_force_correction[2] = 0.25f;
  const std::string text = tables_initializer(t);
  std::vector<double> numbers;
  for (const char* c = text.c_str(); *c != '\0';) {
    if (*c == '{' || *c == '}' || *c == ',' || *c == ' ' || *c == '\n') {
      ++c;
      continue;
    }
    char* end = nullptr;
    numbers.push_back(std::strtod(c, &end));
    ASSERT_NE(end, c) << "not a number at: " << std::string(c).substr(0, 20);
    c = end;
    if (*c == 'f') ++c;
  }
  ASSERT_GE(numbers.size(), 3u);
  EXPECT_EQ(numbers[numbers.size() - 3], 0.0);
  EXPECT_EQ(numbers[numbers.size() - 2], -0.125);
  EXPECT_EQ(numbers[numbers.size() - 1], 0.25);
}

TEST(SensingTables, GeneratorOptionsOutOfRangeAreNamed) {
  const model::GripperConfig c = model::load_preset("paper");
  TableOptions o;
  o.columns = 1;
  try {
    build_sensing_tables(c, o);
    FAIL() << "expected invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("table columns 1"), std::string::npos) << e.what();
  }
  o = TableOptions{};
  o.table_diameter_mm = -3.0;
  EXPECT_THROW(build_sensing_tables(c, o), std::invalid_argument);
  o = TableOptions{};
  o.smoothing_readings = 2.0f;
  EXPECT_THROW(build_sensing_tables(c, o), std::invalid_argument);
  model::GripperConfig wide = c;
  wide.sensor.adc_bits = 16;
  try {
    build_sensing_tables(wide, TableOptions{});
    FAIL() << "expected invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sensor.adc_bits = 16"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace ropegrip::sensing
