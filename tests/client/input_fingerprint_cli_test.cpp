// A run says what it ran on (issue 30, item 1, its fingerprints): through the real server, two
// runs of the same files, one of them from a copy under another folder, store the same input
// fingerprints; a run of the ego alone stores another input with the ego's digest unchanged;
// `cdkf show` prints them.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

using nlohmann::json;

int Stdout(const std::string& args, std::string* out) {
  return support::Shell(testing::BinPath("cdkf") + " " + args + " 2>/dev/null", out);
}

TEST(InputFingerprintCliTest, TheSameFilesAnywhereGiveTheSameFingerprintsAndTheEgoAloneAnother) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-fingerprint-" + std::to_string(::getpid());
  testing::ServerProcess server(tmp.File("cdkf.sqlite"), partition);
  const std::string s = CDKF_SAMPLE_DIR;
  std::filesystem::copy(s, tmp.File("copy"), std::filesystem::copy_options::recursive);
  const std::string c = tmp.File("copy");
  const std::string p = " --preset ab3dmot --json --timeout 20000 --partition " + partition;
  const auto input_of = [&](const std::string& args) {
    std::string out;
    EXPECT_EQ(Stdout("submit " + args + p, &out), 0) << out;
    const json j = json::parse(out, nullptr, false);
    return j.is_object() ? j["evaluation"]["input"] : json();
  };
  const json both = input_of("--name both --det ego=" + s + "/detection/ego --det 1=" + s +
                             "/detection/1 --labels " + s + "/label --seqmap " + s + "/seqmap.txt");
  const json copied =
      input_of("--name copy --det ego=" + c + "/detection/ego --det 1=" + c +
               "/detection/1 --labels " + c + "/label --seqmap " + c + "/seqmap.txt");
  const json ego = input_of("--name ego --det ego=" + s + "/detection/ego --labels " + s +
                            "/label --seqmap " + s + "/seqmap.txt");
  ASSERT_TRUE(both.is_object()) << both.dump();
  EXPECT_EQ(both, copied);
  EXPECT_EQ(both["frames"], 120);
  EXPECT_EQ(both["agents"].size(), 2u);
  EXPECT_EQ(both["sequences"]["list"].size(), 3u);
  ASSERT_TRUE(ego.is_object()) << ego.dump();
  EXPECT_EQ(ego["agents"].size(), 1u);
  EXPECT_NE(ego["sha256"], both["sha256"]);
  EXPECT_EQ(ego["agents"][0]["sha256"], both["agents"][0]["sha256"]);
  EXPECT_EQ(ego["labels"], both["labels"]);
  EXPECT_EQ(ego["sequences"], both["sequences"]);
  // runs --dataset takes the fingerprint: the two runs of the same data, not the ego's.
  std::string listed;
  ASSERT_EQ(Stdout("runs --json --dataset " + both["sha256"].get<std::string>() + " --partition " +
                       partition,
                   &listed),
            0)
      << listed;
  const json runs = json::parse(listed)["runs"];
  ASSERT_EQ(runs.size(), 2u) << listed;
  EXPECT_EQ(runs[0]["name"], "both");
  EXPECT_EQ(runs[1]["name"], "copy");
  ASSERT_EQ(Stdout("runs --json --where 'input==" + ego["sha256"].get<std::string>() +
                       "' --partition " + partition,
                   &listed),
            0)
      << listed;
  EXPECT_EQ(json::parse(listed)["runs"].size(), 1u) << listed;
  // compare refuses runs of other detections although sequences, frames and labels agree.
  std::string compared;
  EXPECT_EQ(testing::RunBinary("compare 1 2 --partition " + partition, &compared), 0) << compared;
  EXPECT_EQ(testing::RunBinary("compare 1 3 --partition " + partition, &compared), 2) << compared;
  EXPECT_NE(compared.find("input fingerprint"), std::string::npos) << compared;
  EXPECT_EQ(compared.find("labels fingerprint"), std::string::npos) << compared;
  // Where the data came from, as given and resolved: run 1's folders were absolute already;
  // run 4 names them relative to its working directory.
  std::string out4;
  ASSERT_EQ(support::Shell("cd " + tmp.path() + " && " + testing::BinPath("cdkf") +
                               " submit --name relative --det ego=copy/detection/ego --det "
                               "1=copy/detection/1 --labels copy/label --seqmap copy/seqmap.txt" +
                               p + " 2>/dev/null",
                           &out4),
            0)
      << out4;
  std::string shown4;
  ASSERT_EQ(Stdout("show 4 --json --partition " + partition, &shown4), 0) << shown4;
  const json agents = json::parse(shown4)["run"]["agents"];
  ASSERT_EQ(agents.size(), 2u) << shown4;
  EXPECT_EQ(agents[0]["name"], "ego");
  EXPECT_EQ(agents[0]["folder"], "copy/detection/ego");
  EXPECT_EQ(agents[0]["absolute"],
            std::filesystem::canonical(tmp.File("copy/detection/ego")).string());
  EXPECT_EQ(agents[1]["name"], "1");
  EXPECT_EQ(json::parse(shown4)["evaluation"]["input"], both);
  std::string shown;
  ASSERT_EQ(testing::RunBinary("show 1 --partition " + partition, &shown), 0) << shown;
  EXPECT_NE(shown.find(both["sha256"].get<std::string>()), std::string::npos) << shown;
  EXPECT_NE(shown.find(" ego=" + s + "/detection/ego, 1=" + s + "/detection/1"), std::string::npos)
      << shown;
  EXPECT_EQ(server.Stop(), 0);
}

}  // namespace
}  // namespace cdkf::client
