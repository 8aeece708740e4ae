// What an evaluation was made of (cdkf/dataset/evaluated_data.h): the differences gate and
// compare refuse, named; unknown fields are not compared.
#include "cdkf/dataset/evaluated_data.h"

#include <gtest/gtest.h>

namespace cdkf::dataset {
namespace {

using nlohmann::json;

json Document(const std::vector<std::pair<std::string, int>>& sequences, double iou = 0.25) {
  json doc = {{"iou", iou},
              {"class", "car"},
              {"overall", json::object()},
              {"per_sequence", json::object()}};
  for (const auto& [name, gt] : sequences) {
    for (const char* p : {"3d", "ab3dmot"})
      doc["per_sequence"][name][p] = {{"tp", gt - 3}, {"fn", 3}, {"fp", 1}};
  }
  return doc;
}

TEST(EvaluatedDataTest, TheSameDataHasNoDifference) {
  const EvaluatedData a = EvaluatedOfStored(Document({{"0000", 50}, {"0001", 7}}), "3d", 120);
  EXPECT_TRUE(DataDifferences(a, a).empty());
  ASSERT_TRUE(a.per_sequence.has_value());
  EXPECT_EQ(a.per_sequence->at("0000").gt_boxes, 50);
  EXPECT_EQ(a.per_sequence->at("0000").frames, -1);  // not stored
  EXPECT_EQ(a.sequences, 2);
  EXPECT_EQ(a.Describe(), "protocol 3d, IoU 0.25, 2 sequences, 120 frames, class car");
}

TEST(EvaluatedDataTest, EachDifferenceIsNamed) {
  const EvaluatedData a =
      EvaluatedOfStored(Document({{"0000", 50}, {"0001", 7}, {"0002", 9}}), "3d", 120);
  const EvaluatedData fewer = EvaluatedOfStored(Document({{"0000", 50}, {"0001", 7}}), "3d", 80);
  EXPECT_EQ(JoinDifferences(DataDifferences(a, fewer, "run 1", "run 8")),
            "3 vs 2 sequences (0002 only in run 1); 120 vs 80 frames");
  const EvaluatedData other =
      EvaluatedOfStored(Document({{"0000", 50}, {"0001", 7}, {"0007", 9}}), "3d", 120);
  EXPECT_EQ(JoinDifferences(DataDifferences(a, other, "run 1", "run 2")),
            "sequences differ (0002 only in run 1; 0007 only in run 2)");
  const EvaluatedData boxes =
      EvaluatedOfStored(Document({{"0000", 51}, {"0001", 7}, {"0002", 9}}), "3d", 120);
  EXPECT_EQ(DataDifferences(a, boxes),
            (std::vector<std::string>{"sequence 0000: 50 vs 51 ground-truth boxes"}));
  const EvaluatedData iou =
      EvaluatedOfStored(Document({{"0000", 50}, {"0001", 7}, {"0002", 9}}, 0.5), "ab3dmot", 120);
  EXPECT_EQ(DataDifferences(a, iou),
            (std::vector<std::string>{"protocol 3d vs ab3dmot", "IoU 0.25 vs 0.5"}));
  EvaluatedData classes = a;
  classes.object_class = "car,pedestrian";
  EXPECT_EQ(DataDifferences(a, classes), (std::vector<std::string>{"class car vs car,pedestrian"}));
  EvaluatedData fa = a, fb = a;
  fa.input_fingerprint = "3fa2";
  fb.input_fingerprint = "9c01";
  EXPECT_EQ(DataDifferences(fa, fb),
            (std::vector<std::string>{
                "input fingerprint 3fa2... vs 9c01... (other detections or agents)"}));
  EXPECT_TRUE(DataDifferences(fa, a).empty());  // one unknown: not compared
  fa.per_sequence->at("0001").frames = 40;
  fb.input_fingerprint = "";
  fb.per_sequence->at("0001").frames = 41;
  EXPECT_EQ(DataDifferences(fa, fb), (std::vector<std::string>{"sequence 0001: 40 vs 41 frames"}));
}

TEST(EvaluatedDataTest, UnknownFieldsAreNotCompared) {
  const EvaluatedData a = EvaluatedOfStored(Document({{"0000", 50}}), "3d", 120);
  EvaluatedData counted;  // a cdkf eval --json baseline: counts, no names
  counted.protocol = "3d";
  counted.sequences = 1;
  EXPECT_TRUE(DataDifferences(a, counted).empty());
  EXPECT_TRUE(EvaluatedData().AllUnknown());
  EXPECT_FALSE(a.AllUnknown());
  // A document stored before per-sequence counts: the sequences' boxes are unknown.
  json old = Document({{"0000", 50}});
  old["per_sequence"]["0000"]["3d"].erase("tp");
  EXPECT_TRUE(DataDifferences(a, EvaluatedOfStored(old, "3d", 120)).empty());
  EXPECT_EQ(EvaluatedOfStored(json::object(), "3d", -1).ToJson(), (json{{"protocol", "3d"},
                                                                        {"iou", nullptr},
                                                                        {"sequences", nullptr},
                                                                        {"frames", nullptr},
                                                                        {"class", "car"}}));
}

}  // namespace
}  // namespace cdkf::dataset
