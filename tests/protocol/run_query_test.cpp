// The history query (protocol/run_query.h) on runs held in memory: conditions on every kind of
// key, the sort with runs that lack the key last, the page, and the errors that name what is
// wrong. The same query over a real server and a real file: tests/client/history_cli_test.cpp.
#include "cdkf/protocol/run_query.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace cdkf::protocol {
namespace {

using nlohmann::json;

// Runs and their evaluations in memory; ListRuns applies only the filters the test sets, and the
// page as a store does (by id, after_id, descending, offset, limit). `reads` counts the runs read.
class MemoryReader final : public RunReader {
 public:
  std::vector<storage::RunRow> rows;
  std::map<int64_t, std::string> evaluations;
  int64_t reads = 0;
  Result<std::vector<storage::RunRow>> ListRuns(const storage::RunFilter& f) override {
    std::vector<storage::RunRow> out = Matching(f);
    if (f.descending) std::reverse(out.begin(), out.end());
    out.erase(out.begin(), out.begin() + std::min<size_t>(out.size(), f.offset));
    if (f.limit > 0 && out.size() > static_cast<size_t>(f.limit)) out.resize(f.limit);
    reads += static_cast<int64_t>(out.size());
    return out;
  }
  Result<int64_t> CountRuns(const storage::RunFilter& f) override {
    return static_cast<int64_t>(Matching(f).size());
  }
  std::vector<storage::RunRow> Matching(const storage::RunFilter& f) const {
    std::vector<storage::RunRow> out;
    for (const storage::RunRow& r : rows)
      if ((f.preset.empty() || r.info.preset == f.preset) &&
          (f.owner.empty() || r.info.owner == f.owner) && r.id > f.after_id)
        out.push_back(r);
    return out;
  }
  Result<std::string> GetEvaluation(int64_t run) override {
    const auto it = evaluations.find(run);
    if (it == evaluations.end()) return Status::NotFound("no evaluation");
    return it->second;
  }
};

json Metrics(double samota, int ids) {
  return {{"samota", samota}, {"amota", 40.0}, {"amotp", 60.0},  {"mota", 70.0},     {"motp", 65.0},
          {"mt", 50.0},       {"ml", 10.0},    {"ids", ids},     {"frag", 3},        {"tp", 100},
          {"fp", 5},          {"fn", 7},       {"recall", 90.0}, {"precision", 95.0}};
}

MemoryReader Fixture() {
  MemoryReader m;
  auto add = [&](int64_t id, const std::string& preset, double samota_3d, double samota_ab,
                 const std::string& config, std::map<std::string, std::string> tags) {
    storage::RunRow r;
    r.id = id;
    r.info.name = "run" + std::to_string(id);
    r.info.preset = preset;
    r.info.protocol = "3d";
    r.info.config_json = config;
    r.info.tags = std::move(tags);
    r.status = storage::RunStatus::kComplete;
    r.created = "2026-12-2" + std::to_string(id) + "T10:00:00.000Z";
    r.frames = 100 * id;
    m.rows.push_back(r);
    if (samota_3d >= 0) {
      m.evaluations[id] = json{
          {"evaluated", true},
          {"iou", 0.25},
          {"overall",
           {{"3d", Metrics(samota_3d, static_cast<int>(id))}, {"ab3dmot", Metrics(samota_ab, 1)}}},
          {"per_sequence",
           json::object()}}.dump();
    }
  };
  add(1, "cdkf", 80.0, 95.0, R"({"tracker": {"min_hits": 2, "mode": "fast"}, "on": true})",
      {{"split", "val"}});
  add(2, "ab3dmot", 60.0, 85.0, R"({"tracker": {"min_hits": 3}})", {{"split", "train"}});
  add(3, "cdkf", -1, -1, R"({"tracker": {"min_hits": 2}})", {});  // no evaluation
  add(4, "cdkf", 90.0, 90.0, R"({"tracker": {"min_hits": 1}, "on": false})", {{"split", "val"}});
  add(5, "cdkf", -1, -1, "{}", {});
  m.evaluations[5] = R"({"aborted": "by hand"})";
  return m;
}

std::vector<int64_t> Ids(const QueryRunsReply& r) {
  std::vector<int64_t> ids;
  for (const storage::RunRow& row : r.runs) ids.push_back(row.id);
  return ids;
}

Result<QueryRunsReply> Query(std::vector<std::string> where, std::string sort = "id",
                             int64_t limit = 0, int64_t offset = 0) {
  MemoryReader m = Fixture();
  QueryRunsRequest q;
  q.listing = true;
  q.where = std::move(where);
  q.sort = std::move(sort);
  q.limit = limit;
  q.offset = offset;
  return AnswerQueryRuns(q, m, "");
}

TEST(RunQueryTest, ConditionsOnMetricsFieldsTagsAndConfiguration) {
  EXPECT_EQ(Ids(*Query({"samota>=80"})), (std::vector<int64_t>{1, 4}));
  EXPECT_EQ(Ids(*Query({"SAMOTA > 80"})), (std::vector<int64_t>{4}));  // names ignore case
  EXPECT_EQ(Ids(*Query({"ab3dmot.samota>=90"})), (std::vector<int64_t>{1, 4}));
  EXPECT_EQ(Ids(*Query({"3d.samota==60"})), (std::vector<int64_t>{2}));
  EXPECT_EQ(Ids(*Query({"ids<=2"})), (std::vector<int64_t>{1, 2}));  // a run's own protocol
  EXPECT_EQ(Ids(*Query({"tag.split==val"})), (std::vector<int64_t>{1, 4}));
  EXPECT_EQ(Ids(*Query({"tag.split!=val"})), (std::vector<int64_t>{2}));  // 3 and 5: no tag
  EXPECT_EQ(Ids(*Query({"config.tracker.min_hits==2"})), (std::vector<int64_t>{1, 3}));
  EXPECT_EQ(Ids(*Query({"config.tracker.mode=fast"})), (std::vector<int64_t>{1}));
  EXPECT_EQ(Ids(*Query({"config.on==false"})), (std::vector<int64_t>{4}));
  EXPECT_EQ(Ids(*Query({"preset==cdkf", "frames>100"})), (std::vector<int64_t>{3, 4, 5}));
  EXPECT_EQ(Ids(*Query({"created>=2026-12-23"})), (std::vector<int64_t>{3, 4, 5}));
  // An aborted run and a run without an evaluation have no metrics: no condition holds.
  EXPECT_EQ(Ids(*Query({"samota>=0"})), (std::vector<int64_t>{1, 2, 4}));
}

TEST(RunQueryTest, SortPutsRunsWithoutTheKeyLastAndPagesCount) {
  EXPECT_EQ(Ids(*Query({}, "samota:desc")), (std::vector<int64_t>{4, 1, 2, 3, 5}));
  EXPECT_EQ(Ids(*Query({}, "samota")), (std::vector<int64_t>{2, 1, 4, 3, 5}));
  EXPECT_EQ(Ids(*Query({}, "name:desc")), (std::vector<int64_t>{5, 4, 3, 2, 1}));
  EXPECT_EQ(Ids(*Query({}, "tag.split")), (std::vector<int64_t>{2, 1, 4, 3, 5}));
  const QueryRunsReply page = *Query({}, "samota:desc", 2, 1);
  EXPECT_EQ(Ids(page), (std::vector<int64_t>{1, 2}));
  EXPECT_EQ(page.total, 5);
  EXPECT_EQ(page.offset, 1);
  ASSERT_EQ(page.metrics.size(), 2u);
  EXPECT_EQ(page.metrics[0].at("samota"), 80.0);
  EXPECT_TRUE(page.metrics[1].count("ids") == 1);
  EXPECT_TRUE(page.runs[0].info.config_json.empty()) << "a listing carries no configuration";
  EXPECT_TRUE(Query({}, "id", 0, 9)->runs.empty());
}

// Issue 29, item 8: `cdkf runs --limit 5` over 300,000 runs read every run and evaluation. A
// query without conditions, sorted by id, is paged in the store: only the page's runs are read,
// and the total is the store's count. Any other query gives what a full read gives.
TEST(RunQueryTest, AListingByIdReadsOnlyItsPageFromTheStore) {
  MemoryReader m = Fixture();
  for (int64_t id = 6; id <= 3000; ++id) {
    storage::RunRow r;
    r.id = id;
    r.info.name = "many";
    r.info.owner = id % 2 == 0 ? "even" : "odd";
    r.status = storage::RunStatus::kComplete;
    m.rows.push_back(r);
  }
  QueryRunsRequest q;
  q.listing = true;
  q.sort = "id:desc";
  q.limit = 5;
  q.offset = 2;
  Result<QueryRunsReply> page = AnswerQueryRuns(q, m, "");
  ASSERT_TRUE(page.ok()) << page.status().ToString();
  EXPECT_EQ(Ids(*page), (std::vector<int64_t>{2998, 2997, 2996, 2995, 2994}));
  EXPECT_EQ(page->total, 3000);
  EXPECT_EQ(m.reads, 5) << "read more than the page";
  q.sort = "id";
  q.offset = 0;
  page = AnswerQueryRuns(q, m, "even");  // another owner's runs are not counted
  ASSERT_TRUE(page.ok());
  EXPECT_EQ(Ids(*page), (std::vector<int64_t>{6, 8, 10, 12, 14}));
  EXPECT_EQ(page->total, 1498);
  // A condition scans in pages of ids: every run, each once, the same answer.
  m.reads = 0;
  q.where = {"frames<=300"};
  page = AnswerQueryRuns(q, m, "");
  ASSERT_TRUE(page.ok());
  EXPECT_EQ(Ids(*page), (std::vector<int64_t>{1, 2, 3, 6, 7}));
  EXPECT_EQ(page->total, 2998);
  EXPECT_EQ(m.reads, 3000);
}

TEST(RunQueryTest, BadConditionsSortsAndTagsNameWhatIsWrong) {
  for (const auto& [text, why] :
       std::vector<std::pair<std::string, std::string>>{{"samota", "no comparison operator"},
                                                        {"nosuch>=1", "unknown key 'nosuch'"},
                                                        {"3d.nosuch>=1", "unknown key '3d.nosuch'"},
                                                        {"samota=>1", "unknown operator '=>'"},
                                                        {"samota>=", "no value after '>='"},
                                                        {"samota>=high", "'high' is not a number"},
                                                        {">=1", "no key"}}) {
    Result<RunCondition> c = ParseRunCondition(text);
    ASSERT_FALSE(c.ok()) << text;
    EXPECT_NE(c.status().message().find(why), std::string::npos) << c.status().message();
    EXPECT_NE(c.status().message().find("'" + text + "'"), std::string::npos);
  }
  EXPECT_FALSE(ParseRunSort("samota:up").ok());
  EXPECT_FALSE(ParseRunSort("nosuch").ok());
  EXPECT_TRUE(ParseRunSort("config.tracker.min_hits:desc").ok());
  EXPECT_FALSE(ParseTagFilter("bad key=1").ok());
  EXPECT_EQ(ParseTagFilter("split")->second, std::nullopt);
  EXPECT_EQ(*ParseTagFilter("split=")->second, "");
  EXPECT_FALSE(Query({"x>1"}).ok());
}

}  // namespace
}  // namespace cdkf::protocol
