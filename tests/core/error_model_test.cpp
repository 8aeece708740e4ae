// The detection error model: sigma lines, residuals and the closed-form fit on draws with known
// noise (the fit on simulated scenes is in tests/dataset/error_model_io_test.cpp).
#include "cdkf/fusion/error_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace cdkf {
namespace {

TEST(ErrorModelTest, SigmaFollowsTheLogLineAndScalesSizes) {
  DetectionErrorModel m = UniformErrorModel();
  m.ego.line[kErrX] = {std::log(0.1), 0.01, 0.2};
  m.ego.line[kErrL] = {std::log(0.05), 0, 0};
  m.ego.line[kErrYaw] = {-20, 0, 0};  // below the floor
  m.cooperative.line[kErrX] = {std::log(0.5), 0, 0};
  const Box3D box{0, 0, 0, 4.0, 2.0, 1.5, 0};
  const ErrorSigma ego = m.Sigma(0, 20.0, 0.5, box);
  EXPECT_NEAR(ego[kErrX], 0.1 * std::exp(0.01 * 20 + 0.2 * 0.5), 1e-12);
  EXPECT_NEAR(ego[kErrL], 0.05 * 4.0, 1e-12);
  EXPECT_DOUBLE_EQ(ego[kErrYaw], kMinSigma[kErrYaw]);
  EXPECT_DOUBLE_EQ(ego[kErrW], 1.0 * 2.0);  // exp(0) times the width
  // Agents >= 1 share the cooperative model.
  EXPECT_NEAR(m.Sigma(1, 20.0, 0.5, box)[kErrX], 0.5, 1e-12);
  EXPECT_NEAR(m.Sigma(3, 20.0, 0.5, box)[kErrX], 0.5, 1e-12);
}

TEST(ErrorModelTest, ResidualTakesYawModuloPiAndSizesRelative) {
  const Box3D truth{1, -1, 2, 4, 2, 1.5, 0.1};
  Box3D det = truth;
  det.x += 0.3;
  det.l = 5.0;
  det.yaw = 0.15 + std::numbers::pi;  // a flipped heading, 0.05 off
  const ErrorSigma e = ErrorResidual(det, truth);
  EXPECT_NEAR(e[kErrX], 0.3, 1e-12);
  EXPECT_NEAR(e[kErrYaw], 0.05, 1e-12);
  EXPECT_NEAR(e[kErrL], (5.0 - 4.0) / 5.0, 1e-12);
  EXPECT_DOUBLE_EQ(e[kErrZ], 0.0);
}

// Draws detections whose x error has sigma 0.1 exp(0.02 range) (ego) or
// 0.4 exp(0.01 range + 0.5 (1 - score)) (cooperative), with 2 % gross outliers that the trimming
// must ignore.
std::vector<ErrorSample> Draws(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> range(2, 70), score(0.2, 1), u(0, 1);
  std::normal_distribution<double> normal(0, 1);
  std::vector<ErrorSample> out;
  for (int i = 0; i < n; ++i) {
    ErrorSample s;
    s.agent = i % 2;
    s.range = range(rng);
    s.score = score(rng);
    s.truth = Box3D{10, -1, 5, 4, 2, 1.5, 0.3};
    s.detection = s.truth;
    const double sigma = s.agent == 0 ? 0.1 * std::exp(0.02 * s.range)
                                      : 0.4 * std::exp(0.01 * s.range + 0.5 * (1 - s.score));
    s.detection.x += u(rng) < 0.02 ? 20 * sigma : sigma * normal(rng);
    s.detection.yaw += 0.05 * normal(rng);
    out.push_back(s);
  }
  return out;
}

TEST(ErrorModelTest, FitRecoversTheLinesDespiteOutliers) {
  Result<DetectionErrorModel> m = FitErrorModel(Draws(40000, 7));
  ASSERT_TRUE(m.ok()) << m.status().message();
  const SigmaLine& e = m->ego.line[kErrX];
  EXPECT_NEAR(e.a, std::log(0.1), 0.05);
  EXPECT_NEAR(e.b, 0.02, 0.001);
  EXPECT_NEAR(e.c, 0.0, 0.05);
  const SigmaLine& c = m->cooperative.line[kErrX];
  EXPECT_NEAR(c.a, std::log(0.4), 0.05);
  EXPECT_NEAR(c.b, 0.01, 0.001);
  EXPECT_NEAR(c.c, 0.5, 0.06);
  EXPECT_NEAR(std::exp(m->ego.line[kErrYaw].a), 0.05, 0.003);
  // Calibrated on fresh draws: about 68 % of the errors within one sigma.
  const auto cal = CalibrateErrorModel(*m, Draws(20000, 8));
  EXPECT_NEAR(cal[0].within_1sigma[kErrX], 0.683, 0.03);
  EXPECT_NEAR(cal[1].within_1sigma[kErrX], 0.683, 0.03);
  EXPECT_EQ(cal[0].samples + cal[1].samples, 20000);
}

TEST(ErrorModelTest, TooFewSamplesIsAnErrorNamingTheAgentClass) {
  std::vector<ErrorSample> s = Draws(100, 1);
  for (ErrorSample& x : s) x.agent = 0;  // no cooperative samples
  Result<DetectionErrorModel> m = FitErrorModel(s);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("cooperative"), std::string::npos) << m.status().message();
}

}  // namespace
}  // namespace cdkf
