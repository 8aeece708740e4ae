// The error model fitted on simulated scenes recovers the simulator's configured noise, and the
// model file round-trips and rejects bad documents by key.
#include "cdkf/dataset/error_model_io.h"

#include <gtest/gtest.h>

#include "cdkf/dataset/scene_sim.h"

namespace cdkf::dataset {
namespace {

std::vector<SimSequence> Scenes(const SimProfile& profile) {
  SimOptions o;
  o.sequences = 3;
  o.frames = 120;
  o.agents = 2;
  o.seed = 11;
  o.profile = profile;
  std::vector<SimSequence> out;
  for (int i = 0; i < o.sequences; ++i) {
    Result<SimSequence> s = SimulateSequence(o, i);
    EXPECT_TRUE(s.ok()) << s.status().message();
    out.push_back(std::move(*s));
  }
  return out;
}

TEST(ErrorModelFitTest, RecoversTheSimulatorsDetectorNoise) {
  Result<SimProfile> profile = ProfileByName("v2v4real");
  ASSERT_TRUE(profile.ok());
  const SimProfile& p = *profile;
  // In each agent's own frame the error is the detector's: centre sigma
  // pos_sigma_near + pos_sigma_per_m * range on x and z, height_sigma, yaw_sigma, and a relative
  // size_sigma, for every agent alike.
  const auto samples = ErrorSamplesFromSimulation(Scenes(p), p.sensor_height, /*local=*/true);
  ASSERT_GT(samples.size(), 5000u);
  Result<DetectionErrorModel> m = FitErrorModel(samples);
  ASSERT_TRUE(m.ok()) << m.status().message();
  const Box3D box{0, 0, 0, 4.5, 1.9, 1.6, 0};
  for (int agent : {0, 1}) {
    // The log-linear model against the simulator's linear growth with range: within 15 % over
    // the ranges where most detections lie, at a typical score.
    for (double r : {10.0, 30.0, 50.0}) {
      const ErrorSigma s = m->Sigma(agent, r, 0.55, box);
      const double want = p.pos_sigma_near + r * p.pos_sigma_per_m;
      EXPECT_NEAR(s[kErrX], want, 0.15 * want) << "agent " << agent << " range " << r;
      EXPECT_NEAR(s[kErrZ], want, 0.15 * want) << "agent " << agent << " range " << r;
    }
    const ErrorSigma s = m->Sigma(agent, 30, 0.55, box);
    EXPECT_NEAR(s[kErrY], p.height_sigma, 0.15 * p.height_sigma) << agent;
    EXPECT_NEAR(s[kErrYaw], p.yaw_sigma, 0.15 * p.yaw_sigma) << agent;
    EXPECT_NEAR(s[kErrL] / box.l, p.size_sigma, 0.15 * p.size_sigma) << agent;
    EXPECT_NEAR(s[kErrW] / box.w, p.size_sigma, 0.15 * p.size_sigma) << agent;
    EXPECT_NEAR(s[kErrH] / box.h, p.size_sigma, 0.15 * p.size_sigma) << agent;
    // The simulator's noise does not depend on the score: the score term stays small.
    const AgentErrorModel& a = agent == 0 ? m->ego : m->cooperative;
    EXPECT_LT(std::abs(a.line[kErrX].c), 0.3) << agent;
  }
}

TEST(ErrorModelFitTest, PoseErrorMakesTheCooperativeAgentLessPrecise) {
  Result<SimProfile> profile = ProfileByName("v2v4real");
  ASSERT_TRUE(profile.ok());
  // In the ego frame the other agent's boxes also carry the reported pose's error
  // (pose_sigma_xy = 0.25 m per axis), the ego's do not.
  const auto samples = ErrorSamplesFromSimulation(Scenes(*profile), profile->sensor_height,
                                                  /*local=*/false);
  Result<DetectionErrorModel> m = FitErrorModel(samples);
  ASSERT_TRUE(m.ok()) << m.status().message();
  const Box3D box{0, 0, 0, 4, 2, 1.5, 0};
  const double ego = m->Sigma(0, 20, 0.6, box)[kErrX];
  const double coop = m->Sigma(1, 20, 0.6, box)[kErrX];
  const double detector = profile->pos_sigma_near + 20 * profile->pos_sigma_per_m;
  EXPECT_NEAR(ego, detector, 0.04);
  // sqrt(detector^2 + pose^2), give or take the pose's yaw error times the range.
  EXPECT_NEAR(coop, std::hypot(detector, profile->pose_sigma_xy), 0.08);
  EXPECT_GT(coop, ego + 0.05);
}

TEST(ErrorModelIoTest, RoundTripsAndNamesBadKeys) {
  DetectionErrorModel m = UniformErrorModel();
  m.ego.line[kErrX] = {-2.1, 0.003, 0.25};
  m.cooperative.samples = 42;
  const std::string text = ErrorModelToJson(m, R"({"data": "test"})");
  Result<DetectionErrorModel> back = ParseErrorModel(text, "m.json");
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(*back, m);

  auto error_of = [](const std::string& doc) {
    Result<DetectionErrorModel> r = ParseErrorModel(doc, "m.json");
    return r.ok() ? std::string("ok") : r.status().message();
  };
  EXPECT_NE(error_of("{").find("m.json: not valid JSON"), std::string::npos);
  EXPECT_NE(error_of(R"({"format": "other"})").find("m.json: format"), std::string::npos);
  std::string bad = text;
  bad.replace(bad.find("\"x\""), 3, "\"q\"");
  EXPECT_NE(error_of(bad).find("ego.q: unknown key"), std::string::npos) << error_of(bad);
  std::string short_line = ErrorModelToJson(m);
  const size_t at = short_line.find("\"y\"");
  short_line.replace(short_line.find('[', at),
                     short_line.find(']', at) - short_line.find('[', at) + 1, "[1, 2]");
  EXPECT_NE(error_of(short_line).find("ego.y: must be [a, b, c]"), std::string::npos)
      << error_of(short_line);
}

TEST(ErrorModelIoTest, TheBuiltinModelLoads) {
  Result<DetectionErrorModel> m = BuiltinErrorModel();
  ASSERT_TRUE(m.ok()) << m.status().message();
  // The shipped fit: the ego's boxes are the more precise at every range.
  const Box3D box{0, 0, 0, 4.5, 1.9, 1.6, 0};
  for (double r : {5.0, 20.0, 40.0, 60.0})
    EXPECT_LT(m->Sigma(0, r, 0.6, box)[kErrX], m->Sigma(1, r, 0.6, box)[kErrX]) << r;
}

}  // namespace
}  // namespace cdkf::dataset
