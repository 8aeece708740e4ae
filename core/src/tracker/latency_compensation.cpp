#include "cdkf/tracker/latency_compensation.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cdkf::tracker {
namespace {

// Where a source track's object was at time t (its last position moved by its velocity).
Eigen::Vector3d PositionAt(const Eigen::Vector3d& last, double last_time,
                           const Eigen::Vector3d& velocity, double t) {
  return last + velocity * (t - last_time);
}

double GroundDistance(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::hypot(a.x() - b.x(), a.z() - b.z());
}

Eigen::Vector3d Centre(const Detection& d) { return {d.box.x, d.box.y, d.box.z}; }

}  // namespace

LatencyCompensator::LatencyCompensator(const LatencyParams& params) : params_(params) {}

void LatencyCompensator::BeginFrame(const std::vector<TrackKinematics>& tracks) {
  now_ = frames_ * params_.frame_period;
  ++frames_;
  if (params_.track_motion) tracks_.assign(tracks.begin(), tracks.end());
}

void LatencyCompensator::MatchTracks(double capture, const std::vector<Detection*>& boxes) {
  const size_t n = boxes.size(), m = tracks_.size();
  track_of_box_.assign(n, -1);
  if (n == 0 || m == 0) return;
  // The tracks are where they were at the last frame's time; in frames from there to the capture:
  const double frames = (capture - (now_ - params_.frame_period)) / params_.frame_period;
  const double refused = 1.0 + 2.0 * params_.track_gate;
  cost_.resize(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(m));
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = Centre(*boxes[i]);
    for (size_t k = 0; k < m; ++k) {
      const TrackKinematics& t = tracks_[k];
      const double d = t.has_velocity ? GroundDistance(p, t.position + t.velocity * frames)
                                      : std::numeric_limits<double>::infinity();
      cost_(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k)) =
          d <= params_.track_gate ? d : refused;
    }
  }
  for (const Assignment& a : LinearSumAssignment(cost_)) {
    if (cost_(a.row, a.col) < refused) track_of_box_[a.row] = a.col;
  }
}

int LatencyCompensator::num_source_tracks(int agent) const {
  auto it = agents_.find(agent);
  return it == agents_.end() ? 0 : static_cast<int>(it->second.tracks.size());
}

void LatencyCompensator::Fit(SourceTrack* track) const {
  const std::deque<Sample>& s = track->samples;
  track->has_velocity = false;
  if (s.size() < 2) return;
  double mean_t = 0;
  Eigen::Vector3d mean_p = Eigen::Vector3d::Zero();
  for (const Sample& x : s) {
    mean_t += x.time;
    mean_p += x.position;
  }
  mean_t /= static_cast<double>(s.size());
  mean_p /= static_cast<double>(s.size());
  double stt = 0;
  Eigen::Vector3d stp = Eigen::Vector3d::Zero();
  for (const Sample& x : s) {
    stt += (x.time - mean_t) * (x.time - mean_t);
    stp += (x.time - mean_t) * (x.position - mean_p);
  }
  if (stt <= 0) return;
  const Eigen::Vector3d v = stp / stt;
  if (std::hypot(v.x(), v.z()) > params_.max_speed) return;
  track->velocity = v;
  track->has_velocity = true;
}

int LatencyCompensator::Nearest(const AgentState& agent, const Eigen::Vector3d& p) const {
  int best = -1;
  double best_d = params_.gate;
  for (size_t k = 0; k < agent.tracks.size(); ++k) {
    const SourceTrack& t = agent.tracks[k];
    if (!t.has_velocity) continue;
    const double d = GroundDistance(p, t.samples.back().position);
    if (d <= best_d) {
      best_d = d;
      best = static_cast<int>(k);
    }
  }
  return best;
}

void LatencyCompensator::Associate(double capture, const std::vector<Detection*>& boxes,
                                   AgentState* agent) {
  // Forget the tracks not matched for too long.
  std::vector<SourceTrack>& tracks = agent->tracks;
  std::erase_if(tracks, [&](const SourceTrack& t) {
    return capture - t.samples.back().time > params_.forget_after;
  });

  const size_t n = boxes.size(), m = tracks.size();
  agent->track_of_box.assign(n, -1);
  if (n > 0 && m > 0) {
    // Gated pairs cost their distance; the rest a cost above every gate, refused afterwards.
    const double refused = 1.0 + 2.0 * std::max(params_.gate, params_.birth_gate);
    cost_.resize(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(m));
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d p = Centre(*boxes[i]);
      for (size_t k = 0; k < m; ++k) {
        const SourceTrack& t = tracks[k];
        const Sample& last = t.samples.back();
        const Eigen::Vector3d at =
            PositionAt(last.position, last.time,
                       t.has_velocity ? t.velocity : Eigen::Vector3d::Zero(), capture);
        const double d = GroundDistance(p, at);
        const double gate = t.has_velocity ? params_.gate : params_.birth_gate;
        cost_(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k)) = d <= gate ? d : refused;
      }
    }
    for (const Assignment& a : LinearSumAssignment(cost_)) {
      if (cost_(a.row, a.col) >= refused) continue;
      agent->track_of_box[a.row] = a.col;
    }
  }
  // Update the matched tracks, birth the rest.
  for (size_t i = 0; i < n; ++i) {
    int k = agent->track_of_box[i];
    if (k < 0) {
      tracks.emplace_back();
      k = static_cast<int>(tracks.size()) - 1;
      agent->track_of_box[i] = k;
    }
    SourceTrack& t = tracks[k];
    t.samples.push_back({capture, Centre(*boxes[i])});
    while (static_cast<int>(t.samples.size()) > std::max(params_.window, 2)) t.samples.pop_front();
    Fit(&t);
  }
}

void LatencyCompensator::Compensate(int agent, double age, const std::vector<Detection*>& boxes) {
  if (age <= 0) return;  // in time: nothing to do, nothing to remember
  AgentState& state = agents_[agent];
  const double capture = now_ - age;
  constexpr double kSameTime = 1e-6;  // [s]
  const bool repeated = std::abs(capture - state.last_capture) <= kSameTime &&
                        state.track_of_box.size() == boxes.size();
  const bool newer = capture > state.last_capture + kSameTime;
  if (newer) {
    Associate(capture, boxes, &state);
    state.last_capture = capture;
  }
  if (params_.track_motion) MatchTracks(capture, boxes);
  const double growth = params_.sigma_growth * age;
  for (size_t i = 0; i < boxes.size(); ++i) {
    Detection& d = *boxes[i];
    int k = -1;
    if (newer || repeated) {
      k = state.track_of_box[i];
    } else {
      k = Nearest(state, Centre(d));  // out of order: the nearest track's motion
    }
    const int tracked = params_.track_motion ? track_of_box_[i] : -1;
    if (tracked >= 0) {
      const Eigen::Vector3d shift = tracks_[tracked].velocity * (age / params_.frame_period);
      d.box.x += shift.x();
      d.box.z += shift.z();
    } else if (k >= 0 && state.tracks[k].has_velocity) {
      const Eigen::Vector3d shift = state.tracks[k].velocity * age;
      d.box.x += shift.x();  // on the ground plane: a fitted vertical speed is noise
      d.box.z += shift.z();
    }
    if (growth > 0 && (d.sigma.array() != 0).any()) {
      for (int c : {kErrX, kErrY, kErrZ}) d.sigma[c] = std::hypot(d.sigma[c], growth);
    }
  }
}

}  // namespace cdkf::tracker
