// cdkf eval --metrics: TrackEval's HOTA and identity beside AB3DMOT's metrics, each family alone,
// and an unknown family refused.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "commands.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

EvalArgs SampleGtEval() {
  // The sample's labels against themselves: a perfect tracker.
  const std::string sample = CDKF_SAMPLE_DIR;
  EvalArgs a;
  a.labels = sample + "/label";
  a.seqmap = sample + "/seqmap.txt";
  a.results = sample + "/label";
  a.json = true;
  a.per_recall = true;
  return a;
}

nlohmann::json Metrics(const EvalArgs& a) {
  std::ostringstream out, err;
  EXPECT_EQ(RunEval(a, out, err), 0) << err.str();
  return nlohmann::json::parse(out.str())["metrics"];
}

TEST(EvalMetricsCliTest, DefaultHasEveryFamilyAndTheLabelsScoreFull) {
  const nlohmann::json m = Metrics(SampleGtEval());
  for (const char* key : {"samota", "mota", "hota", "deta", "assa", "loca", "detre", "detpr",
                          "assre", "asspr", "idf1", "idr", "idp"})
    ASSERT_TRUE(m.contains(key)) << key << " in " << m.dump();
  for (const char* key : {"hota", "deta", "assa", "loca", "idf1"})
    EXPECT_EQ(m[key].get<double>(), 100.0) << key;
  ASSERT_TRUE(m.contains("hota_alpha"));
  EXPECT_EQ(m["hota_alpha"]["alpha"].size(), 19u);
  EXPECT_EQ(m["hota_alpha"]["assa"][18].get<double>(), 1.0);
}

TEST(EvalMetricsCliTest, EachFamilyAlone) {
  EvalArgs a = SampleGtEval();
  a.metrics = "hota";
  nlohmann::json m = Metrics(a);
  EXPECT_TRUE(m.contains("hota"));
  EXPECT_FALSE(m.contains("samota"));
  EXPECT_FALSE(m.contains("idf1"));
  a.metrics = "identity,ab3dmot";
  m = Metrics(a);
  EXPECT_TRUE(m.contains("idf1"));
  EXPECT_TRUE(m.contains("samota"));
  EXPECT_FALSE(m.contains("hota"));
}

TEST(EvalMetricsCliTest, UnknownFamilyIsAUsageError) {
  EvalArgs a = SampleGtEval();
  a.metrics = "ab3dmot,clear";
  std::ostringstream out, err;
  EXPECT_EQ(RunEval(a, out, err), 2);
  EXPECT_NE(err.str().find("unknown metrics 'clear'"), std::string::npos) << err.str();
}

TEST(EvalMetricsCliTest, TableShowsHotaBesideSamota) {
  EvalArgs a = SampleGtEval();
  a.json = false;
  std::ostringstream out, err;
  ASSERT_EQ(RunEval(a, out, err), 0) << err.str();
  for (const char* label : {"sAMOTA", "HOTA", "DetA", "AssA", "LocA", "IDF1", "HOTA per alpha"})
    EXPECT_NE(out.str().find(label), std::string::npos) << label << "\n" << out.str();
}

}  // namespace
}  // namespace cdkf::client
