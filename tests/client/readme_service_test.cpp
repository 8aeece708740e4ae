// The README's service examples run as written on a fresh database: the V2V4Real block (two
// runs, then compare, tracks, export), the sweep block and the history block (show, tag, runs
// with filters, compare per sequence, --db, delete), in that order against one new server, with
// this build's binaries for build/bin/ and CDKF_DATA for ../shared/data. Skipped without
// CDKF_DATA (the blocks read the real V2V4Real data).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "readme_blocks.h"
#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

namespace fs = std::filesystem;

TEST(ReadmeServiceTest, TheServiceAndHistoryExamplesRunAsWrittenOnAFreshDatabase) {
  const std::string data = testing::EnvFolder("CDKF_DATA");
  if (data.empty() || !fs::is_directory(data + "/v2v4real/train")) {
    GTEST_SKIP() << "CDKF_DATA is unset or has no v2v4real/train folder";
  }
  const std::string readme = testing::Readme();
  std::string script;
  for (const char* heading : {"To run the service on the real V2V4Real data",
                              "A sweep's grid names the preset", "### History you can search"}) {
    const std::string block = testing::ShellBlockAfter(readme, heading);
    ASSERT_FALSE(block.empty()) << "README.md has no sh block after '" << heading << "'";
    script += block;
  }
  const std::string bin = fs::path(testing::BinPath("cdkf")).parent_path().string() + "/";
  testing::ReplaceAll(&script, "build/bin/", bin);
  testing::ReplaceAll(&script, "../shared/data", fs::absolute(data).string());

  testing::TempDir tmp;
  const std::string partition = "cdkf-readme-" + std::to_string(::getpid());
  // The database where the history block's `--db cdkf.sqlite` finds it: in the script's folder.
  testing::ServerProcess server(tmp.File("cdkf.sqlite"), partition);
  std::ofstream(tmp.File("readme.sh")) << script;
  std::string out;
  const int rc = support::Shell("cd " + tmp.path() + " && CDKF_PARTITION=" + partition +
                                    " CDKF_CREDENTIALS=" + tmp.File("cred") +
                                    " bash -euo pipefail readme.sh 2>&1",
                                &out);
  ASSERT_EQ(rc, 0) << script << "\n" << out;

  // What the blocks did: runs 1 and 2 compared, run 1 exported and tagged, run 2 deleted.
  EXPECT_NE(out.find("baseline run 1 'v2v4real-train-cdkf'"), std::string::npos) << out;
  EXPECT_TRUE(fs::exists(tmp.File("out/run1/0000.txt")));
  EXPECT_NE(out.find("cdkf tag: run 1 tags: best=yes split=train"), std::string::npos) << out;
  EXPECT_NE(out.find("cdkf delete: run 2 deleted"), std::string::npos) << out;
  const std::string csv = testing::ReadAll(tmp.File("runs.csv"));
  EXPECT_EQ(
      csv.rfind("id,status,preset,frames,sAMOTA (3d),MOTA (3d),HOTA (3d),created,name,tags\r\n", 0),
      0u)
      << csv;
  EXPECT_NE(out.find("id  name"), std::string::npos) << out;  // runs --columns
  EXPECT_NE(out.find("sAMOTA (ab3dmot)"), std::string::npos) << out;
  std::string listing;
  ASSERT_EQ(support::Shell(testing::BinPath("cdkf") + " runs --json --db " +
                               tmp.File("cdkf.sqlite") + " 2>/dev/null",
                           &listing),
            0);
  const nlohmann::json runs = nlohmann::json::parse(listing);
  EXPECT_EQ(runs["total"], 5) << listing;  // 2 + the sweep's 4, less the deleted one
  EXPECT_EQ(server.Stop(), 0);
}

}  // namespace
}  // namespace cdkf::client
