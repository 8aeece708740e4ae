// A compact binary encoding of a batch's input frames. TrackingService stores it with every
// committed batch (RunStore::CommitBatch's `input`), so that a run cut short by a crash or a
// failed commit can rebuild its tracker state exactly by replaying the frames it acknowledged
// (TrackingService::ResumeRun).
//
// Format, version 1, all integers and doubles little-endian, doubles as their IEEE-754 bit
// patterns (so a decoded frame is bit-for-bit the encoded one):
//   "CDKF" u8:version u32:frames { frame }*
//   frame  = str:sequence i32:frame f64:timestamp u32:agents { agent }* u8:has_ground_truth
//            u32:gt { gt }*
//   agent  = f64:tx f64:tz f64:yaw u32:detections { det }*
//   det    = box f64:score i32:type f64:alpha f64:x1 f64:y1 f64:x2 f64:y2
//   gt     = i32:frame i32:track_id str:type i32:truncation i32:occlusion f64:alpha
//            f64:x1 f64:y1 f64:x2 f64:y2 box f64:score
//   box    = f64:x f64:y f64:z f64:l f64:w f64:h f64:yaw
//   str    = u32:length bytes
// Values are not validated here (the service validates before it encodes).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "cdkf/server/frames.h"
#include "cdkf/status.h"

namespace cdkf::server {

std::string EncodeFrames(const std::vector<FrameInput>& frames);

// Corruption naming the byte offset and what was being read when the bytes are truncated,
// carry trailing bytes, have another magic or version, or announce more elements than the
// remaining bytes can hold.
Result<std::vector<FrameInput>> DecodeFrames(std::string_view bytes);

}  // namespace cdkf::server
