// The track confidence model's file round-trips bit for bit and refuses bad documents naming the
// key; the shipped model loads; a configuration's "confidence" section loads a model, validates
// its keys by name, prints with the model's SHA-256 and parses back; with it off a preset is
// unchanged; samples from the bundled data set are labelled against its ground truth.
#include "cdkf/dataset/track_confidence_io.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "cdkf/dataset/config.h"
#include "cdkf/dataset/sha256.h"
#include "test_env.h"

namespace cdkf::dataset {
namespace {

using tracker::kConfidenceDim;
using tracker::TrackConfidenceModel;

TrackConfidenceModel SomeModel() {
  TrackConfidenceModel m;
  for (int k = 0; k < kConfidenceDim; ++k) {
    m.mean[k] = 0.1 * k + 1.0 / 3.0;
    m.scale[k] = 0.7 + k;
    m.weight[k] = -0.3 * k + 1e-7;
  }
  m.bias = -1.0 / 7.0;
  return m;
}

std::string ErrorOf(const std::string& text) {
  Result<TrackConfidenceModel> m = ParseTrackConfidence(text, "model.json");
  EXPECT_FALSE(m.ok()) << text;
  return m.ok() ? "" : m.status().message();
}

bool Contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

TEST(TrackConfidenceFileTest, RoundTripsBitForBit) {
  const TrackConfidenceModel m = SomeModel();
  const std::string text = TrackConfidenceToJson(m, R"({"data": "somewhere"})");
  Result<TrackConfidenceModel> back = ParseTrackConfidence(text, "model.json");
  ASSERT_TRUE(back.ok()) << back.status().message();
  for (int k = 0; k < kConfidenceDim; ++k) {
    EXPECT_EQ(back->mean[k], m.mean[k]);
    EXPECT_EQ(back->scale[k], m.scale[k]);
    EXPECT_EQ(back->weight[k], m.weight[k]);
  }
  EXPECT_EQ(back->bias, m.bias);
  EXPECT_EQ(TrackConfidenceToJson(*back, R"({"data": "somewhere"})"), text);
  EXPECT_TRUE(Contains(text, "\"fit\""));
}

TEST(TrackConfidenceFileTest, RefusesBadDocumentsNamingTheKey) {
  const nlohmann::json good = nlohmann::json::parse(TrackConfidenceToJson(SomeModel()));
  auto with = [&](const std::function<void(nlohmann::json&)>& edit) {
    nlohmann::json doc = good;
    edit(doc);
    return ErrorOf(doc.dump());
  };
  EXPECT_TRUE(Contains(ErrorOf("{"), "model.json"));
  EXPECT_TRUE(Contains(ErrorOf("[]"), "model.json: must be a JSON object"));
  EXPECT_TRUE(Contains(with([](auto& d) { d["format"] = "cdkf-track-confidence/2"; }),
                       "model.json: format: must be"));
  EXPECT_TRUE(
      Contains(with([](auto& d) { d["weights"] = 1; }), "model.json: weights: unknown key"));
  EXPECT_TRUE(Contains(with([](auto& d) { d.erase("bias"); }), "model.json: bias: missing"));
  EXPECT_TRUE(
      Contains(with([](auto& d) { d["bias"] = "x"; }), "model.json: bias: must be a number"));
  EXPECT_TRUE(Contains(with([](auto& d) { d["mean"].erase(0); }),
                       "model.json: mean: must be an array of 7 numbers"));
  EXPECT_TRUE(Contains(with([](auto& d) { d["weight"][4] = 1e300; }),
                       "model.json: weight[4] (score): out of range"));
  EXPECT_TRUE(Contains(with([](auto& d) { d["scale"][6] = 0; }),
                       "model.json: scale[6] (range): must be > 0"));
  EXPECT_TRUE(Contains(with([](auto& d) { d["inputs"][0] = "hits"; }),
                       "model.json: inputs: must be [log_hits, time_since_update"));
  EXPECT_TRUE(Contains(with([](auto& d) { d["fit"] = 3; }), "model.json: fit: must be an object"));
  Result<TrackConfidenceModel> missing = ReadTrackConfidence("/no/such/confidence.json");
  ASSERT_FALSE(missing.ok());
  EXPECT_TRUE(Contains(missing.status().message(), "/no/such/confidence.json"));
}

TEST(TrackConfidenceFileTest, TheShippedModelLoads) {
  Result<TrackConfidenceModel> m = BuiltinTrackConfidence();
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_TRUE(m->Valid());
  Result<std::string> sha = TrackConfidenceSha256("builtin");
  ASSERT_TRUE(sha.ok());
  EXPECT_EQ(sha->size(), 64u);
}

// ---------------------------------------------------------------------------------------------
// The configuration's "confidence" section

std::string ConfigErrorOf(const std::string& json) {
  Result<tracker::CdkfParams> p = ParseConfig(json, "test.json");
  EXPECT_FALSE(p.ok()) << json;
  return p.ok() ? "" : p.status().message();
}

// Only the project's best method uses it: cdkf, hold until 0.2 (chosen by cross-validation).
TEST(ConfidenceConfigTest, IsOffByDefaultAndInEveryPresetButCdkf) {
  Result<tracker::CdkfParams> cdkf = PresetByName("cdkf");
  ASSERT_TRUE(cdkf.ok());
  ASSERT_TRUE(cdkf->confidence.model);
  EXPECT_EQ(cdkf->confidence.source, "builtin");
  EXPECT_EQ(cdkf->confidence.min_probability, 0.2);
  EXPECT_TRUE(cdkf->confidence.hold_until_confirmed);
  EXPECT_TRUE(Contains(ConfigToJson(*cdkf), "confidence\""));
  for (const std::string& name : PresetNames()) {
    if (name == "cdkf") continue;
    Result<tracker::CdkfParams> p = PresetByName(name);
    ASSERT_TRUE(p.ok()) << name;
    EXPECT_FALSE(p->confidence.model) << name;
    EXPECT_EQ(p->confidence.min_probability, 0.0) << name;
    // A configuration without a model prints no "confidence" section: what runs store for the
    // presets stays as it was.
    EXPECT_FALSE(Contains(ConfigToJson(*p), "confidence\"")) << name;
  }
}

TEST(ConfidenceConfigTest, LoadsTheBuiltinModelAndPrintsItsHash) {
  Result<tracker::CdkfParams> p = ParseConfig(
      R"({"preset": "graph-dbscan", "confidence": {"model": "builtin", "min_probability": 0.3}})",
      "test.json");
  ASSERT_TRUE(p.ok()) << p.status().message();
  ASSERT_TRUE(p->confidence.model);
  EXPECT_EQ(p->confidence.source, "builtin");
  EXPECT_EQ(p->confidence.min_probability, 0.3);
  const std::string printed = ConfigToJson(*p);
  const nlohmann::json doc = nlohmann::json::parse(printed);
  EXPECT_EQ(doc["confidence"]["model"], "builtin");
  EXPECT_EQ(doc["confidence"]["min_probability"], 0.3);
  EXPECT_EQ(doc["confidence"]["model_sha256"], *TrackConfidenceSha256("builtin"));
  Result<tracker::CdkfParams> back = ParseConfig(printed, "printed");
  ASSERT_TRUE(back.ok()) << back.status().message();
  ASSERT_TRUE(back->confidence.model);
  EXPECT_EQ(back->confidence.min_probability, 0.3);
  EXPECT_EQ(back->confidence.model->bias, p->confidence.model->bias);
  EXPECT_FALSE(back->confidence.hold_until_confirmed);
  // The hold policy: read, printed and read back.
  Result<tracker::CdkfParams> hold = ParseConfig(
      R"({"preset": "cdkf", "confidence": {"model": "builtin", "min_probability": 0.2,
          "hold_until_confirmed": true}})",
      "test.json");
  ASSERT_TRUE(hold.ok()) << hold.status().message();
  EXPECT_TRUE(hold->confidence.hold_until_confirmed);
  EXPECT_EQ(nlohmann::json::parse(ConfigToJson(*hold))["confidence"]["hold_until_confirmed"], true);
  EXPECT_TRUE(ParseConfig(ConfigToJson(*hold), "printed")->confidence.hold_until_confirmed);
  EXPECT_TRUE(
      Contains(ConfigErrorOf(R"({"confidence": {"model": "builtin", "hold_until_confirmed": 1}})"),
               "confidence.hold_until_confirmed"));
  // "none" switches a model off again.
  Result<tracker::CdkfParams> off =
      ParseConfig(R"({"preset": "cdkf", "confidence": {"model": "none"}})", "test.json");
  ASSERT_TRUE(off.ok()) << off.status().message();
  EXPECT_FALSE(off->confidence.model);
  EXPECT_EQ(off->confidence.min_probability, 0.0);
  EXPECT_FALSE(off->confidence.hold_until_confirmed);
  // A threshold beside "none" is refused, by name.
  EXPECT_TRUE(Contains(ConfigErrorOf(R"({"preset": "cdkf", "confidence": {"model": "none",
                                        "min_probability": 0.2}})"),
                       "confidence.min_probability: needs a model"));
}

