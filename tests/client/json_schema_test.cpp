// One JSON contract for scripts: every command's --json output, through the real binaries and a
// real server, is checked against its schema under schema/json/ with schema/json/validate.py
// (Debian's python3-jsonschema), and the shapes scripts rely on are asserted: the run id is
// always run.id, counts and count deltas are integers, status --json answers when the server is
// down, gate --json prints to stdout.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "readme_blocks.h"
#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

using nlohmann::json;

const std::string kSchemaDir = std::string(CDKF_SAMPLE_DIR) + "/../../schema/json";

class JsonSchemaTest : public ::testing::Test {
 protected:
  // The validator's verdict on `text` against schema `name`: 0 valid, else its messages in *why.
  int Validate(const std::string& name, const std::string& text, std::string* why) {
    const std::string file = tmp_.File("doc-" + std::to_string(++docs_) + ".json");
    std::ofstream(file) << text;
    return support::Shell(
        "/usr/bin/python3 " + kSchemaDir + "/validate.py " + name + " " + file + " 2>&1", why);
  }
  // Runs `cdkf ARGS` (stdout only), expects `code`, and checks its output against `schema`.
  json Checked(const std::string& schema, const std::string& args, int code = 0) {
    std::string out, why;
    EXPECT_EQ(support::Shell(testing::BinPath("cdkf") + " " + args + " 2>/dev/null", &out), code)
        << args << "\n"
        << out;
    EXPECT_EQ(Validate(schema, out, &why), 0) << "cdkf " << args << "\n" << why << "\n" << out;
    ++checked_;
    return json::parse(out, nullptr, false);
  }

  testing::TempDir tmp_;
  std::string dummy_;  // output of commands whose JSON is not checked
  int docs_ = 0;
  int checked_ = 0;
};

TEST_F(JsonSchemaTest, TheValidatorRefusesWhatTheSchemaDoesNotAllow) {
  std::string why;
  ASSERT_EQ(Validate("delete", R"({"deleted": 3})", &why), 0)
      << why << " (is python3-jsonschema installed? scripts/install-deps.sh installs it)";
  EXPECT_EQ(Validate("delete", R"({"deleted": 3.0})", &why), 1) << why;
  EXPECT_NE(why.find("deleted"), std::string::npos) << why;
  EXPECT_EQ(Validate("runs", R"({"runs": [], "total": 1.5, "offset": 0})", &why), 1) << why;
  EXPECT_EQ(Validate("runs", R"([])", &why), 1) << why;  // the array of earlier versions
  EXPECT_EQ(Validate("nosuch", "{}", &why), 2) << why;
}

