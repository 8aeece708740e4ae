// cdkf report's pages rendered in Debian's Chromium (headless): the offline page of the bundled
// sample, its sequence player stepped through every frame with the keyboard, a comparison of two
// result folders, and a stored run read from its database with the inputs the server kept. Each
// page is measured after its scripts ran (tests/data/report_probe.js): no console message, no
// two labels overlapping, nothing drawn outside a plot, no legend on the data, no text cut off.
// On the V2V4Real train split (CDKF_DATA) the whole split's report is made and timed.
// Screenshots of the default pages go to $CDKF_ARTIFACT_DIR/report when it is set (CI keeps
// them). Skipped with a message where chromium is not installed.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "cdkf/support/process.h"
#include "commands.h"
#include "readme_blocks.h"
#include "sample_submission.h"
#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using support::Shell;

std::string Sample() { return CDKF_SAMPLE_DIR; }

using testing::ReadAll;

int Count(const std::string& s, const std::string& what) {
  int n = 0;
  for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + what.size())) ++n;
  return n;
}

bool HaveChromium() {
  std::string out;
  return Shell("command -v chromium 2>/dev/null", &out) == 0 && !out.empty();
}

struct Rendered {
  json probe;                        // report_probe.js's findings
  std::string dom;                   // the page after its scripts ran
  std::vector<std::string> console;  // the page's console messages
  double seconds = 0;                // chromium's time to load, run and dump the page
};

class ReportBrowserTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!HaveChromium()) {
      GTEST_SKIP() << "chromium is not installed (scripts/install-deps.sh installs it)";
    }
  }

  std::string Flags() const {
    return " --headless --no-sandbox --disable-gpu --no-first-run --disable-extensions "
           "--disable-dev-shm-usage --user-data-dir=" +
           dir_.File("profile");
  }

  // The page `page` with the probe appended, rendered; its console from Chromium's log.
  Rendered Render(const std::string& page, const std::string& fragment = "") {
    Rendered r;
    std::string html = ReadAll(page);
    const size_t end = html.rfind("</body>");
    EXPECT_NE(end, std::string::npos) << page;
    if (end == std::string::npos) return r;
    html.insert(end, "<script>\n" + ReadAll(std::string(CDKF_TEST_DATA_DIR) + "/report_probe.js") +
                         "</script>\n");
    const fs::path probe =
        fs::path(page).parent_path() / ("probe-" + fs::path(page).filename().string());
    std::ofstream(probe) << html;
    const std::string log = dir_.File("chromium-" + std::to_string(renders_++) + ".log");
    const auto t0 = std::chrono::steady_clock::now();
    const int rc = Shell("timeout 240 chromium" + Flags() +
                             " --enable-logging=stderr --v=0 --virtual-time-budget=20000 "
                             "--dump-dom 'file://" +
                             fs::absolute(probe).string() + fragment + "' 2>" + log,
                         &r.dom);
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(rc, 0) << ReadAll(log);
    std::istringstream lines(ReadAll(log));
    for (std::string line; std::getline(lines, line);)
      if (line.find(":CONSOLE") != std::string::npos) r.console.push_back(line);
    const std::smatch m = [&] {
      std::smatch found;
      static const std::regex pre(R"(<pre id="cdkf-probe">([^<]*)</pre>)");
      std::regex_search(r.dom, found, pre);
      return found;
    }();
    EXPECT_FALSE(m.empty()) << "the probe ran: " << r.dom.substr(0, 2000);
    if (m.empty()) return r;
    std::string text = m[1].str();
    for (const auto& [from, to] : {std::pair<std::string, std::string>{"&quot;", "\""},
                                   {"&lt;", "<"},
                                   {"&gt;", ">"},
                                   {"&amp;", "&"}}) {
      for (size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + 1))
        text.replace(at, from.size(), to);
    }
    r.probe = json::parse(text);
    fs::remove(probe);
    return r;
  }

  // Every check of the probe: none failed.
  static void ExpectClean(const Rendered& r, const std::string& what) {
    EXPECT_TRUE(r.console.empty()) << what << ": " << r.console.front();
    for (const char* k : {"overlaps", "outside", "legend_on_data", "clipped"}) {
      EXPECT_TRUE(r.probe[k].empty())
          << what << " " << k << ": " << r.probe[k].dump().substr(0, 600);
    }
    EXPECT_GT(r.probe["plots"].get<int>(), 0) << what;
  }

  // A screenshot of `page` to $CDKF_ARTIFACT_DIR/report/<name>.png; returns its size in bytes.
  size_t Screenshot(const std::string& page, const std::string& name, int width, int height,
                    const std::string& fragment = "") {
    const char* artifacts = std::getenv("CDKF_ARTIFACT_DIR");
    const std::string dir = artifacts != nullptr && *artifacts ? std::string(artifacts) + "/report"
                                                               : dir_.File("shots");
    fs::create_directories(dir);
    const std::string png = dir + "/" + name + ".png";
    std::string ignored;
    EXPECT_EQ(Shell("timeout 240 chromium" + Flags() +
                        " --hide-scrollbars --window-size=" + std::to_string(width) + "," +
                        std::to_string(height) + " --screenshot=" + png + " 'file://" +
                        fs::absolute(page).string() + fragment + "' >/dev/null 2>&1",
                    &ignored),
              0);
    const std::string image = ReadAll(png);
    EXPECT_EQ(image.substr(1, 3), "PNG") << png;
    return image.size();
  }

  static void Track(const std::string& preset, const std::string& out) {
    TrackArgs t;
    t.det = {"ego=" + Sample() + "/detection/ego", "1=" + Sample() + "/detection/1"};
    t.seqmap = Sample() + "/seqmap.txt";
    t.preset = preset;
    t.out = out;
    std::ostringstream o, e;
    ASSERT_EQ(RunTrack(t, o, e), 0) << e.str();
    // The folder's configuration, as cdkf track --print-config writes it.
    TrackArgs p = t;
    p.det.clear();
    p.print_config = true;
    std::ostringstream config, e2;
    ASSERT_EQ(RunTrack(p, config, e2), 0) << e2.str();
    std::ofstream(out + "/config.json") << config.str();
  }

  ReportArgs Offline(std::vector<std::string> results, const std::string& out) {
    ReportArgs a;
    a.results = std::move(results);
    a.det = {"ego=" + Sample() + "/detection/ego", "1=" + Sample() + "/detection/1"};
    a.labels = Sample() + "/label";
    a.seqmap = Sample() + "/seqmap.txt";
    a.out = out;
    return a;
  }

  testing::TempDir dir_;
  int renders_ = 0;
};

