// The submission of the committed sample (data/sample, two agents, with labels) that the tests
// against a real cdkf-server send: `cdkf submit --json` options in the given partition, or its
// frames as they go on the wire.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "cdkf/dataset/kitti_io.h"
#include "cdkf/protocol/wire_frames.h"
#include "commands.h"
#include "rpc.h"

namespace cdkf::testing {

// The arguments of `cdkf submit` of the committed sample to `partition` (the two agents'
// detections, the labels, the seqmap), then `options` (batches, window, timeout, name...), as a
// test runs the cdkf binary with them.
inline std::vector<std::string> SampleSubmitArgv(const std::string& partition,
                                                 const std::vector<std::string>& options) {
  const std::string s = CDKF_SAMPLE_DIR;
  std::vector<std::string> a = {"submit",
                                "--partition",
                                partition,
                                "--det",
                                "ego=" + s + "/detection/ego",
                                "--det",
                                "1=" + s + "/detection/1",
                                "--labels",
                                s + "/label",
                                "--seqmap",
                                s + "/seqmap.txt"};
  a.insert(a.end(), options.begin(), options.end());
  return a;
}

inline client::ServiceArgs SampleSubmission(const std::string& partition, const std::string& name,
                                            const std::string& preset, int batch_frames) {
  const std::string sample = CDKF_SAMPLE_DIR;
  client::ServiceArgs a;
  a.partition = partition;
  a.timeout_ms = 8000;
  a.json = true;
  a.det = {"ego=" + sample + "/detection/ego", "1=" + sample + "/detection/1"};
  a.labels = sample + "/label";
  a.seqmap = sample + "/seqmap.txt";
  a.preset = preset;
  a.name = name;
  a.batch_frames = batch_frames;
  return a;
}

// A client Session in DDS partition `partition` (a server's answer within `timeout_ms`, one
// retry); null after a test failure when it cannot be made.
inline std::unique_ptr<client::Session> TestSession(const std::string& partition,
                                                    int timeout_ms = 10000) {
  transport::DdsConfig dds;
  dds.partition = partition;
  auto s = client::Session::Create(dds, std::chrono::milliseconds(timeout_ms), 1);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return s.ok() ? std::move(*s) : nullptr;
}

// The sample's 120 frames (agents ego and 1, with ground truth), as cdkf submit sends them.
inline std::vector<transport::Frame> SampleWireFrames() {
  const std::string sample = CDKF_SAMPLE_DIR;
  auto seqmap = dataset::ReadSeqmap(sample + "/seqmap.txt");
  EXPECT_TRUE(seqmap.ok()) << seqmap.status().ToString();
  if (!seqmap.ok()) return {};
  auto frames = protocol::BuildWireFrames(
      {{"ego", sample + "/detection/ego"}, {"1", sample + "/detection/1"}}, *seqmap,
      sample + "/label");
  EXPECT_TRUE(frames.ok()) << frames.status().ToString();
  return frames.ok() ? *frames : std::vector<transport::Frame>{};
}

// A run of the sample begun by `client` (preset ab3dmot, named `name`) and the sample's frames
// cut into its batches of 10 frames, none sent yet; run_id 0 after a test failure.
struct SampleRun {
  int64_t run_id = 0;
  std::vector<transport::FrameBatch> batches;
};
inline SampleRun BeginSampleRun(client::Session& client, const std::string& name) {
  protocol::BeginRunRequest begin;
  begin.name = name;
  begin.preset = "ab3dmot";
  Result<protocol::BeginRunReply> run = client.Ask(begin);
  EXPECT_TRUE(run.ok()) << run.status().ToString();
  if (!run.ok()) return {};
  return {run->run_id, protocol::CutIntoBatches(SampleWireFrames(), 10, 0, run->run_id)};
}

}  // namespace cdkf::testing
