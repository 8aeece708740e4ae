// cdkf track applies the server's per-frame limit and warns about empty inputs (issue 18).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "commands.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

TEST(TrackLimitsTest, AFrameOverTheLimitIsRefusedAndAnEmptySequenceWarns) {
  testing::TempDir tmp;
  const std::string det = tmp.File("det");
  std::filesystem::create_directories(det);
  {
    std::ofstream seqmap(tmp.File("seqmap.txt"));
    seqmap << "0000 empty 0 4\n0001 empty 0 1\n";
    std::ofstream dets(det + "/0001.txt");
    for (int i = 0; i < 5; ++i) {
      dets << "0,2,0,0,0,0,0.9,1.5,1.6,3.9," << (3.0 * i) << ",-1,10,0,0\n";
    }
  }
  TrackArgs a;
  a.det = {"ego=" + det};
  a.seqmap = tmp.File("seqmap.txt");
  a.out = tmp.File("out");
  a.max_boxes = 4;
  std::ostringstream out, err;
  EXPECT_EQ(RunTrack(a, out, err), 2);
  EXPECT_NE(err.str().find("sequence 0001 frame 0: 5 detections, the limit is 4 (--max-boxes)"),
            std::string::npos)
      << err.str();
  EXPECT_NE(err.str().find("warning: sequence 0000 has no detections"), std::string::npos)
      << err.str();
  a.max_boxes = 1000;
  std::ostringstream out2, err2;
  EXPECT_EQ(RunTrack(a, out2, err2), 0) << err2.str();
}

// cdkf submit warns about the same empty input before it looks for a server.
TEST(TrackLimitsTest, SubmitWarnsAboutASequenceWithoutDetections) {
  testing::TempDir tmp;
  const std::string det = tmp.File("det");
  std::filesystem::create_directories(det);
  std::ofstream(tmp.File("seqmap.txt")) << "0000 empty 0 4\n";
  ServiceArgs a;
  a.det = {"ego=" + det};
  a.seqmap = tmp.File("seqmap.txt");
  a.name = "empty";
  a.partition = "cdkf-nobody-" + std::to_string(::getpid());
  a.timeout_ms = 200;
  std::ostringstream out, err;
  EXPECT_EQ(RunSubmit(a, out, err), 3) << err.str();  // no server on that partition
  EXPECT_NE(err.str().find("warning: sequence 0000 has no detections"), std::string::npos)
      << err.str();
}

}  // namespace
}  // namespace cdkf::client
