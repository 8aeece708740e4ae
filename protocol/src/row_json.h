// Stored rows in reply bodies (messages.cpp): a run, a track and a stored input frame as JSON
// and back. A decoding error is a Corruption naming `what` and the field.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "cdkf/status.h"
#include "cdkf/storage/run_input.h"
#include "cdkf/storage/run_store.h"

namespace cdkf::protocol {

// A run without its configuration, with its stored agents record (an array whatever the
// store holds: "[]" before it recorded them).
nlohmann::json RunToJson(const storage::RunRow& r);
Status RunFromJson(const nlohmann::json& j, const std::string& what, storage::RunRow* r);

nlohmann::json TrackToJson(const storage::TrackRow& t);
Status TrackFromJson(const nlohmann::json& j, const std::string& what, storage::TrackRow* t);

// A stored frame in an inputs reply: {"frame", "timestamp", "agents": [{"pose": [tx, tz, yaw],
// "boxes": [[x, y, z, l, w, h, yaw, score, type, alpha, x1, y1, x2, y2]]}], "ground_truth":
// null or [[id, type, truncation, occlusion, alpha, x1, y1, x2, y2, x, y, z, l, w, h, yaw,
// score]]}. Reals are written with their shortest round-trip form. The frame's sequence is not
// on the wire: the decoder sets `sequence`.
nlohmann::json FrameInputToJson(const storage::FrameInput& f);
Status FrameInputFromJson(const nlohmann::json& j, const std::string& what,
                          const std::string& sequence, storage::FrameInput* f);

}  // namespace cdkf::protocol