TEST(ConfidenceConfigTest, LoadsAModelFileAndHashesItsBytes) {
  testing::TempDir tmp;
  const std::string file = tmp.File("confidence.json");
  std::ofstream(file) << TrackConfidenceToJson(SomeModel());
  Result<tracker::CdkfParams> p =
      ParseConfig(R"({"confidence": {"model": ")" + file + R"("}})", "test.json");
  ASSERT_TRUE(p.ok()) << p.status().message();
  ASSERT_TRUE(p->confidence.model);
  EXPECT_EQ(p->confidence.model->bias, SomeModel().bias);
  const nlohmann::json doc = nlohmann::json::parse(ConfigToJson(*p));
  EXPECT_EQ(doc["confidence"]["model_sha256"], *FileSha256(file));
}

TEST(ConfidenceConfigTest, BadKeysAreNamed) {
  EXPECT_TRUE(Contains(ConfigErrorOf(R"({"confidence": {"model": "/no/such/model.json"}})"),
                       "test.json: confidence.model: /no/such/model.json"));
  EXPECT_TRUE(Contains(ConfigErrorOf(R"({"confidence": {"model": 3}})"),
                       "test.json: confidence.model: must be a non-empty string"));
  EXPECT_TRUE(
      Contains(ConfigErrorOf(R"({"confidence": {"model": "builtin", "min_probability": 1.5}})"),
               "test.json: confidence.min_probability: must be in [0, 1]"));
  EXPECT_TRUE(Contains(ConfigErrorOf(R"({"confidence": {"min_probability": 0.4}})"),
                       "test.json: confidence.min_probability: needs a model"));
  EXPECT_TRUE(Contains(ConfigErrorOf(R"({"confidence": {"threshold": 0.4}})"),
                       "test.json: confidence.threshold: unknown key"));
  EXPECT_TRUE(Contains(ConfigErrorOf(R"({"confidence": "builtin"})"),
                       "test.json: confidence: must be an object"));
  // A bad model file is named with the key and the file's own error.
  testing::TempDir tmp;
  const std::string file = tmp.File("bad.json");
  std::ofstream(file) << R"({"format": "cdkf-track-confidence/1", "bias": 0})";
  const std::string why = ConfigErrorOf(R"({"confidence": {"model": ")" + file + R"("}})");
  EXPECT_TRUE(Contains(why, "test.json: confidence.model: " + file + ": inputs: must be")) << why;
}

