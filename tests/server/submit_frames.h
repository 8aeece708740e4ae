// In-process frames into a TrackingService, for the tests: validated first (ValidateFrames, the
// in-process edge of frames.h), as the service takes only ValidFrames; a validation error is
// returned as the service would have refused the batch.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "cdkf/server/frames.h"
#include "cdkf/server/tracking_service.h"

namespace cdkf::server {

inline Result<BatchAck> SubmitFrames(TrackingService& svc, int64_t run, int64_t batch,
                                     std::vector<FrameInput> frames,
                                     const Caller& caller = Caller::Local()) {
  CDKF_ASSIGN_OR_RETURN(const ValidFrames valid, ValidateFrames(std::move(frames)));
  return svc.SubmitBatch(run, batch, valid, caller);
}

inline Result<TrackedBatch> TrackFrames(TrackingService& svc, int64_t run, int64_t batch,
                                        std::vector<FrameInput> frames,
                                        const Caller& caller = Caller::Local()) {
  CDKF_ASSIGN_OR_RETURN(const ValidFrames valid, ValidateFrames(std::move(frames)));
  return svc.TrackBatch(run, batch, valid, caller);
}

}  // namespace cdkf::server