TEST_F(JsonSchemaTest, EveryCommandsJsonFollowsItsSchema) {
  const std::string partition = "cdkf-schema-" + std::to_string(::getpid());
  const std::string db = tmp_.File("cdkf.sqlite");
  testing::ServerProcess server(db, partition);
  const std::string s = CDKF_SAMPLE_DIR;
  const std::string p =
      " --partition " + partition + " --timeout 10000 --credentials " + tmp_.File("cred");
  const std::string det = " --det ego=" + s + "/detection/ego --det 1=" + s + "/detection/1";
  const std::string data = det + " --labels " + s + "/label --seqmap " + s + "/seqmap.txt";
  const std::string files = " --labels " + s + "/label --seqmap " + s + "/seqmap.txt";

  // submit: {run, evaluation}; the run id is run.id as everywhere.
  const json one = Checked("submit", "submit --json --name one --tag k=v" + data + p);
  EXPECT_EQ(one["run"]["id"], 1);
  EXPECT_EQ(one["run"]["tags"]["k"], "v");
  Checked("submit", "submit --json --name two --preset ab3dmot" + data + p);
  const json unlabelled =
      Checked("submit", "submit --json --name three --seqmap " + s + "/seqmap.txt" + det + p);
  EXPECT_EQ(unlabelled["evaluation"]["evaluated"], false);

  // The history commands.
  Checked("summary", "summary 1 --json" + p);
  Checked("summary", "summary 3 --json" + p);
  const json shown = Checked("summary", "show 2 --json" + p);
  EXPECT_TRUE(shown["config"].is_object());
  // The default preset (cdkf) uses learned weights and an error model: both hashes.
  const json hashed = Checked("summary", "show 1 --json" + p);
  EXPECT_EQ(hashed["config"]["tracker"]["weights_sha256"].get<std::string>().size(), 64u);
  EXPECT_EQ(hashed["config"]["error_model_sha256"].get<std::string>().size(), 64u);
  const json cmp = Checked("compare", "compare 1 2 --json" + p);
  EXPECT_TRUE(cmp["runs"][1]["delta"]["3d"]["fp"].is_number_integer());
  const json runs = Checked("runs", "runs --json --sort samota:desc --limit 2" + p);
  EXPECT_EQ(runs["total"], 3);
  Checked("runs", "runs --json --where 'samota>=0' --tag k" + p);
  const json columns =
      Checked("runs", "runs --json --columns id,3d.hota,tag.k,config.tracker.max_age,tags" + p);
  EXPECT_EQ(columns["runs"][0]["columns"]["tag.k"], "v");
  Checked("tracks", "tracks 1 --sequence 0000 --json" + p);
  Checked("tracks", "tracks 1 --sequence 0000 --frame 5 --json" + p);
  const json exported =
      Checked("export", "export 1 --out " + tmp_.File("exported") + " --json" + p);
  EXPECT_EQ(exported["files"].size(), 3u);
  Checked("tag", "tag 1 best=yes --note hello --json" + p);
  // The same from the database file.
  Checked("summary", "summary 1 --json --db " + db);
  Checked("runs", "runs --json --db " + db);
  Checked("compare", "compare 2 1 --json --db " + db);

  // status: up, with every duration named in ms; down, still a JSON answer (exit 3).
  const json up = Checked("status", "status --json" + p);
  EXPECT_EQ(up["up"], true);
  const json down =
      Checked("status", "status --json --timeout 300 --partition nobody-" + partition, 3);
  EXPECT_EQ(down["up"], false);

  // eval and gate, offline and of a run; gate --json to stdout, or to a file.
  const std::string results = tmp_.File("results");
  ASSERT_EQ(testing::RunBinary("track" + det + " --seqmap " + s + "/seqmap.txt --out " + results,
                               &dummy_),
            0);
  const json ev = Checked("eval", "eval --json --results " + results + files);
  EXPECT_TRUE(ev["metrics"]["tp"].is_number_integer());
  Checked("eval", "eval --json --per-recall --protocol 3d --results " + results + files);
  const json gate =
      Checked("gate", "gate --json --require 'samota>=1' --results " + results + files);
  EXPECT_EQ(gate["pass"], true);
  Checked("gate", "gate --json --run 1 --protocol 3d --require 'samota>=1'" +
                      p.substr(0, p.find(" --credentials")));
  const std::string baseline = tmp_.File("baseline.json");
  std::ofstream(baseline) << ev.dump();
  Checked("gate",
          "gate --json --require 'samota>=1000' --baseline " + baseline + " --results " + results +
              files,
          1);
  ASSERT_EQ(testing::RunBinary("gate --require 'samota>=1' --json " + tmp_.File("gate.json") +
                                   " --results " + results + files,
                               &dummy_),
            0)
      << dummy_;
  const std::string report = testing::ReadAll(tmp_.File("gate.json"));
  std::string why;
  EXPECT_EQ(Validate("gate", report, &why), 0) << why;
  EXPECT_NE(dummy_.find("gate: PASS"), std::string::npos) << "the file form prints the table";

  // sweep and dataset-stats.
  const std::string grid = tmp_.File("grid.json");
  std::ofstream(grid) << R"({"preset": "ab3dmot", "grid": {"tracker.min_hits": [1, 3]}})";
  const json sweep = Checked("sweep", "sweep --json --config-grid " + grid + data + " --name sw" +
                                          p.substr(0, p.find(" --credentials")));
  EXPECT_EQ(sweep["runs"].size(), 2u);
  Checked("dataset-stats", "dataset-stats " + s + " --json");
  const json cv =
      Checked("cv", "cv --json --data " + s +
                        " --folds 3 --refit error-model --preset ab3dmot --preset cdkf");
  EXPECT_EQ(cv["candidates"].size(), 2u);

  // delete last: the run is gone.
  Checked("delete", "delete 3 --json" + p);
  EXPECT_EQ(server.Stop(), 0);
  EXPECT_GE(checked_, 25);
}

}  // namespace
}  // namespace cdkf::client
