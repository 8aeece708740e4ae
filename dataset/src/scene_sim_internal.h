// The scene generator's parts (scene_sim.h): the road layouts cars drive on
// (scene_layout.cpp), the traffic that moves them (scene_traffic.cpp) and what the agents' sensors
// observe of it (scene_observe.cpp), tied together by Simulation (scene_sim.cpp runs it).
// Internal to dataset/.
#pragma once

#include <algorithm>
#include <string>
#include <vector>

#include "cdkf/dataset/det_math.h"
#include "cdkf/dataset/rng.h"
#include "cdkf/dataset/scene_sim.h"

namespace cdkf::dataset::internal {

inline constexpr double kDt = 0.1;         // [s] 10 Hz
inline constexpr double kLaneWidth = 3.5;  // [m]
inline constexpr double kOverlapMargin =
    0.2;  // [m] footprints are inflated by this for the overlap check

// ---- paths: lines and arcs ------------------------------------------------------------------

struct PathPose {
  double x = 0, y = 0, heading = 0, curvature = 0;
};

struct Segment {
  double x0 = 0, y0 = 0, h0 = 0;  // start pose
  double s0 = 0;                  // arc length at the start
  double length = 0;
  double k = 0;  // curvature [1/m], > 0 turns left
};

class Path {
 public:
  Path(double x, double y, double heading) : end_{x, y, heading, 0} {}

  void Add(double length, double k) {
    Segment seg{end_.x, end_.y, end_.heading, length_, length, k};
    segments_.push_back(seg);
    length_ += length;
    end_ = Eval(seg, length);
  }

  double length() const { return length_; }

  PathPose At(double s) const {
    s = std::clamp(s, 0.0, length_);
    for (const Segment& seg : segments_) {
      if (s <= seg.s0 + seg.length || &seg == &segments_.back()) return Eval(seg, s - seg.s0);
    }
    return end_;
  }

  Path Reversed() const {
    const PathPose e = end_;
    Path r(e.x, e.y, e.heading + kDetPi);
    for (auto it = segments_.rbegin(); it != segments_.rend(); ++it) r.Add(it->length, -it->k);
    return r;
  }

  // The same path rotated about the origin by `angle`.
  Path Rotated(double angle) const {
    double s, c;
    DetSinCos(angle, &s, &c);
    const Segment& first = segments_.front();
    Path r(c * first.x0 - s * first.y0, s * first.x0 + c * first.y0, first.h0 + angle);
    for (const Segment& seg : segments_) r.Add(seg.length, seg.k);
    return r;
  }

 private:
  static PathPose Eval(const Segment& seg, double u) {
    double s0, c0;
    DetSinCos(seg.h0, &s0, &c0);
    if (seg.k == 0.0) return {seg.x0 + u * c0, seg.y0 + u * s0, seg.h0, 0.0};
    const double h = seg.h0 + seg.k * u;
    double s1, c1;
    DetSinCos(h, &s1, &c1);
    return {seg.x0 + (s1 - s0) / seg.k, seg.y0 - (c1 - c0) / seg.k, h, seg.k};
  }

  std::vector<Segment> segments_;
  double length_ = 0;
  PathPose end_;
};

// A route cars drive along: a path, its driving lanes (lateral offsets, right of the path is
// negative), the kerb offset for parked cars, and for intersections the box entry.
struct Route {
  Path path;
  std::vector<double> lanes;
  double kerb = 0;
  bool parking = false;
  bool lane_changes = false;
  int approach = -1;      // intersection approach (0..3), -1 elsewhere
  double box_entry = -1;  // [m] arc length where the intersection box starts
  double box_exit = -1;
};

// A static footprint that hides what is behind it (a piece of building wall), world frame.
struct Occluder {
  double x = 0, y = 0, l = 0, w = 0;  // axis-aligned [m]
};

struct Layout {
  std::string name;
  std::vector<Route> routes;
  std::vector<Occluder> occluders;
};

// The layout of sequence `index`: a straight road, a curve or an intersection, by index % 3.
Layout MakeLayout(int index);

// ---- cars -----------------------------------------------------------------------------------

enum class Phase { kCruise, kBraking, kWaiting };

struct Car {
  SimCar truth;
  int route = 0;
  double s = 0;  // arc length along the route's path
  double d = 0;  // lateral offset
  // Lane change in progress: from offset d_from to d_to over the arc length [change_s0,
  // change_s0 + change_len] (by distance, so a slow car does not slide sideways); change_t < 0
  // when none.
  double d_from = 0, d_to = 0, change_t = -1, change_s0 = 0, change_len = 0;
  double v_des = 0;
  Phase phase = Phase::kCruise;
  double plan_a = 0, plan_left = 0;  // planned acceleration and its remaining time
  bool stop_at_box = false;
  bool passed_box = false;
  bool active = true;  // false while a car that left waits for a free spot to come back
};

// A car's size: a passenger car (85 %) or a larger vehicle.
void DrawSize(Rng& rng, SimCar* car);

// What one agent's sensor sees of every object that can hide another, cars first (index k < n
// is the k-th car on the scene), then the walls: the centre in the sensor frame, its range and
// bearing, and the angular extent [lo, hi] about that bearing; `usable` when the object lies in
// front of the sensor, near enough to matter.
struct Sightings {
  std::vector<double> cx, cy, dist, phi, lo, hi;
  std::vector<char> usable;
};

class Simulation {
 public:
  Simulation(const SimOptions& opt, int index)
      : opt_(opt),
        p_(opt.profile),
        rng_(Rng::Stream(opt.seed, static_cast<uint64_t>(index))),
        layout_(MakeLayout(index)) {}

  SimSequence Run(int index);

 private:
  void PlaceCars();
  bool Clear(const SimCar& candidate, int skip) const;
  void SetPose(Car& c) const;
  void NewPlan(Car& c);
  double GapAcceleration(const Car& c, int self) const;
  bool BoxFree(const Car& c, int self) const;
  void Respawn(Car& c);

  // One time step of the traffic (scene_traffic.cpp): every moving car plans, accelerates,
  // moves and changes lanes; a step that would make two footprints overlap is undone; cars that
  // left come back elsewhere.
  void Step();
  void UpdatePlan(Car& c);
  void Advance(Car& c, int self);
  void ChangeLane(Car& c, size_t self);
  void UndoOverlaps(const std::vector<Car>& before, std::vector<char>* moved);
  void RespawnLeavers();

  // What the agents observe of the scene now (scene_observe.cpp): their poses, each car's
  // visibility and LiDAR points per agent, each agent's detections, and the labels.
  SimFrame Observe();
  std::vector<Rigid2> AgentPoses(const std::vector<const Car*>& obs, SimFrame* frame);
  void Sight(const std::vector<const Car*>& obs, const Rigid2& world_T_agent, Sightings* out) const;
  void Occlusion(const std::vector<const Car*>& obs, const Sightings& sight, int agent,
                 SimFrame* frame) const;
  void Detect(const std::vector<const Car*>& obs, const Sightings& sight,
              const Rigid2& world_T_agent, int agent, SimFrame* frame);
  void AddFalsePositives(std::vector<SimDetection>* local);
  void Label(const std::vector<const Car*>& obs, const std::vector<Rigid2>& world_T_agent,
             SimFrame* frame) const;

  const SimOptions& opt_;
  const SimProfile& p_;
  Rng rng_;
  Layout layout_;
  std::vector<Car> cars_;
  int next_id_ = 1;
  int reverts_ = 0;
  std::vector<Rigid2> pose_error_;  // per agent, AR(1) state
};

}  // namespace cdkf::dataset::internal
