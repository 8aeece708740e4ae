// History you can search, through the real binaries and server: submit --tag/--note, cdkf show,
// cdkf tag, runs --tag/--dataset/--where/--sort/--limit/--offset, compare of three runs overall
// and per sequence, cdkf delete, export in cdkf track's line order, and every query command on
// the database file read-only (--db) with the same answers as the server's.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cdkf/dataset/error_model_io.h"
#include "cdkf/dataset/learned_kf_io.h"
#include "cdkf/version.h"
#include "readme_blocks.h"
#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

using nlohmann::json;

// stdout only.
int Cdkf(const std::string& args, std::string* out) {
  return support::Shell(testing::BinPath("cdkf") + " " + args + " 2>/dev/null", out);
}

std::vector<int64_t> Ids(const json& listing) {
  std::vector<int64_t> ids;
  for (const json& r : listing["runs"]) ids.push_back(r["id"].get<int64_t>());
  return ids;
}

TEST(HistoryCliTest, TagsNotesFiltersSortPagesShowCompareDeleteAndTheFileReadOnly) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-history-" + std::to_string(::getpid());
  const std::string db = tmp.File("cdkf.sqlite");
  testing::ServerProcess server(db, partition);
  const std::string s = CDKF_SAMPLE_DIR;
  const std::string p =
      " --partition " + partition + " --timeout 10000 --credentials " + tmp.File("cred");
  const std::string data = " --det ego=" + s + "/detection/ego --det 1=" + s +
                           "/detection/1 --labels " + s + "/label --seqmap " + s + "/seqmap.txt";
  std::string out;
  // Three runs: two presets tagged by split, one without a tag or labels' difference.
  ASSERT_EQ(testing::RunBinary("submit" + data +
                                   " --preset cdkf --name full --tag split=val "
                                   "--tag owner=lab --note 'first try'" +
                                   p,
                               &out),
            0)
      << out;
  ASSERT_EQ(testing::RunBinary("submit" + data +
                                   " --preset ab3dmot --name baseline "
                                   "--tag split=val" +
                                   p,
                               &out),
            0)
      << out;
  ASSERT_EQ(testing::RunBinary("submit" + data + " --preset cdkf-paper --name paper" + p, &out), 0)
      << out;
  // Bad tags are refused before anything is sent.
  EXPECT_EQ(testing::RunBinary("submit" + data + " --name x --tag 'bad key=1'" + p, &out), 2);
  EXPECT_NE(out.find("tag bad key"), std::string::npos) << out;
  EXPECT_EQ(testing::RunBinary("submit" + data + " --name x --tag novalue" + p, &out), 2);

  // cdkf show: the whole record, with both programs' builds (version and commit), the source
  // under test and the SHA-256 of the weights the configuration uses, the built-in ones too.
  const std::string weights_sha256 = *dataset::LearnedKfSha256("builtin");
  const std::string error_model_sha256 = *dataset::ErrorModelSha256("builtin");
  const auto line = [](const std::string& label, const std::string& value) {
    return "\n" + label + std::string(19 - label.size(), ' ') + value + "\n";
  };
  ASSERT_EQ(Cdkf("show 1" + p, &out), 0);
  for (const std::string& want : std::vector<std::string>{
           "full", "split=val", "owner=lab", "first try", "configuration:", "\"graph_fusion\"",
           "sAMOTA", line("server build", kBuild), line("client build", kBuild),
           "\nsource under test  ",
           line("weights", "tracker builtin sha256:" + weights_sha256 +
                               ", error model builtin sha256:" + error_model_sha256)}) {
    EXPECT_NE(out.find(want), std::string::npos) << want << "\n" << out;
  }
  ASSERT_EQ(Cdkf("show 1 --json" + p, &out), 0);
  const json shown = json::parse(out);
  EXPECT_TRUE(shown["config"].is_object());
  EXPECT_EQ(shown["run"]["tags"], (json{{"owner", "lab"}, {"split", "val"}}));
  EXPECT_EQ(shown["run"]["note"], "first try");
  EXPECT_EQ(shown["run"]["client_version"], kBuild);
  EXPECT_EQ(shown["run"]["software_version"], kBuild);
  EXPECT_EQ(shown["config"]["tracker"]["weights_sha256"], weights_sha256);
  EXPECT_EQ(shown["config"]["error_model_sha256"], error_model_sha256);
  // The baseline uses no weights: none are named.
  ASSERT_EQ(Cdkf("show 2 --json" + p, &out), 0);
  EXPECT_FALSE(json::parse(out)["config"]["tracker"].contains("weights_sha256")) << out;

  // Filters, sort and pages.
  ASSERT_EQ(Cdkf("runs --json --tag split=val" + p, &out), 0);
  EXPECT_EQ(Ids(json::parse(out)), (std::vector<int64_t>{1, 2}));
  ASSERT_EQ(Cdkf("runs --json --tag owner" + p, &out), 0);
  EXPECT_EQ(Ids(json::parse(out)), (std::vector<int64_t>{1}));
  ASSERT_EQ(Cdkf("runs --json --sort samota:desc" + p, &out), 0);
  const json by_samota = json::parse(out);
  ASSERT_EQ(by_samota["runs"].size(), 3u);
  for (size_t i = 1; i < 3; ++i) {
    EXPECT_GE(by_samota["runs"][i - 1]["metrics"]["samota"].get<double>(),
              by_samota["runs"][i]["metrics"]["samota"].get<double>());
  }
  EXPECT_TRUE(by_samota["runs"][0]["metrics"]["ids"].is_number_integer());
  const double second = by_samota["runs"][1]["metrics"]["samota"].get<double>();
  ASSERT_EQ(Cdkf("runs --json --where 'samota>=" + std::to_string(second - 0.001) + "'" + p, &out),
            0);
  EXPECT_EQ(json::parse(out)["total"], 2);
  ASSERT_EQ(Cdkf("runs --json --where 'config.graph_fusion.anchor_weight>0' --where "
                 "'preset!=ab3dmot'" +
                     p,
                 &out),
            0);
  const std::vector<int64_t> fused = Ids(json::parse(out));
  EXPECT_EQ(std::count(fused.begin(), fused.end(), 2), 0);
  ASSERT_EQ(Cdkf("runs --json --limit 1 --offset 1" + p, &out), 0);
  const json page = json::parse(out);
  EXPECT_EQ(Ids(page), (std::vector<int64_t>{2}));
  EXPECT_EQ(page["total"], 3);
  EXPECT_EQ(page["offset"], 1);
  EXPECT_EQ(testing::RunBinary("runs --limit 1" + p, &out), 0);
  EXPECT_NE(out.find("runs 1-1 of 3; the next page: --offset 1"), std::string::npos) << out;
  ASSERT_EQ(Cdkf("runs --json --dataset seqmap.txt --name base" + p, &out), 0);
  EXPECT_EQ(Ids(json::parse(out)), (std::vector<int64_t>{2}));
  EXPECT_EQ(testing::RunBinary("runs --where 'samota>>1'" + p, &out), 2);
  EXPECT_EQ(testing::RunBinary("runs --where 'nosuch>=1'" + p, &out), 2);
  EXPECT_NE(out.find("unknown key 'nosuch'"), std::string::npos) << out;
  EXPECT_EQ(testing::RunBinary("runs --sort samota:up" + p, &out), 2);
  ASSERT_EQ(Cdkf("runs --csv" + p, &out), 0);
  // Issue 30: the headings named no protocol, and HOTA (a --sort key) was not shown.
  EXPECT_EQ(
      out.rfind("id,status,preset,frames,sAMOTA (3d),MOTA (3d),HOTA (3d),created,name,tags\r\n", 0),
      0u)
      << out;
  // --columns: any key --where takes, metrics in any protocol named in their heading.
  ASSERT_EQ(Cdkf("runs --csv --columns id,ab3dmot.samota,HOTA,tag.split,config.tracker.motion,"
                 "config.tracker.max_age,iou" +
                     p,
                 &out),
            0);
  EXPECT_EQ(out.rfind("id,sAMOTA (ab3dmot),HOTA (3d),tag.split,config.tracker.motion,"
                      "config.tracker.max_age,iou\r\n",
                      0),
            0u)
      << out;
  EXPECT_NE(out.find("\r\n1,"), std::string::npos) << out;
  EXPECT_NE(out.find(",val,learned,2,0.25\r\n"), std::string::npos) << out;  // run 1 (cdkf)
  EXPECT_NE(out.find(",val,cv,2,0.25\r\n"), std::string::npos) << out;       // run 2 (ab3dmot)
  EXPECT_NE(out.find(",-,learned,2,0.25\r\n"), std::string::npos) << out;    // run 3: no split
  ASSERT_EQ(Cdkf("runs --json --columns ab3dmot.mota,config.tracker.motion,tag.split" + p, &out),
            0);
  const json columns = json::parse(out);
  EXPECT_EQ(columns["runs"][0]["columns"]["config.tracker.motion"], "learned");
  EXPECT_EQ(columns["runs"][0]["columns"]["tag.split"], "val");
  EXPECT_TRUE(columns["runs"][0]["columns"]["ab3dmot.mota"].is_number()) << out;
  EXPECT_FALSE(columns["runs"][2]["columns"].contains("tag.split")) << out;
  EXPECT_EQ(testing::RunBinary("runs --columns id,nosuch" + p, &out), 2);
  EXPECT_NE(out.find("column 'nosuch': unknown key 'nosuch'"), std::string::npos) << out;
  EXPECT_NE(out.find("tag.KEY; config.PATH"), std::string::npos) << out;

  // cdkf tag: set, replace, remove and the note; another user's client is refused.
  ASSERT_EQ(Cdkf("tag 2 best=yes split=test --note 'the baseline'" + p, &out), 0);
  ASSERT_EQ(Cdkf("tag 2 --remove best --json" + p, &out), 0);
  EXPECT_EQ(json::parse(out)["tags"], (json{{"split", "test"}}));
  EXPECT_EQ(json::parse(out)["note"], "the baseline");
  EXPECT_EQ(testing::RunBinary("tag 2 x=1 --partition " + partition + " --credentials " +
                                   tmp.File("other") + " --timeout 10000",
                               &out),
            4);
  EXPECT_NE(out.find("belongs to another client"), std::string::npos) << out;
  EXPECT_EQ(testing::RunBinary("tag 2" + p, &out), 2);  // nothing to change
  ASSERT_EQ(Cdkf("runs --json --tag split=val" + p, &out), 0);
  EXPECT_EQ(Ids(json::parse(out)), (std::vector<int64_t>{1}));

  // compare of three runs: each against the first, counts as integers, intervals, per sequence.
  ASSERT_EQ(Cdkf("compare 1 2 3 --json" + p, &out), 0);
  const json cmp = json::parse(out);
  ASSERT_EQ(cmp["runs"].size(), 3u);
  EXPECT_EQ(cmp["baseline"], 1);
  EXPECT_EQ(cmp["runs"][0]["delta"]["3d"]["samota"], 0.0);
  for (int k : {1, 2}) {
    const json& r = cmp["runs"][k];
    EXPECT_TRUE(r["delta"]["3d"]["ids"].is_number_integer());
    EXPECT_EQ(r["delta"]["3d"]["ids"].get<int64_t>(),
              r["evaluation"]["overall"]["3d"]["ids"].get<int64_t>() -
                  cmp["runs"][0]["evaluation"]["overall"]["3d"]["ids"].get<int64_t>());
    EXPECT_FALSE(r["evaluation"]["per_sequence"].empty());
    EXPECT_TRUE(r["interval"]["3d"]["samota"].is_array()) << r["interval"];
  }
  ASSERT_EQ(Cdkf("compare 1 2 3 --per-sequence --metric mota" + p, &out), 0);
  EXPECT_NE(out.find("MOTA per sequence"), std::string::npos) << out;
  EXPECT_NE(out.find("run 3"), std::string::npos) << out;
  // One sequence each has no interval: the per-sequence deltas are not marked.
  EXPECT_NE(out.find("MOTA per sequence (one sequence each: no interval, no mark)"),
            std::string::npos)
      << out;
  EXPECT_EQ(testing::RunBinary("compare 1" + p, &out), 2);

  // summary --per-sequence is one table; --csv the same rows.
  ASSERT_EQ(Cdkf("summary 1 --per-sequence" + p, &out), 0);
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1 + 1 + 2 * (1 + 3)) << out;  // 3 sequences
  ASSERT_EQ(Cdkf("summary 1 --per-sequence --csv" + p, &out), 0);
  EXPECT_EQ(out.rfind("scope,protocol,sAMOTA,AMOTA,AMOTP,MOTA,MOTP,MT,ML,IDS,FRAG,TP,FP,FN,"
                      "Recall,Prec,HOTA,DetA,AssA,LocA,IDF1\r\n",
                      0),
            0u)
      << out;

  // export writes what cdkf track writes, line for line.
  ASSERT_EQ(Cdkf("track" + data.substr(0, data.find(" --labels")) + " --seqmap " + s +
                     "/seqmap.txt --preset cdkf --out " + tmp.File("offline"),
                 &out),
            0);
  ASSERT_EQ(Cdkf("export 1 --out " + tmp.File("exported") + p, &out), 0);
  int files = 0;
  for (const auto& f : std::filesystem::directory_iterator(tmp.File("offline"))) {
    const std::string name = f.path().filename().string();
    EXPECT_EQ(testing::ReadAll(tmp.File("exported/" + name)), testing::ReadAll(f.path().string()))
        << name;
    ++files;
  }
  EXPECT_EQ(files, 3);

  // The database file read-only: the same answers as the server's, and nothing written.
  for (const std::string q :
       {"runs --json --sort samota:desc",
        "runs --json --columns 3d.hota,config.tracker.motion,tag.split,tags", "summary 2 --json",
        "show 1 --json", "compare 1 3 --json", "tracks 1 --sequence 0001 --json"}) {
    std::string from_server, from_file;
    ASSERT_EQ(Cdkf(q + p, &from_server), 0) << q;
    ASSERT_EQ(Cdkf(q + " --db " + db, &from_file), 0) << q;
    EXPECT_EQ(json::parse(from_file), json::parse(from_server)) << q;
  }
  EXPECT_EQ(testing::RunBinary("tracks 1 --sequence 9999 --db " + db, &out), 4);
  EXPECT_NE(out.find("has no sequence '9999'; it has 0000"), std::string::npos) << out;
  EXPECT_EQ(testing::RunBinary("runs --db " + tmp.File("none.sqlite"), &out), 2);
  EXPECT_NE(out.find("no such database file"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(tmp.File("none.sqlite")));

  // cdkf delete: the run and its rows go; the others stay; a second delete is an error.
  ASSERT_EQ(Cdkf("delete 3" + p, &out), 0);
  ASSERT_EQ(Cdkf("runs --json" + p, &out), 0);
  EXPECT_EQ(Ids(json::parse(out)), (std::vector<int64_t>{1, 2}));
  EXPECT_EQ(testing::RunBinary("delete 3" + p, &out), 4);
  EXPECT_EQ(testing::RunBinary("summary 3" + p, &out), 4);
  // Issue 30: the next run was run 3 again, so a note citing "run 3" pointed at another run.
  ASSERT_EQ(testing::RunBinary("submit" + data + " --preset ab3dmot --name after-delete" + p, &out),
            0)
      << out;
  ASSERT_EQ(Cdkf("runs --json" + p, &out), 0);
  EXPECT_EQ(Ids(json::parse(out)), (std::vector<int64_t>{1, 2, 4}));
  EXPECT_EQ(testing::RunBinary("summary 3" + p, &out), 4);
  ASSERT_EQ(Cdkf("delete 4" + p, &out), 0);
  EXPECT_EQ(server.Stop(), 0);

  // The file of a stopped server, copied: read-only, and a copy with its -wal and -shm gone
  // reads the same.
  const std::string copy = tmp.File("copy.sqlite");
  std::filesystem::copy_file(db, copy);
  const auto before = std::filesystem::last_write_time(copy);
  ASSERT_EQ(Cdkf("runs --json --db " + copy, &out), 0);
  EXPECT_EQ(Ids(json::parse(out)), (std::vector<int64_t>{1, 2}));
  EXPECT_EQ(std::filesystem::last_write_time(copy), before);
}

}  // namespace
}  // namespace cdkf::client