TEST(ConfidenceSamplesTest, LabelsTheSamplesTracksAgainstItsGroundTruth) {
  Result<tracker::CdkfParams> p = PresetByName("ab3dmot");
  ASSERT_TRUE(p.ok());
  Result<std::vector<tracker::ConfidenceSample>> s =
      ConfidenceSamplesFromDataset(CDKF_SAMPLE_DIR, {"0000"}, *p, 0.25);
  ASSERT_TRUE(s.ok()) << s.status().message();
  ASSERT_GT(s->size(), 50u);
  int trues = 0;
  for (const tracker::ConfidenceSample& x : *s) {
    trues += x.label ? 1 : 0;
    EXPECT_GE(x.features.hits, 1);
    EXPECT_GE(x.features.agents, 1);
  }
  // The simulated detector finds most cars and adds false positives: both labels occur.
  EXPECT_GT(trues, 0);
  EXPECT_LT(trues, static_cast<int>(s->size()));
  Result<std::vector<tracker::ConfidenceSample>> none =
      ConfidenceSamplesFromDataset(CDKF_SAMPLE_DIR, {"9999"}, *p, 0.25);
  ASSERT_FALSE(none.ok());
  EXPECT_TRUE(Contains(none.status().message(), "no sequence 9999"));
}

}  // namespace
}  // namespace cdkf::dataset
