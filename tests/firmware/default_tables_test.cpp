// The committed default tables (include/ropegrip/firmware/default_tables.hpp)
// are what the generator makes of the paper preset today, and the constant
// and the blob in that header are the same tables.
#include "ropegrip/firmware/default_tables.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "ropegrip/model/gripper_config.hpp"
#include "ropegrip/sensing/offline/table_generator.hpp"

#ifndef ROPEGRIP_SOURCE_DIR
#error "ROPEGRIP_SOURCE_DIR must name the source tree"
#endif

namespace ropegrip::firmware {
namespace {

std::vector<std::uint8_t> default_blob() {
  return {kDefaultTablesBlob, kDefaultTablesBlob + sizeof kDefaultTablesBlob};
}

TEST(DefaultTables, TheConstantSerialisesToTheBlob) {
  // A field written out of order in the initializer changes the bytes.
  EXPECT_EQ(sensing::tables_blob(kDefaultTables), default_blob());
  sensing::SensingTables parsed;
  ASSERT_EQ(sensing::parse_tables(kDefaultTablesBlob, sizeof kDefaultTablesBlob, &parsed).status,
            sensing::TablesStatus::kOk);
  EXPECT_EQ(sensing::check_tables(kDefaultTables).status, sensing::TablesStatus::kOk);
  EXPECT_EQ(sensing::tables_blob(parsed), default_blob());
}

TEST(DefaultTables, TheCommittedHeaderIsWhatTheGeneratorMakesToday) {
  const model::GripperConfig config = model::load_preset("paper");
  const sensing::SensingTables fresh = sensing::build_sensing_tables(config);
  const std::string path =
      std::string(ROPEGRIP_SOURCE_DIR) + "/include/ropegrip/firmware/generated/paper_tables.hpp";
  std::ifstream in(path);
  ASSERT_TRUE(in) << path;
  std::ostringstream committed;
  committed << in.rdbuf();
  EXPECT_TRUE(committed.str() == sensing::tables_header(fresh, config.source))
      << path << " is stale: regenerate it (see include/ropegrip/firmware/default_tables.hpp)";
}

}  // namespace
}  // namespace ropegrip::firmware
