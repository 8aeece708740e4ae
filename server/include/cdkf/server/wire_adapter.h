// The transport edge of the service: a DDS FrameBatch (transport/dds.h) into ValidFrames, checked
// once here (frames.h), and the planar pose of an agent.
#pragma once

#include <array>

#include "cdkf/server/frames.h"
#include "cdkf/status.h"
#include "cdkf/transport/dds.h"

namespace cdkf::server {

// The batch's frames as ValidFrames: transport::ValidateFrameBatch (sequence names, frame
// indices, finite values, valid boxes, ground truth only with has_ground_truth), then every frame
// has an agent, every pose is rigid about the vertical axis (ValidatePoses) and every score is in
// [0, 1]; InvalidArgument naming the first bad field. Ground-truth class names are lowercased
// ("" -> "car").
Result<ValidFrames> FramesFromWire(const transport::FrameBatch& batch);

// The planar ego_T_agent of a row-major 4x4 in sensor axes (identity -> identity).
tracker::PlanarTransform ToPlanar(const std::array<double, 16>& m);
// InvalidArgument naming the agent when an ego_T_agent is not a rigid transform about the
// vertical axis (rotation part orthonormal with determinant 1 and no roll or pitch, last row
// 0 0 0 1, within 1e-6).
Status ValidatePoses(const transport::FrameBatch& batch);

}  // namespace cdkf::server
