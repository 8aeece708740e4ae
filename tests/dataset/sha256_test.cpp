// The SHA-256 a run records of its weights (issue 30: weights were recorded as "builtin", so two
// builds with different weights looked the same).
#include "cdkf/dataset/sha256.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "cdkf/dataset/config.h"
#include "cdkf/dataset/error_model_io.h"
#include "cdkf/dataset/learned_kf_io.h"
#include "test_env.h"

namespace cdkf::dataset {
namespace {

// FIPS 180-2's test vectors.
TEST(Sha256Test, KnownVectors) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

TEST(Sha256Test, AFileHashesAsItsBytesAndAMissingOneIsNamed) {
  testing::TempDir tmp;
  const std::string path = tmp.File("w.bin");
  std::string bytes(200000, '\0');  // more than one read buffer
  for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>(i * 31 + 7);
  std::ofstream(path, std::ios::binary) << bytes;
  EXPECT_EQ(*FileSha256(path), Sha256Hex(bytes));
  const Result<std::string> missing = FileSha256(tmp.File("none.bin"));
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("none.bin"), std::string::npos);
  const Result<std::string> endless = FileSha256("/dev/zero", 1 << 20);
  ASSERT_FALSE(endless.ok());
  EXPECT_NE(endless.status().message().find("/dev/zero"), std::string::npos);
}

// The compiled-in weights hash as the shipped files do, so `sha256sum models/*` checks a record.
TEST(Sha256Test, BuiltinWeightsHashAsTheShippedFiles) {
  const std::string models = std::string(CDKF_SAMPLE_DIR) + "/../../models/";
  EXPECT_EQ(*LearnedKfSha256("builtin"), *FileSha256(models + "learned_kf.bin"));
  EXPECT_EQ(*LearnedKfSha256("builtin-noise"), *FileSha256(models + "learned_kf_noise.bin"));
  EXPECT_EQ(*ErrorModelSha256("builtin"), *FileSha256(models + "error_model.json"));
  EXPECT_NE(*LearnedKfSha256("builtin"), *LearnedKfSha256("builtin-noise"));
}

TEST(Sha256Test, TheConfigurationNamesTheWeightsItUsesByTheirHash) {
  const nlohmann::json cdkf = nlohmann::json::parse(ConfigToJson(*PresetByName("cdkf")));
  ASSERT_EQ(cdkf["tracker"]["motion"], "learned");
  EXPECT_EQ(cdkf["tracker"]["weights_sha256"], *LearnedKfSha256("builtin"));
  EXPECT_EQ(cdkf["error_model_sha256"], *ErrorModelSha256("builtin"));
  // Weights that are not used are not named.
  const nlohmann::json ab3dmot = nlohmann::json::parse(ConfigToJson(*PresetByName("ab3dmot")));
  EXPECT_FALSE(ab3dmot["tracker"].contains("weights_sha256")) << ab3dmot.dump();
  EXPECT_FALSE(ab3dmot.contains("error_model_sha256")) << ab3dmot.dump();

  // Other weights, other hash; the stored document parses back, its hash recomputed.
  testing::TempDir tmp;
  const std::string other = tmp.File("other.bin");
  ASSERT_TRUE(WriteLearnedKf(other, *BuiltinLearnedKfNoise()).ok());
  nlohmann::json doc = cdkf;
  doc["tracker"]["weights"] = other;
  doc["tracker"]["weights_sha256"] = "stale";
  Result<tracker::CdkfParams> back = ParseConfig(doc.dump(), "stored");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  const nlohmann::json again = nlohmann::json::parse(ConfigToJson(*back));
  EXPECT_EQ(again["tracker"]["weights_sha256"], *FileSha256(other));
  EXPECT_NE(again["tracker"]["weights_sha256"], cdkf["tracker"]["weights_sha256"]);
  doc["error_model_sha256"] = 3;
  EXPECT_FALSE(ParseConfig(doc.dump(), "stored").ok());
}

}  // namespace
}  // namespace cdkf::dataset
