// Tracker configuration files: the compiled-in presets, validation errors that name the source
// and key path, partial configs, the JSON round trip and loading from a file.
#include "cdkf/dataset/config.h"

#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

#include "test_env.h"

namespace cdkf::dataset {
namespace {

using tracker::Affinity;
using tracker::CdkfParams;

// The key paths (as in the config schema) of the fields where a and b differ.
std::vector<std::string> DiffFields(const CdkfParams& a, const CdkfParams& b) {
  std::vector<std::string> d;
  auto check = [&d](bool equal, const char* path) {
    if (!equal) d.push_back(path);
  };
  check(a.graph_fusion == b.graph_fusion, "graph_fusion.enabled");
  check(a.cross_agent_ciou_threshold == b.cross_agent_ciou_threshold,
        "graph_fusion.ciou_threshold");
  check(a.laplacian.edge_scale == b.laplacian.edge_scale, "graph_fusion.edge_scale_m");
  check(a.laplacian.cross_agent_factor == b.laplacian.cross_agent_factor,
        "graph_fusion.cross_agent_factor");
  check(a.laplacian.anchor_weight == b.laplacian.anchor_weight, "graph_fusion.anchor_weight");
  check(a.laplacian.regularization == b.laplacian.regularization, "graph_fusion.regularization");
  check(a.anchor_weighting == b.anchor_weighting, "graph_fusion.anchor_weighting");
  check(a.consistency_gate == b.consistency_gate, "graph_fusion.consistency_gate");
  check(a.disputed_score_factor == b.disputed_score_factor, "graph_fusion.disputed_score_factor");
  check((a.error_model == nullptr) == (b.error_model == nullptr) &&
            (!a.error_model || *a.error_model == *b.error_model),
        "error_model");
  check(a.cascade == b.cascade, "tracker.cascade");
  check(a.clustering == b.clustering, "clustering.enabled");
  check(a.dbscan_eps == b.dbscan_eps, "clustering.eps_m");
  check(a.dbscan_min_points == b.dbscan_min_points, "clustering.min_points");
  check(a.confidence_boost == b.confidence_boost, "clustering.confidence_boost");
  check(a.representative == b.representative, "clustering.representative");
  const tracker::Ab3dmotParams& ta = a.tracker;
  const tracker::Ab3dmotParams& tb = b.tracker;
  check(ta.motion == tb.motion, "tracker.motion");
  check(ta.per_detection_noise == tb.per_detection_noise, "tracker.noise");
  check(ta.noise_scale == tb.noise_scale, "tracker.noise_scale");
  check(ta.affinity == tb.affinity, "tracker.affinity");
  check(ta.giou_threshold == tb.giou_threshold, "tracker.threshold");
  check(ta.min_hits == tb.min_hits, "tracker.min_hits");
  check(ta.max_age == tb.max_age, "tracker.max_age");
  check(ta.p0_box == tb.p0_box, "tracker.p0_box");
  check(ta.p0_velocity == tb.p0_velocity, "tracker.p0_velocity");
  check(ta.q_box == tb.q_box, "tracker.q_box");
  check(ta.q_velocity == tb.q_velocity, "tracker.q_velocity");
  check(ta.r == tb.r, "tracker.r");
  check(ta.wavelet.enabled == tb.wavelet.enabled, "wavelet.enabled");
  check(ta.wavelet.window == tb.wavelet.window, "wavelet.window");
  check(ta.wavelet.levels == tb.wavelet.levels, "wavelet.levels");
  check(ta.wavelet.alpha == tb.wavelet.alpha, "wavelet.alpha");
  check(ta.wavelet.feedback == tb.wavelet.feedback, "wavelet.feedback");
  check(ta.wavelet.detrend == tb.wavelet.detrend, "wavelet.detrend");
  check((a.confidence.model == nullptr) == (b.confidence.model == nullptr) &&
            a.confidence.source == b.confidence.source,
        "confidence.model");
  check(a.confidence.min_probability == b.confidence.min_probability, "confidence.min_probability");
  check(a.confidence.hold_until_confirmed == b.confidence.hold_until_confirmed,
        "confidence.hold_until_confirmed");
  return d;
}

using Paths = std::vector<std::string>;

CdkfParams Preset(const std::string& name) {
  Result<CdkfParams> p = PresetByName(name);
  EXPECT_TRUE(p.ok()) << name << ": " << p.status().message();
  return p.ok() ? *p : CdkfParams{};
}

// The error message of a config that must fail.
std::string ErrorOf(const std::string& json, const std::string& source = "test.json") {
  Result<CdkfParams> p = ParseConfig(json, source);
  EXPECT_FALSE(p.ok()) << json;
  if (p.ok()) return "";
  EXPECT_EQ(p.status().code(), Status::Code::kInvalidArgument) << p.status().message();
  return p.status().message();
}

bool Contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

// ---------------------------------------------------------------------------------------------
// Presets

TEST(ConfigPresetTest, NamesInTableOrder) {
  EXPECT_EQ(PresetNames(), (Paths{"ab3dmot", "tracker-only", "dbscan", "graph-dbscan", "cdkf-paper",
                                  "cdkf", "cascade-fixed", "cascade"}));
}

TEST(ConfigPresetTest, EveryPresetParses) {
  for (const std::string& name : PresetNames()) {
    Result<CdkfParams> p = PresetByName(name);
    EXPECT_TRUE(p.ok()) << name << ": " << p.status().message();
  }
}

TEST(ConfigPresetTest, UnknownPresetNameIsAnErrorListingTheNames) {
  Result<CdkfParams> p = PresetByName("ab3dmot2");
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().code(), Status::Code::kInvalidArgument);
  EXPECT_TRUE(Contains(p.status().message(), "ab3dmot2")) << p.status().message();
  EXPECT_TRUE(Contains(p.status().message(), "graph-dbscan")) << p.status().message();
}

// The struct defaults with the stages of AB3DMOT: fusion and clustering off, AB3DMOT's tracker.
CdkfParams Ab3dmotDefaults() {
  CdkfParams p;
  p.graph_fusion = false;
  p.clustering = false;
  p.tracker = tracker::Ab3dmotPreset();
  return p;
}

TEST(ConfigPresetTest, Ab3dmotPresetMatchesTheStructDefaultsWhereItActs) {
  // The stage switches and every tracker and wavelet field: what decides AB3DMOT's outputs.
  Paths acting;
  for (const std::string& f : DiffFields(Preset("ab3dmot"), Ab3dmotDefaults())) {
    if (f.rfind("tracker.", 0) == 0 || f.rfind("wavelet.", 0) == 0 || f.ends_with(".enabled")) {
      acting.push_back(f);
    }
  }
  EXPECT_EQ(acting, Paths{});
}

// "The shipped config equals the struct defaults", field by field.
// Regression: the struct defaults once disagreed with the shipped JSON (DBSCAN eps 2 vs 1,
// Laplacian anchor weight 1 vs 10 and regularization 1e-3 vs 1), so CdkfParams{} quietly differed
// from the presets built on ab3dmot.json.
TEST(ConfigPresetTest, Ab3dmotPresetEqualsStructDefaultsFieldByField) {
  EXPECT_EQ(DiffFields(Preset("ab3dmot"), Ab3dmotDefaults()), Paths{});
}

TEST(ConfigPresetTest, Ab3dmotTrackerIsAb3dmotPreset) {
  const CdkfParams p = Preset("ab3dmot");
  EXPECT_FALSE(p.graph_fusion);
  EXPECT_FALSE(p.clustering);
  EXPECT_EQ(p.tracker.affinity, Affinity::kGiou3d);
  EXPECT_EQ(p.tracker.giou_threshold, -0.2);
  EXPECT_EQ(p.tracker.min_hits, 3);
  EXPECT_EQ(p.tracker.max_age, 2);
  EXPECT_FALSE(p.tracker.wavelet.enabled);
}

TEST(ConfigPresetTest, EachPresetAddsExactlyItsStage) {
  EXPECT_EQ(DiffFields(Preset("tracker-only"), Preset("ab3dmot")), Paths{"tracker.affinity"});
  EXPECT_EQ(Preset("tracker-only").tracker.affinity, Affinity::kCiou3d);
  EXPECT_EQ(DiffFields(Preset("dbscan"), Preset("tracker-only")), Paths{"clustering.enabled"});
  EXPECT_TRUE(Preset("dbscan").clustering);
  EXPECT_EQ(DiffFields(Preset("graph-dbscan"), Preset("dbscan")), Paths{"graph_fusion.enabled"});
  EXPECT_TRUE(Preset("graph-dbscan").graph_fusion);
  // cdkf-paper, the paper as written: the learned filter and the wavelet with its own window and
  // threshold scale on graph-dbscan, the score-driven rules untouched.
  const Paths paper = DiffFields(Preset("cdkf-paper"), Preset("graph-dbscan"));
  EXPECT_EQ(paper, (Paths{"tracker.motion", "wavelet.enabled", "wavelet.window", "wavelet.alpha"}));
  const CdkfParams c = Preset("cdkf-paper");
  EXPECT_EQ(c.tracker.motion, tracker::MotionModel::kLearned);
  EXPECT_TRUE(c.tracker.wavelet.enabled);
  EXPECT_EQ(c.tracker.wavelet.window, 8);
  EXPECT_EQ(c.tracker.wavelet.alpha, 0.25);
  EXPECT_TRUE(c.tracker.wavelet.detrend);
  EXPECT_EQ(c.anchor_weighting, tracker::AnchorWeighting::kScore);
  EXPECT_EQ(c.representative, tracker::RepresentativeRule::kHighestScore);
  EXPECT_TRUE(c.confidence_boost);
  EXPECT_FALSE(c.error_model);
  // cdkf, the best full method: the error-model rules, the learned filter and the calibrated
  // track confidence (held back until 0.2) on graph-dbscan.
  const Paths best = DiffFields(Preset("cdkf"), Preset("graph-dbscan"));
  EXPECT_EQ(best, (Paths{"graph_fusion.edge_scale_m", "graph_fusion.anchor_weighting",
                         "graph_fusion.consistency_gate", "graph_fusion.disputed_score_factor",
                         "error_model", "clustering.representative", "tracker.motion",
                         "tracker.min_hits", "confidence.model", "confidence.min_probability",
                         "confidence.hold_until_confirmed"}));
  const CdkfParams b = Preset("cdkf");
  ASSERT_TRUE(b.error_model);
  EXPECT_EQ(b.error_model_source, "builtin");
  EXPECT_EQ(b.anchor_weighting, tracker::AnchorWeighting::kBestLocalized);
  EXPECT_EQ(b.representative, tracker::RepresentativeRule::kBestLocalized);
  EXPECT_GT(b.consistency_gate, 0);
  EXPECT_FALSE(b.tracker.wavelet.enabled);
  // The cascades: sequential updates on tracker-only, with the error model's noise or R = I.
  EXPECT_EQ(DiffFields(Preset("cascade-fixed"), Preset("tracker-only")), Paths{"tracker.cascade"});
  EXPECT_EQ(DiffFields(Preset("cascade"), Preset("tracker-only")),
            (Paths{"error_model", "tracker.cascade", "tracker.noise"}));
}

TEST(ConfigErrorTest, RulesThatNeedTheErrorModelSayWhichKey) {
  EXPECT_TRUE(Contains(ErrorOf(R"({"clustering": {"representative": "fused"}})"),
                       "test.json: clustering.representative: needs an error model"));
  EXPECT_TRUE(Contains(ErrorOf(R"({"graph_fusion": {"anchor_weighting": "inverse_variance"}})"),
                       "graph_fusion.anchor_weighting: needs an error model"));
  EXPECT_TRUE(Contains(ErrorOf(R"({"graph_fusion": {"consistency_gate": 5}})"),
                       "graph_fusion.consistency_gate: needs an error model"));
  EXPECT_TRUE(Contains(ErrorOf(R"({"tracker": {"noise": "error_model"}})"),
                       "tracker.noise: needs an error model"));
  // "none" switches a preset's model off, and then its rules are refused.
  EXPECT_TRUE(
      Contains(ErrorOf(R"({"preset": "cdkf", "error_model": "none"})"), "needs an error model"));
  EXPECT_TRUE(Contains(ErrorOf(R"({"error_model": "/no/such/model.json"})"),
                       "test.json: error_model: /no/such/model.json"));
  EXPECT_TRUE(Contains(ErrorOf(R"({"error_model": 3})"), "error_model: must be"));
  EXPECT_TRUE(Contains(ErrorOf(R"({"preset": "cascade", "tracker": {"motion": "learned"}})"),
                       "tracker.cascade: sequential per-agent updates need \"motion\": \"cv\""));
  EXPECT_TRUE(
      Contains(ErrorOf(R"({"clustering": {"representative": "median"}})"),
               "clustering.representative: must be one of highest_score, best_localized, fused"));
}

TEST(ConfigPresetTest, GraphDbscanLaplacianParameters) {
  const CdkfParams p = Preset("graph-dbscan");
  EXPECT_EQ(p.laplacian.anchor_weight, 10.0);
  EXPECT_EQ(p.laplacian.regularization, 1.0);
  EXPECT_EQ(p.laplacian.cross_agent_factor, 1.0);
  EXPECT_EQ(p.laplacian.edge_scale, 10.0);
  EXPECT_EQ(p.dbscan_eps, 1.0);
  EXPECT_EQ(p.cross_agent_ciou_threshold, 0.0);
}

// ---------------------------------------------------------------------------------------------
// Errors name the source and the key path

TEST(ConfigErrorTest, UnknownTopLevelKey) {
  const std::string e = ErrorOf(R"({"trackr": {"max_age": 3}})");
  EXPECT_TRUE(Contains(e, "test.json")) << e;
  EXPECT_TRUE(Contains(e, "trackr: unknown key")) << e;
}

TEST(ConfigErrorTest, UnknownNestedKey) {
  const std::string e = ErrorOf(R"({"tracker": {"max_agee": 3}})");
  EXPECT_TRUE(Contains(e, "test.json: tracker.max_agee: unknown key")) << e;
}

TEST(ConfigErrorTest, WrongType) {
  std::string e = ErrorOf(R"({"tracker": {"min_hits": "3"}})");
  EXPECT_TRUE(Contains(e, "test.json: tracker.min_hits")) << e;
  EXPECT_TRUE(Contains(e, "integer")) << e;
  e = ErrorOf(R"({"tracker": {"min_hits": 3.5}})");
  EXPECT_TRUE(Contains(e, "tracker.min_hits")) << e;
  e = ErrorOf(R"({"clustering": {"enabled": 1}})");
  EXPECT_TRUE(Contains(e, "clustering.enabled")) << e;
  e = ErrorOf(R"({"graph_fusion": {"anchor_weight": "10"}})");
  EXPECT_TRUE(Contains(e, "graph_fusion.anchor_weight: must be a number")) << e;
}

TEST(ConfigErrorTest, OutOfRange) {
  std::string e = ErrorOf(R"({"tracker": {"max_age": 0}})");
  EXPECT_TRUE(Contains(e, "test.json: tracker.max_age")) << e;
  EXPECT_TRUE(Contains(e, "got 0")) << e;
  e = ErrorOf(R"({"clustering": {"eps_m": -1}})");
  EXPECT_TRUE(Contains(e, "clustering.eps_m")) << e;
  e = ErrorOf(R"({"wavelet": {"window": 2}})");
  EXPECT_TRUE(Contains(e, "wavelet.window")) << e;
}

TEST(ConfigErrorTest, BadAffinityString) {
  const std::string e = ErrorOf(R"({"tracker": {"affinity": "iou"}})");
  EXPECT_TRUE(Contains(e, "test.json: tracker.affinity")) << e;
  EXPECT_TRUE(Contains(e, "giou")) << e;
  EXPECT_TRUE(Contains(e, "ciou")) << e;
  EXPECT_TRUE(Contains(e, "iou\"")) << e;
}

TEST(ConfigErrorTest, InvalidJson) {
  std::string e = ErrorOf(R"({"tracker": {"max_age": 3,}})", "broken.json");
  EXPECT_TRUE(Contains(e, "broken.json")) << e;
  EXPECT_TRUE(Contains(e, "JSON")) << e;
  e = ErrorOf("", "empty.json");
  EXPECT_TRUE(Contains(e, "empty.json")) << e;
  e = ErrorOf("[1, 2]", "array.json");
  EXPECT_TRUE(Contains(e, "array.json: must be a JSON object")) << e;
}

TEST(ConfigErrorTest, UnknownPreset) {
  std::string e = ErrorOf(R"({"preset": "cdkf2"})");
  EXPECT_TRUE(Contains(e, "test.json: preset")) << e;
  EXPECT_TRUE(Contains(e, "cdkf2")) << e;
  e = ErrorOf(R"({"preset": 3})");
  EXPECT_TRUE(Contains(e, "test.json: preset")) << e;
}

TEST(ConfigErrorTest, NonObjectSection) {
  std::string e = ErrorOf(R"({"tracker": 3})");
  EXPECT_TRUE(Contains(e, "test.json: tracker: must be an object")) << e;
  e = ErrorOf(R"({"wavelet": [true]})");
  EXPECT_TRUE(Contains(e, "test.json: wavelet: must be an object")) << e;
}

// ---------------------------------------------------------------------------------------------
// Partial configs

TEST(ConfigParseTest, PartialConfigKeepsThePresetsOtherValues) {
  Result<CdkfParams> p = ParseConfig(R"({"preset":"cdkf","clustering":{"eps_m":2.5}})", "p.json");
  ASSERT_TRUE(p.ok()) << p.status().message();
  EXPECT_EQ(p->dbscan_eps, 2.5);
  EXPECT_EQ(DiffFields(*p, Preset("cdkf")), Paths{"clustering.eps_m"});
}

TEST(ConfigParseTest, WithoutPresetTheStructDefaultsApply) {
  Result<CdkfParams> p = ParseConfig(R"({"tracker": {"max_age": 4}})", "p.json");
  ASSERT_TRUE(p.ok()) << p.status().message();
  CdkfParams want;
  want.tracker.max_age = 4;
  EXPECT_EQ(DiffFields(*p, want), Paths{});
  p = ParseConfig("{}", "empty.json");
  ASSERT_TRUE(p.ok()) << p.status().message();
  EXPECT_EQ(DiffFields(*p, CdkfParams{}), Paths{});
}

TEST(ConfigParseTest, DescriptionIsAllowed) {
  Result<CdkfParams> p = ParseConfig(R"({"description": "mine", "preset": "dbscan"})", "d.json");
  ASSERT_TRUE(p.ok()) << p.status().message();
  EXPECT_EQ(DiffFields(*p, Preset("dbscan")), Paths{});
}

// ---------------------------------------------------------------------------------------------
// Round trip

TEST(ConfigJsonTest, RoundTripOfEveryPreset) {
  for (const std::string& name : PresetNames()) {
    const CdkfParams p = Preset(name);
    const std::string json = ConfigToJson(p);
    Result<CdkfParams> back = ParseConfig(json, name + ".printed");
    ASSERT_TRUE(back.ok()) << name << ": " << back.status().message() << "\n" << json;
    EXPECT_EQ(DiffFields(*back, p), Paths{}) << name << "\n" << json;
  }
}

TEST(ConfigJsonTest, RoundTripOfUnusualValues) {
  CdkfParams p;
  p.cross_agent_ciou_threshold = -0.123456789012345;
  p.laplacian.regularization = 1e-7;
  p.dbscan_eps = 0.1 + 0.2;  // not exactly representable in short decimal
  p.dbscan_min_points = 3;
  p.confidence_boost = false;
  p.tracker.affinity = Affinity::kCiou3d;
  p.tracker.q_velocity = 1.0 / 3.0;
  p.tracker.wavelet.enabled = true;
  p.tracker.wavelet.feedback = true;
  p.tracker.wavelet.detrend = false;
  p.tracker.wavelet.levels = 5;
  Result<CdkfParams> back = ParseConfig(ConfigToJson(p), "unusual");
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(DiffFields(*back, p), Paths{}) << ConfigToJson(p);
}

// ---------------------------------------------------------------------------------------------
// Files

TEST(ConfigFileTest, LoadsAFile) {
  testing::TempDir tmp;
  const std::string path = tmp.File("mine.json");
  std::ofstream(path) << "{\n  \"preset\": \"graph-dbscan\",\n  \"tracker\": {\"max_age\": 5}\n}\n";
  Result<CdkfParams> p = LoadConfigFile(path);
  ASSERT_TRUE(p.ok()) << p.status().message();
  EXPECT_EQ(DiffFields(*p, Preset("graph-dbscan")), Paths{"tracker.max_age"});
  EXPECT_EQ(p->tracker.max_age, 5);
}

TEST(ConfigFileTest, ErrorsInAFileNameThePath) {
  testing::TempDir tmp;
  const std::string path = tmp.File("bad.json");
  std::ofstream(path) << R"({"tracker": {"max_agee": 5}})";
  Result<CdkfParams> p = LoadConfigFile(path);
  ASSERT_FALSE(p.ok());
  EXPECT_TRUE(Contains(p.status().message(), path + ": tracker.max_agee")) << p.status().message();
}

TEST(ConfigFileTest, MissingFileNamesThePath) {
  testing::TempDir tmp;
  const std::string path = tmp.File("nope.json");
  Result<CdkfParams> p = LoadConfigFile(path);
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().code(), Status::Code::kNotFound) << p.status().message();
  EXPECT_TRUE(Contains(p.status().message(), path)) << p.status().message();
}

}  // namespace
}  // namespace cdkf::dataset
