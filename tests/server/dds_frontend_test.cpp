// Wire-to-core conversion of the DDS front end: poses, and the rigid-pose check.
#include <gtest/gtest.h>

#include <cmath>

#include "cdkf/server/dds_frontend.h"

namespace cdkf::server {
namespace {

transport::FrameBatch OneAgent(const std::array<double, 16>& pose) {
  transport::FrameBatch b;
  transport::Frame f;
  f.sequence = "0000";
  transport::AgentFrame a;
  a.agent = "1";
  a.ego_T_agent = pose;
  a.detections.push_back({Box3D{1.0, -1.0, 0.0, 4.5, 1.9, 1.6, 0.0}, 0.8, 2});
  f.agents.push_back(a);
  b.frames.push_back(f);
  return b;
}

TEST(DdsFrontendTest, RigidPosesPassAndConvertToThePlanarTransform) {
  const double t = 0.3, c = std::cos(t), s = std::sin(t);
  const std::array<double, 16> pose = {c, -s, 0, 5.0, s, c, 0, -2.0, 0, 0, 1, 0, 0, 0, 0, 1};
  const transport::FrameBatch b = OneAgent(pose);
  ASSERT_TRUE(ValidatePoses(b).ok());
  const std::vector<FrameInput> in = ToFrameInputs(b);
  ASSERT_EQ(in.size(), 1u);
  const tracker::PlanarTransform& p = in[0].agents[0].ego_T_agent;
  EXPECT_DOUBLE_EQ(p.tx, 5.0);
  EXPECT_DOUBLE_EQ(p.tz, -2.0);
  EXPECT_NEAR(p.yaw, 0.3, 1e-12);
  // The box moves into the ego frame: (1, 0) turned by 0.3 plus (5, -2).
  const Box3D moved = p.Apply(in[0].agents[0].detections[0].box);
  EXPECT_NEAR(moved.x, 5.0 + c, 1e-12);
  EXPECT_NEAR(moved.z, -2.0 + s, 1e-12);
}

TEST(DdsFrontendTest, NonRigidPoseIsRefusedNamingTheAgent) {
  const std::array<double, 16> scaled = {2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  Status st = ValidatePoses(OneAgent(scaled));
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("frames[0].agents[0] (1).ego_T_agent"), std::string::npos)
      << st.message();
  const std::array<double, 16> tilted = {1, 0, 0, 0, 0, 0.8, -0.6, 0, 0, 0.6, 0.8, 0, 0, 0, 0, 1};
  EXPECT_FALSE(ValidatePoses(OneAgent(tilted)).ok());
}

}  // namespace
}  // namespace cdkf::server