TEST_F(ReportBrowserTest, TheRunPageAndItsPlayerRenderCleanly) {
  Track("cdkf", dir_.File("cdkf"));
  std::ostringstream out, err;
  ASSERT_EQ(RunReport(Offline({dir_.File("cdkf")}, dir_.File("r")), out, err), 0) << err.str();

  const Rendered page = Render(dir_.File("r/index.html"));
  ExpectClean(page, "index.html");
  // The page's own check: every plot laid out with a size.
  EXPECT_NE(page.dom.find("data-plots=\"" + std::to_string(page.probe["plots"].get<int>()) + "\""),
            std::string::npos);
  EXPECT_GT(page.probe["labels"].get<int>(), 20) << "the four views' track ids";
  // Failure marks: true and false positives, misses, in their own classes.
  for (const char* cls :
       {"class=\"track track-tp\"", "class=\"gt gt-missed\"", "class=\"gt gt-tracked\"",
        "class=\"det det-1\"", "class=\"rep\"", "class=\"operating-point\"", "class=\"spread\""}) {
    EXPECT_GT(Count(page.dom, cls), 0) << cls;
  }
  EXPECT_GT(Screenshot(dir_.File("r/index.html"), "run-page", 1300, 3200), 100000u);

  // The player of sequence 0000 (frames 0..39) steps through every frame with the keyboard.
  const Rendered player = Render(dir_.File("r/player-0000.html"));
  ExpectClean(player, "player-0000.html");
  std::vector<int> expected;
  for (int f = 0; f < 40; ++f) expected.push_back(f);
  EXPECT_EQ(player.probe["frames"].get<std::vector<int>>(), expected);
  EXPECT_EQ(player.probe["plots"].get<int>(), 40);
  // It opens at the frame of its fragment.
  EXPECT_GT(Screenshot(dir_.File("r/player-0000.html"), "player", 1300, 1000, "#f=20"), 50000u);
  const Rendered at = Render(dir_.File("r/player-0000.html"), "#f=20");
  EXPECT_EQ(at.probe["frames"].size(), 40u);
}

