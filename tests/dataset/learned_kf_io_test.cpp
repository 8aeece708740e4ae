// The learned filter's weights file: the shipped model loads (from the file and compiled in)
// with the expected shapes, round trips, and corrupt files are clear errors.
#include "cdkf/dataset/learned_kf_io.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "test_env.h"

namespace cdkf::dataset {
namespace {

std::string ModelPath() { return std::string(CDKF_SAMPLE_DIR) + "/../../models/learned_kf.bin"; }

TEST(LearnedKfIoTest, ShippedWeightsLoadWithExpectedShapes) {
  Result<filter::LearnedKfWeights> file = ReadLearnedKf(ModelPath());
  ASSERT_TRUE(file.ok()) << file.status().ToString();
  EXPECT_TRUE(file->ShapesValid());
  Result<filter::LearnedKfWeights> builtin = BuiltinLearnedKf();
  ASSERT_TRUE(builtin.ok()) << builtin.status().ToString();
  EXPECT_EQ(builtin->w1, file->w1) << "the compiled-in model is models/learned_kf.bin";
  EXPECT_EQ(builtin->w_out, file->w_out);
  EXPECT_GT(file->w1.cwiseAbs().maxCoeff(), 0.0f) << "a trained model, not zeros";
}

TEST(LearnedKfIoTest, TheShippedNoiseAwareModelLoads) {
  Result<filter::LearnedKfWeights> file =
      ReadLearnedKf(std::string(CDKF_SAMPLE_DIR) + "/../../models/learned_kf_noise.bin");
  ASSERT_TRUE(file.ok()) << file.status().ToString();
  EXPECT_TRUE(file->NoiseInput());
  Result<filter::LearnedKfWeights> builtin = BuiltinLearnedKfNoise();
  ASSERT_TRUE(builtin.ok()) << builtin.status().ToString();
  EXPECT_EQ(builtin->w_ih, file->w_ih) << "the compiled-in model is models/learned_kf_noise.bin";
  EXPECT_FALSE(BuiltinLearnedKf()->NoiseInput());
}

TEST(LearnedKfIoTest, WriteThenReadRoundTrips) {
  testing::TempDir tmp;
  filter::LearnedKfWeights w = filter::LearnedKfWeights::Zero();
  w.w1(3, 4) = 1.5f;
  w.b_out(6) = -2.25f;
  w.w_hh(47, 15) = 0.125f;
  ASSERT_TRUE(WriteLearnedKf(tmp.File("m.bin"), w).ok());
  Result<filter::LearnedKfWeights> r = ReadLearnedKf(tmp.File("m.bin"));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->w1, w.w1);
  EXPECT_EQ(r->b_out, w.b_out);
  EXPECT_EQ(r->w_hh, w.w_hh);
}

// A weights path comes from a configuration: only a regular file of a weights file's size is
// read, so /dev/zero (endless) and a FIFO (would block) are refused at once.
TEST(LearnedKfIoTest, OnlyARegularWeightsFileIsRead) {
  Result<filter::LearnedKfWeights> zero = ReadLearnedKf("/dev/zero");
  ASSERT_FALSE(zero.ok());
  EXPECT_NE(zero.status().message().find("not a regular file"), std::string::npos)
      << zero.status().message();
  const std::string fifo =
      std::filesystem::temp_directory_path() / ("cdkf-fifo-" + std::to_string(::getpid()));
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  Result<filter::LearnedKfWeights> pipe = ReadLearnedKf(fifo);
  ::unlink(fifo.c_str());
  ASSERT_FALSE(pipe.ok());
  EXPECT_NE(pipe.status().message().find("not a regular file"), std::string::npos);
}

TEST(LearnedKfIoTest, CorruptFilesAreErrorsNamingTheProblem) {
  testing::TempDir tmp;
  ASSERT_TRUE(WriteLearnedKf(tmp.File("m.bin"), filter::LearnedKfWeights::Zero()).ok());
  std::ifstream in(tmp.File("m.bin"), std::ios::binary);
  const std::string good((std::istreambuf_iterator<char>(in)), {});
  Result<filter::LearnedKfWeights> r = ParseLearnedKf("not a model", "x.bin");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("x.bin"), std::string::npos);
  EXPECT_NE(r.status().message().find("magic"), std::string::npos);
  r = ParseLearnedKf(good.substr(0, good.size() - 10), "t.bin");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("truncated"), std::string::npos) << r.status().message();
  r = ParseLearnedKf(good + "xx", "t.bin");
  EXPECT_FALSE(r.ok());
  std::string wrong_shape = good;
  wrong_shape[12] = 7;  // rows of w1
  r = ParseLearnedKf(wrong_shape, "s.bin");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("w1"), std::string::npos) << r.status().message();
  EXPECT_EQ(ReadLearnedKf(tmp.File("missing.bin")).status().code(), Status::Code::kNotFound);
}

}  // namespace
}  // namespace cdkf::dataset
