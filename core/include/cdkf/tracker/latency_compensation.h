// LatencyCompensator: brings a late agent's boxes to the ego's current time (issue 35).
//
// A V2V link delivers the other vehicle's boxes 100-300 ms after their capture, still where the
// objects were then (in the ego frame of the capture time, as the message carries them). Fused as
// if they were now, they lag every moving object by its relative speed times the delay, and a
// cross-agent match or a track update with them pulls the object back.
//
// The compensator follows each late agent's own stream of boxes: per agent, the boxes of each
// new capture are matched (Hungarian on the ground-plane distance, gated) to the agent's source
// tracks, each source track fits a velocity to its last `window` positions (least squares over
// their capture times), and every box is moved forward on the ground plane (x, z) by its source
// track's velocity times the box's age, its expected error (when it has one) grown by
// `sigma_growth` per second of age (in quadrature, x y z).
// In V2V4Real's moving ego frame the fitted velocity is relative to the ego, so this also covers
// the ego's own motion between capture and now. The velocity comes from the late agent's own
// boxes, so an object that only the late agent sees is brought forward as well as one the ego
// also tracks. A box whose source track has no velocity yet (its first capture) is kept where it
// was captured, with its error grown. A capture delivered again (no newer one arrived) keeps its
// matching and is moved by its grown age; a capture older than one already seen (out of order)
// is not matched and moves by the velocity of its nearest source track.
//
// With `track_motion`, a late box is first matched to the tracker's own tracks (given to
// BeginFrame: where each was after the last frame and its velocity), each track taken back to
// the box's capture time along its velocity (Hungarian on the ground-plane distance, gated by
// `track_gate`); a matched box moves with its track's velocity, which the tracker has filtered
// from every agent's boxes, and only an unmatched one with its source track's.
//
// With every age 0 the boxes are not changed at all (the synchronous results bit for bit).
//
// Contract: BeginFrame once per frame, frames in order (the frame's time advances by
// frame_period), then Compensate for each agent's boxes of that frame. Not thread-safe.
#pragma once

#include <Eigen/Core>
#include <deque>
#include <limits>
#include <map>
#include <vector>

#include "cdkf/assoc/hungarian.h"
#include "cdkf/tracker/ab3dmot.h"

namespace cdkf::tracker {

struct LatencyParams {
  bool compensation = false;  // bring late boxes to the frame's time (off: fuse them as they are)
  double frame_period = 0.1;  // [s] time between two frames (V2V4Real: 10 Hz)
  int window = 5;             // [captures] positions of a source track in its velocity fit
  double gate = 2.0;          // [m] a box matches a source track within this of its prediction
  double birth_gate = 4.0;    // [m] the same for a source track without a velocity yet
  double forget_after = 0.5;  // [s] a source track not matched for this long is dropped
  double max_speed = 50.0;    // [m/s] a fitted relative speed above this is not used
  double sigma_growth = 0.5;  // [m/s] added to the x, y, z error sigma per second of age
  double max_age = 1.0;       // [s] boxes older than this are not used at all (0: no limit)
  bool track_motion = false;  // move a box matched to a tracker's track with that track's velocity
  double track_gate = 1.0;    // [m] a box matches a track within this of the track at its capture
};

class LatencyCompensator {
 public:
  explicit LatencyCompensator(const LatencyParams& params);

  // Starts the next frame (the first is at time 0). tracks: the tracker's tracks after the last
  // frame (used with track_motion; empty: none yet).
  void BeginFrame(const std::vector<TrackKinematics>& tracks = {});
  // Moves one agent's boxes of this frame, captured `age` seconds before the frame's time, to the
  // frame's time, in place (see the top of this file). boxes: that agent's boxes, in the ego
  // frame of their capture, in the order the agent sent them. age <= 0 changes nothing.
  void Compensate(int agent, double age, const std::vector<Detection*>& boxes);

  // The number of source tracks kept for an agent (for tests).
  int num_source_tracks(int agent) const;

 private:
  struct Sample {
    double time;  // [s] capture time
    Eigen::Vector3d position;
  };
  struct SourceTrack {
    std::deque<Sample> samples;  // oldest first, at most window
    Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
    bool has_velocity = false;
  };
  struct AgentState {
    // [s] the newest capture matched so far (-inf before the first)
    double last_capture = -std::numeric_limits<double>::infinity();
    std::vector<SourceTrack> tracks;
    std::vector<int> track_of_box;  // the last capture's boxes: their source track or -1
  };

  // Matches a new capture's boxes to the agent's tracks, updates them and births the rest.
  void Associate(double capture, const std::vector<Detection*>& boxes, AgentState* agent);
  // The track nearest to p (ground plane), or -1.
  int Nearest(const AgentState& agent, const Eigen::Vector3d& p) const;
  void Fit(SourceTrack* track) const;
  // Matches boxes captured at `capture` to the tracker's tracks: into track_of_box_ (-1: none).
  void MatchTracks(double capture, const std::vector<Detection*>& boxes);

  LatencyParams params_;
  double now_ = 0;
  int frames_ = 0;
  std::map<int, AgentState> agents_;
  std::vector<TrackKinematics> tracks_;  // the tracker's tracks after the last frame
  std::vector<int> track_of_box_;        // scratch of MatchTracks
  Eigen::MatrixXd cost_;                 // scratch
};

}  // namespace cdkf::tracker