TEST_F(ReportBrowserTest, AComparisonOfTwoRunsShowsBoth) {
  Track("cdkf", dir_.File("cdkf"));
  Track("ab3dmot", dir_.File("ab3dmot"));
  ReportArgs a =
      Offline({"cdkf=" + dir_.File("cdkf"), "ab3dmot=" + dir_.File("ab3dmot")}, dir_.File("c"));
  a.frames = "0000:20,0001:12";
  std::ostringstream out, err;
  ASSERT_EQ(RunReport(a, out, err), 0) << err.str();
  EXPECT_NE(out.str().find("2 runs compared"), std::string::npos) << out.str();
  const Rendered page = Render(dir_.File("c/index.html"));
  ExpectClean(page, "comparison");
  EXPECT_EQ(Count(page.dom, "<tr class=\"run\">"), 2);
  EXPECT_NE(page.dom.find("<td>cdkf</td>"), std::string::npos);
  EXPECT_NE(page.dom.find("<td>ab3dmot</td>"), std::string::npos);
  // Both runs' views of each frame, side by side.
  for (const char* id : {"compare-0-0000-000020", "compare-1-0000-000020", "compare-0-0001-000012",
                         "compare-1-0001-000012"}) {
    EXPECT_NE(page.dom.find("id=\"" + std::string(id) + "\""), std::string::npos) << id;
  }
  EXPECT_EQ(Count(page.dom, "class=\"side-by-side\""), 2);
  // The two presets' configurations differ, and the chart has both runs.
  EXPECT_GT(Count(page.dom, "<tr class=\"config-diff\">"), 3);
  EXPECT_EQ(Count(ReadAll(dir_.File("c/compare-metrics-3d.svg")), "class=\"run-metric\""), 20);
  // Each run's own page and player are linked and render.
  ExpectClean(Render(dir_.File("c/runs/2-ab3dmot/index.html")), "ab3dmot's page");
  EXPECT_GT(Screenshot(dir_.File("c/index.html"), "comparison", 1300, 3600), 100000u);
}

// A stored run read from its database, and asked of its server: the page draws the frames the
// server stored (ground truth, both agents' detections, the representatives of the run's
// configuration) without --det or --labels, the same from both, and its tracks evaluate to the
// stored evaluation.
TEST_F(ReportBrowserTest, AStoredRunIsDrawnFromItsStoredInputs) {
  const std::string partition = "cdkf-report-db-" + std::to_string(::getpid());
  const std::string db = dir_.File("cdkf.sqlite");
  testing::ServerProcess server(db, partition);
  const ServiceArgs s = testing::SampleSubmission(partition, "stored inputs", "cdkf", 40);
  std::ostringstream sout, serr;
  ASSERT_EQ(RunSubmit(s, sout, serr), 0) << serr.str();
  const json submitted = json::parse(sout.str());
  ReportArgs a;
  a.runs = {submitted["run"]["id"].get<int64_t>()};
  a.service.db = db;
  a.frames = "0001:12";
  a.out = dir_.File("r");
  std::ostringstream out, err;
  ASSERT_EQ(RunReport(a, out, err), 0) << err.str();
  EXPECT_EQ(err.str().find("warning"), std::string::npos) << err.str();
  const std::string html = ReadAll(dir_.File("r/index.html"));
  EXPECT_NE(html.find("the run&apos;s stored input frames (120 frames; 2 agents, with ground "
                      "truth)"),
            std::string::npos);
  const std::string bev = ReadAll(dir_.File("r/bev-0001-000012.svg"));
  for (const char* cls : {"class=\"gt ", "class=\"det det-0\"", "class=\"det det-1\"",
                          "class=\"rep\"", "class=\"track track-tp\""}) {
    EXPECT_GT(Count(bev, cls), 0) << cls;
  }
  EXPECT_TRUE(fs::exists(dir_.File("r/sweep-3d.svg"))) << "the stored ground truth sweeps";
  const json summary = json::parse(ReadAll(dir_.File("r/summary.json")));
  EXPECT_EQ(summary["evaluation"]["overall"], submitted["evaluation"]["overall"]);
  ExpectClean(Render(dir_.File("r/index.html")), "stored run");

  // Asked of the server (paged inputs requests): the same views and numbers.
  ReportArgs over_dds = a;
  over_dds.service.db.clear();
  over_dds.service.partition = partition;
  over_dds.service.timeout_ms = 8000;
  over_dds.out = dir_.File("dds");
  std::ostringstream o2, e2;
  ASSERT_EQ(RunReport(over_dds, o2, e2), 0) << e2.str();
  EXPECT_EQ(e2.str().find("warning"), std::string::npos) << e2.str();
  for (const char* f :
       {"bev-0001-000012.svg", "sweep-3d.svg", "summary.json", "player-0001.html", "index.html"}) {
    EXPECT_EQ(ReadAll(dir_.File(std::string("dds/") + f)),
              ReadAll(dir_.File(std::string("r/") + f)))
        << f;
  }

  ReportArgs none = a;
  none.service.db = dir_.File("missing.sqlite");
  std::ostringstream o3, e3;
  EXPECT_EQ(RunReport(none, o3, e3), 2);
  EXPECT_NE(e3.str().find("no such database file"), std::string::npos) << e3.str();
}

