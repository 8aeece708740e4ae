// The table of configuration keys: configs/README.md is what it generates, and the table's
// shape that reading relies on (each section's rows together, no key twice).
#include "cdkf/dataset/config_params.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

namespace cdkf::dataset {
namespace {

// configs/README.md of the source tree (CDKF_SAMPLE_DIR is its data/sample).
std::string ReferenceFile() {
  return (std::filesystem::path(CDKF_SAMPLE_DIR).parent_path().parent_path() / "configs" /
          "README.md")
      .string();
}

TEST(ConfigReferenceTest, ConfigsReadmeIsWhatTheTableGenerates) {
  std::ifstream in(ReferenceFile());
  ASSERT_TRUE(in) << ReferenceFile();
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(), ConfigReference())
      << ReferenceFile() << " is not current: regenerate it with "
      << "build/bin/cdkf track --print-config-reference > configs/README.md";
}

TEST(ConfigReferenceTest, EveryKeyIsInTheReference) {
  tracker::CdkfParams params;
  const std::string reference = ConfigReference();
  for (const ConfigParam& p : ConfigParams(&params)) {
    EXPECT_NE(reference.find("| `" + std::string(p.key) + "` |"), std::string::npos) << p.key;
  }
}

TEST(ConfigParamsTest, EachSectionsRowsAreTogetherAndNoKeyIsTwice) {
  tracker::CdkfParams params;
  std::set<std::string> sections_done, keys;
  std::string section;
  for (const ConfigParam& p : ConfigParams(&params)) {
    if (p.section != section) {
      sections_done.insert(section);
      section = p.section;
      EXPECT_FALSE(sections_done.count(section)) << "section " << section << " comes twice";
    }
    EXPECT_TRUE(keys.insert(section + "." + p.key).second) << section << "." << p.key;
    EXPECT_STRNE(p.meaning, "") << section << "." << p.key;
  }
}

}  // namespace
}  // namespace cdkf::dataset
