// The payload of cdkf_service_bench: the batches `cdkf submit` sends for a data set (built by
// protocol::BuildWireFrames, as the client builds them), and the same frames as the server's
// tracker and store see them, for the limits measured in process. Read once; read-only after.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "cdkf/dataset/kitti_io.h"
#include "cdkf/server/tracking_service.h"
#include "cdkf/tracker/cdkf_pipeline.h"
#include "cdkf/transport/dds.h"

namespace cdkf::bench {

struct Payload {
  std::string dir;
  std::vector<std::string> agent_names;  // ego first
  std::vector<dataset::SeqmapEntry> seqmap;
  std::vector<tracker::AgentFrames> agents;    // per sequence [agent][frame]: tracking alone
  std::vector<transport::FrameBatch> batches;  // one pass, numbered 0.. (run_id set per run)
  std::vector<server::ValidFrames> inputs;     // per batch, as the server converts it
  std::vector<storage::EncodedInput> encoded;  // per batch: EncodeInput, as the server stores
  int64_t frames = 0;
  int64_t detections = 0;
  int64_t gt_boxes = 0;
};

// The frames `cdkf submit --det ego=DIR/detection/ego --det 1=... --labels DIR/label` builds
// (every folder of DIR/detection, ego first, the others by name; labels when DIR/label exists),
// cut into batches of `batch_frames`. Exits with a message naming the file on bad input.
Payload LoadPayload(const std::string& dir, int batch_frames);

}  // namespace cdkf::bench