// The README's comparison example, run as written (this build's binary, the sample's path), and
// its page rendered: the page the README's screenshot shows (docs/report-comparison.png).
TEST_F(ReportBrowserTest, TheReadmesComparisonRunsAsWritten) {
  std::string block = testing::ShellBlockAfter(
      testing::Readme(), "A comparison of the `cdkf` and `ab3dmot` presets on the bundled sample");
  ASSERT_FALSE(block.empty()) << "README.md has no comparison example";
  ASSERT_NE(block.find("S=data/sample\n"), std::string::npos) << block;
  testing::ReplaceAll(&block, "S=data/sample\n", "S=" + Sample() + "\n");
  testing::ReplaceAll(&block, "build/bin/cdkf ", testing::BinPath("cdkf") + " ");
  std::ofstream(dir_.File("compare.sh")) << block;
  std::string out;
  ASSERT_EQ(Shell("cd " + dir_.path() + " && bash -euo pipefail compare.sh 2>&1", &out), 0)
      << block << "\n"
      << out;
  const std::string page = dir_.File("out/compare/index.html");
  const Rendered r = Render(page);
  ExpectClean(r, "the README's comparison");
  EXPECT_EQ(Count(r.dom, "<tr class=\"run\">"), 2);
  EXPECT_GT(Count(r.dom, "<tr class=\"config-diff\">"), 3) << "the presets' differences";
  EXPECT_GT(Screenshot(page, "readme-comparison", 1300, 2600), 100000u);
}

// The whole V2V4Real train split (32 sequences, 7105 frames, two agents) with a player per
// sequence: made, then rendered; prints both times (they are measured, not asserted).
TEST_F(ReportBrowserTest, TheWholeTrainSplitRenders) {
  const std::string data = testing::EnvFolder("CDKF_DATA");
  if (data.empty()) GTEST_SKIP() << "CDKF_DATA is not set: no V2V4Real data";
  const std::string split = data + "/v2v4real/train";
  TrackArgs t;
  t.det = {"ego=" + split + "/detection/ego", "1=" + split + "/detection/1"};
  t.seqmap = split + "/seqmap.txt";
  t.preset = "cdkf";
  t.out = dir_.File("tracks");
  std::ostringstream o, e;
  ASSERT_EQ(RunTrack(t, o, e), 0) << e.str();
  ReportArgs a;
  a.results = {dir_.File("tracks")};
  a.det = t.det;
  a.labels = split + "/label";
  a.seqmap = t.seqmap;
  a.frames = "0008:100,0000:60";
  a.out = dir_.File("r");
  const auto t0 = std::chrono::steady_clock::now();
  std::ostringstream out, err;
  ASSERT_EQ(RunReport(a, out, err), 0) << err.str();
  const double made = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Rendered page = Render(dir_.File("r/index.html"));
  ExpectClean(page, "train split");
  std::printf(
      "train split: report made in %.2f s, index.html rendered in %.2f s (chromium "
      "start included)\n",
      made, page.seconds);
  const Rendered player = Render(dir_.File("r/player-0008.html"));
  ExpectClean(player, "player-0008");
  std::printf("player of 0008: %zu frames stepped and measured in %.2f s\n",
              player.probe["frames"].size(), player.seconds);
  Screenshot(dir_.File("r/index.html"), "train-split", 1300, 3200);
  Screenshot(dir_.File("r/player-0008.html"), "train-player-0008", 1300, 1100, "#f=100");
}

}  // namespace
}  // namespace cdkf::client
