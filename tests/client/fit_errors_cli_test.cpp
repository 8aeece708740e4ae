// cdkf fit-errors in-process on a simulated data set: the table, the model file that a tracker
// configuration loads, the JSON form, and argument errors that name the option.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "cdkf/dataset/config.h"
#include "cdkf/dataset/error_model_io.h"
#include "commands.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

namespace fs = std::filesystem;
using cdkf::testing::TempDir;

// A small two-agent scene in the V2V4Real layout (sequences 0000-0003).
std::string Scene(const TempDir& dir) {
  SimulateArgs a;
  a.out = (fs::path(dir.path()) / "scene").string();
  a.sequences = 4;
  a.frames = 60;
  a.agents = 2;
  a.seed = 5;
  std::ostringstream out, err;
  EXPECT_EQ(RunSimulate(a, out, err), 0) << err.str();
  return a.out;
}

TEST(FitErrorsCliTest, WritesAModelThatATrackerConfigurationLoads) {
  TempDir dir;
  FitErrorsArgs args;
  args.data = Scene(dir);
  args.train = "0000-0002";
  args.validate = "0003-0003";
  args.out = (fs::path(dir.path()) / "model.json").string();
  std::ostringstream out, err;
  ASSERT_EQ(RunFitErrors(args, out, err), 0) << err.str();
  EXPECT_NE(out.str().find("| ego | x |"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("| cooperative | yaw |"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("held out on 0003-0003"), std::string::npos) << out.str();

  Result<DetectionErrorModel> m = dataset::ReadErrorModel(args.out);
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_GT(m->ego.samples, 100);
  // The simulated cooperative boxes carry the pose error (0.25 m): less precise than the ego's.
  const Box3D box{0, 0, 0, 4.5, 1.9, 1.6, 0};
  EXPECT_GT(m->Sigma(1, 20, 0.6, box)[kErrX], m->Sigma(0, 20, 0.6, box)[kErrX]);

  const std::string config = (fs::path(dir.path()) / "cdkf.json").string();
  std::ofstream(config) << R"({"preset": "cdkf", "error_model": ")" << args.out << "\"}\n";
  Result<tracker::CdkfParams> params = dataset::LoadConfigFile(config);
  ASSERT_TRUE(params.ok()) << params.status().message();
  ASSERT_TRUE(params->error_model);
  EXPECT_EQ(*params->error_model, *m);
  EXPECT_EQ(params->error_model_source, args.out);

  // --json prints the same model.
  args.out.clear();
  args.json = true;
  std::ostringstream json_out;
  ASSERT_EQ(RunFitErrors(args, json_out, err), 0) << err.str();
  Result<DetectionErrorModel> again = dataset::ParseErrorModel(json_out.str(), "stdout");
  ASSERT_TRUE(again.ok()) << again.status().message();
  EXPECT_EQ(*again, *m);
  const auto doc = nlohmann::json::parse(json_out.str());
  EXPECT_EQ(doc["fit"]["train"], "0000-0002");
  EXPECT_TRUE(doc["fit"]["validation"]["ego"]["x"].contains("within_1sigma"));
}

TEST(FitErrorsCliTest, BadRangesAreNamed) {
  TempDir dir;
  FitErrorsArgs args;
  args.data = Scene(dir);
  std::ostringstream out, err;
  args.train = "0000";
  EXPECT_EQ(RunFitErrors(args, out, err), 2);
  EXPECT_NE(err.str().find("--train '0000': expected FIRST-LAST"), std::string::npos) << err.str();
  err.str("");
  args.train = "0000-0002";
  args.validate = "0100-0200";
  EXPECT_EQ(RunFitErrors(args, out, err), 2);
  EXPECT_NE(err.str().find("--validate '0100-0200': no sequence"), std::string::npos) << err.str();
}

}  // namespace
}  // namespace cdkf::client
