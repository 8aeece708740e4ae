#include "cdkf/dataset/scene_sim.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <utility>

#include "cdkf/dataset/det_math.h"
#include "cdkf/dataset/rng.h"
#include "cdkf/geometry/iou.h"

namespace cdkf::dataset {

namespace {

constexpr double kDt = 0.1;             // [s] 10 Hz
constexpr double kLaneWidth = 3.5;      // [m]
constexpr double kOverlapMargin = 0.2;  // [m] footprints are inflated by this for the overlap check

// ---- paths: lines and arcs ------------------------------------------------------------------

struct PathPose {
  double x = 0, y = 0, heading = 0, curvature = 0;
};

struct Segment {
  double x0 = 0, y0 = 0, h0 = 0;  // start pose
  double s0 = 0;                  // arc length at the start
  double length = 0;
  double k = 0;                   // curvature [1/m], > 0 turns left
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
  int approach = -1;           // intersection approach (0..3), -1 elsewhere
  double box_entry = -1;       // [m] arc length where the intersection box starts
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

// The walls of a block [x0, x1] x [y0, y1] as `tile`-sized pieces along its perimeter (pieces
// are small so that ordering occluders by centre range stays right).
void AddBlock(double x0, double y0, double x1, double y1, double tile, Layout* layout) {
  for (double x = x0; x < x1 - 1e-9; x += tile) {
    const double l = std::min(tile, x1 - x);
    layout->occluders.push_back({x + l / 2, y0 + 0.5, l, 1.0});
    layout->occluders.push_back({x + l / 2, y1 - 0.5, l, 1.0});
  }
  for (double y = y0 + 1; y < y1 - 1 - 1e-9; y += tile) {
    const double w = std::min(tile, y1 - 1 - y);
    layout->occluders.push_back({x0 + 0.5, y + w / 2, 1.0, w});
    layout->occluders.push_back({x1 - 0.5, y + w / 2, 1.0, w});
  }
}

Layout MakeLayout(int index) {
  Layout layout;
  const double right_lanes[] = {-kLaneWidth / 2, -kLaneWidth * 1.5};
  switch (index % 3) {
    case 0: {  // a straight two-way road, two lanes each way
      layout.name = "straight";
      Path p(-600, 0, 0);
      p.Add(1200, 0);
      for (const Path& q : {p, p.Reversed()}) {
        layout.routes.push_back({q, {right_lanes[0], right_lanes[1]}, -kLaneWidth * 2 - 1.2, true,
                                 true, -1, -1, -1});
      }
      break;
    }
    case 1: {  // a road with a 90 degree curve of radius 100 m
      layout.name = "curve";
      Path p(-450, 0, 0);
      p.Add(450, 0);
      p.Add(100 * kDetPi / 2, 1.0 / 100);
      p.Add(450, 0);
      for (const Path& q : {p, p.Reversed()}) {
        layout.routes.push_back({q, {right_lanes[0], right_lanes[1]}, -kLaneWidth * 2 - 1.2, true,
                                 true, -1, -1, -1});
      }
      break;
    }
    default: {  // a four-way intersection of two single-lane two-way roads
      layout.name = "intersection";
      constexpr double kArm = 600, kBox = 7.0, kLane = kLaneWidth / 2;
      for (int approach = 0; approach < 4; ++approach) {
        // Built for the eastbound approach (y = -kLane), then rotated.
        Path straight(-kArm, -kLane, 0);
        straight.Add(2 * kArm, 0);
        Path right(-kArm, -kLane, 0);
        right.Add(kArm - kBox, 0);
        right.Add(5.25 * kDetPi / 2, -1.0 / 5.25);
        right.Add(kArm - kBox, 0);
        Path left(-kArm, -kLane, 0);
        left.Add(kArm - kBox, 0);
        left.Add(8.75 * kDetPi / 2, 1.0 / 8.75);
        left.Add(kArm - kBox, 0);
        const double angle = approach * kDetPi / 2;
        layout.routes.push_back({straight.Rotated(angle), {0.0}, -kLaneWidth - 0.4, true, false,
                                 approach, kArm - kBox, kArm + kBox});
        layout.routes.push_back({right.Rotated(angle), {0.0}, 0, false, false, approach,
                                 kArm - kBox, kArm - kBox + 5.25 * kDetPi / 2});
        layout.routes.push_back({left.Rotated(angle), {0.0}, 0, false, false, approach,
                                 kArm - kBox, kArm - kBox + 8.75 * kDetPi / 2});
      }
      // Buildings on the four corners: the cross road is hidden until one is near the crossing.
      for (double sx : {-1.0, 1.0})
        for (double sy : {-1.0, 1.0}) {
          const double a0 = 12, a1 = 92;
          AddBlock(sx > 0 ? a0 : -a1, sy > 0 ? a0 : -a1, sx > 0 ? a1 : -a0, sy > 0 ? a1 : -a0, 6.0,
                   &layout);
        }
      break;
    }
  }
  return layout;
}

// ---- cars -----------------------------------------------------------------------------------

enum class Phase { kCruise, kBraking, kWaiting };

struct Car {
  SimCar truth;
  int route = 0;
  double s = 0;          // arc length along the route's path
  double d = 0;          // lateral offset
  // Lane change in progress: from offset d_from to d_to over the arc length [change_s0,
  // change_s0 + change_len] (by distance, so a slow car does not slide sideways); change_t < 0
  // when none.
  double d_from = 0, d_to = 0, change_t = -1, change_s0 = 0, change_len = 0;
  double v_des = 0;
  Phase phase = Phase::kCruise;
  double plan_a = 0, plan_left = 0;  // planned acceleration and its remaining time
  bool stop_at_box = false;
  bool passed_box = false;
  bool active = true;    // false while a car that left waits for a free spot to come back
};

void DrawSize(Rng& rng, SimCar* car) {
  if (rng.Bernoulli(0.85)) {  // passenger cars
    car->l = std::clamp(rng.Normal(4.6, 0.35), 3.6, 5.4);
    car->w = std::clamp(rng.Normal(2.0, 0.1), 1.7, 2.3);
    car->h = std::clamp(rng.Normal(1.62, 0.15), 1.3, 2.0);
  } else {  // SUVs, vans, trucks
    car->l = std::clamp(rng.Normal(6.5, 1.5), 5.0, 12.0);
    car->w = std::clamp(rng.Normal(2.3, 0.2), 1.9, 2.6);
    car->h = std::clamp(rng.Normal(2.5, 0.5), 1.8, 3.8);
  }
}

Box3D WorldFootprint(const SimCar& c, double margin) {
  // Box3D's footprint lies in its (x, z) plane and turns by -yaw there (AB3DMOT's roty), so a
  // world (x, y, yaw) footprint is Box3D{x, ., y, ..., -yaw}.
  return Box3D{c.x, 0.0, c.y, c.l + 2 * margin, c.w + 2 * margin, 1.0, -c.yaw};
}

bool Overlap(const SimCar& a, const SimCar& b) {
  const double dx = a.x - b.x, dy = a.y - b.y;
  const double reach = 0.5 * (a.l + b.l) + 2 * kOverlapMargin;
  if (dx * dx + dy * dy > reach * reach) return false;
  return FootprintIntersectionArea(WorldFootprint(a, kOverlapMargin),
                                   WorldFootprint(b, kOverlapMargin)) > 0.0;
}

double Smoothstep(double u) { return u * u * (3 - 2 * u); }
double SmoothstepSlope(double u) { return 6 * u * (1 - u); }

class Simulation {
 public:
  Simulation(const SimOptions& opt, int index)
      : opt_(opt), p_(opt.profile), rng_(Rng::Stream(opt.seed, static_cast<uint64_t>(index))),
        layout_(MakeLayout(index)) {}

  SimSequence Run(int index);

 private:
  void PlaceCars();
  bool Clear(const SimCar& candidate, int skip) const;
  void SetPose(Car& c) const;
  void NewPlan(Car& c);
  double GapAcceleration(const Car& c, int self) const;
  bool BoxFree(const Car& c, int self) const;
  void Step();
  void Respawn(Car& c);
  SimFrame Observe();

  const SimOptions& opt_;
  const SimProfile& p_;
  Rng rng_;
  Layout layout_;
  std::vector<Car> cars_;
  int next_id_ = 1;
  int reverts_ = 0;
  std::vector<Rigid2> pose_error_;  // per agent, AR(1) state
};

void Simulation::SetPose(Car& c) const {
  const Route& r = layout_.routes[c.route];
  const PathPose pp = r.path.At(c.s);
  double sh, ch;
  DetSinCos(pp.heading, &sh, &ch);
  c.truth.x = pp.x - c.d * sh;
  c.truth.y = pp.y + c.d * ch;
  double slope = 0;  // lateral drift of a lane change, d(d)/ds
  if (c.change_t >= 0) slope = (c.d_to - c.d_from) * SmoothstepSlope(c.change_t) / c.change_len;
  c.truth.yaw = DetWrapAngle(pp.heading + DetAtan2(slope, 1.0));
}

bool Simulation::Clear(const SimCar& candidate, int skip) const {
  for (size_t j = 0; j < cars_.size(); ++j) {
    if (static_cast<int>(j) == skip || !cars_[j].active) continue;
    const SimCar& o = cars_[j].truth;
    const double dx = o.x - candidate.x, dy = o.y - candidate.y;
    const double need = 0.5 * (o.l + candidate.l) + p_.min_gap + 6.0;
    if (dx * dx + dy * dy < need * need) return false;
  }
  return true;
}

void Simulation::NewPlan(Car& c) {
  if (c.truth.parked) return;
  if (rng_.Bernoulli(0.15)) {
    // The ego keeps to the faster half of the speed range (it drives through the scene).
    const double lo = c.truth.agent == 0 ? 0.5 * (p_.speed_min + p_.speed_max) : p_.speed_min;
    c.v_des = rng_.Uniform(lo, p_.speed_max);
  }
  if (c.truth.agent > 0 && !cars_.empty()) {
    // Keep the convoy together: match the ego's speed, faster when behind, slower when ahead.
    const Car& ego = cars_[0];
    double sh, ch;
    DetSinCos(ego.truth.yaw, &sh, &ch);
    const double ahead = (c.truth.x - ego.truth.x) * ch + (c.truth.y - ego.truth.y) * sh;
    const double correction = std::clamp(-ahead / p_.convoy_max_gap, -1.0, 1.0) * 3.0;
    c.v_des = std::clamp(ego.v_des + correction, 0.0, p_.speed_max);
  }
  const double v = c.truth.v;
  if (c.phase == Phase::kCruise && v > 2.0 && rng_.Bernoulli(p_.stop_probability)) {
    c.phase = Phase::kBraking;
    c.plan_a = -rng_.Uniform(1.5, p_.brake_comfort);
    c.plan_left = 1e9;  // until standstill
    return;
  }
  c.phase = Phase::kCruise;
  c.plan_left = rng_.Uniform(1.5, 5.0);
  if (v < c.v_des - 1.0) {
    c.plan_a = rng_.Uniform(0.4, p_.accel_max);
  } else if (v > c.v_des + 1.0) {
    c.plan_a = -rng_.Uniform(0.3, 2.0);
  } else {
    c.plan_a = rng_.Uniform(-0.4, 0.4);
  }
}

void Simulation::PlaceCars() {
  const int n_cars = rng_.UniformInt(p_.min_cars, p_.max_cars);
  const int agents = opt_.agents;
  // The ego starts early on a random route, so it has road ahead for the whole sequence.
  int attempts = 0;
  while (static_cast<int>(cars_.size()) < n_cars && attempts < 20000) {
    ++attempts;
    Car c;
    const int k = static_cast<int>(cars_.size());
    c.truth.id = next_id_;
    c.truth.agent = k < agents ? k : -1;
    DrawSize(rng_, &c.truth);
    if (c.truth.agent >= 0 && c.truth.l > 5.4) continue;  // connected vehicles are cars
    const bool parked = c.truth.agent < 0 && rng_.Bernoulli(p_.parked_fraction);
    // Connected vehicles drive together: the others start on the ego's route near it.
    c.route = c.truth.agent > 0 ? cars_[0].route
                                : static_cast<int>(rng_.UniformInt(layout_.routes.size()));
    const Route& r = layout_.routes[c.route];
    if (parked && !r.parking) continue;
    if (k == 0) {
      // Early on the road; at an intersection, early enough to cross it during the sequence.
      c.s = r.approach >= 0 ? r.box_entry - rng_.Uniform(40, 140) : rng_.Uniform(80, 160);
    } else {
      // Everything else near the ego: within the traffic radius along the road.
      const double ego_s = cars_[0].s;
      const Route& ego_route = layout_.routes[cars_[0].route];
      double s_center = ego_s;
      if (&r != &ego_route && r.path.length() == ego_route.path.length() && r.approach < 0) {
        s_center = r.path.length() - ego_s;  // the opposite direction of the same road
      }
      const double spread = c.truth.agent > 0 ? p_.convoy_max_gap : p_.traffic_radius;
      c.s = std::clamp(s_center + rng_.Uniform(-spread, spread), 0.0, r.path.length() - 30);
      if (c.truth.agent > 0 && std::abs(c.s - s_center) < 12) continue;
      if (r.approach >= 0 && c.s > r.box_entry - 25 && c.s < r.box_exit + 5 && parked) continue;
    }
    if (r.approach >= 0 && c.s > r.box_entry - 2 && c.s < r.box_exit) continue;  // not in the box
    if (parked) {
      c.truth.parked = true;
      c.d = r.kerb;
      c.truth.v = 0;
    } else {
      c.d = r.lanes[rng_.UniformInt(r.lanes.size())];
      c.v_des = rng_.Uniform(p_.speed_min, p_.speed_max);
      if (k == 0) c.v_des = rng_.Uniform(0.5 * (p_.speed_min + p_.speed_max), p_.speed_max);
      c.truth.v = c.v_des * rng_.Uniform(0.5, 1.0);
    }
    SetPose(c);
    if (!Clear(c.truth, -1)) continue;
    if (!parked) NewPlan(c);
    cars_.push_back(c);
    ++next_id_;
  }
}

// Acceleration allowed by the gap to whatever is ahead (intelligent driver model's interaction
// term), with virtual stopped leaders at the road's end and at a closed intersection box.
double Simulation::GapAcceleration(const Car& c, int self) const {
  const SimCar& me = c.truth;
  const Route& r = layout_.routes[c.route];
  double best = 1e18;  // smallest desired-gap ratio term
  auto consider = [&](double gap, double v_lead) {
    const double dv = me.v - v_lead;
    const double s_star = p_.min_gap +
                          std::max(0.0, me.v * p_.headway +
                                            me.v * dv / (2 * std::sqrt(p_.accel_max * p_.brake_comfort)));
    if (gap <= 0.05) {
      best = std::min(best, -p_.brake_max);
      return;
    }
    const double ratio = s_star / gap;
    best = std::min(best, p_.accel_max * (1 - ratio * ratio));
  };
  double sh, ch;
  DetSinCos(me.yaw, &sh, &ch);
  for (size_t j = 0; j < cars_.size(); ++j) {
    if (static_cast<int>(j) == self || !cars_[j].active) continue;
    const Car& o = cars_[j];
    const double dx = o.truth.x - me.x, dy = o.truth.y - me.y;
    const double dist2 = dx * dx + dy * dy;
    if (dist2 > 90.0 * 90.0) continue;
    const double along = dx * ch + dy * sh;
    if (along <= 0) continue;
    bool leader = false;
    if (o.route == c.route && layout_.routes[c.route].approach < 0) {
      const double o_d = o.change_t >= 0 ? o.d_to : o.d;
      leader = o.s > c.s && (std::abs(o.d - c.d) < 0.5 * (o.truth.w + me.w) + 0.6 ||
                             std::abs(o_d - c.d) < 0.5 * (o.truth.w + me.w) + 0.6 ||
                             (c.change_t >= 0 && std::abs(o.d - c.d_to) < 0.5 * (o.truth.w + me.w) + 0.6));
    } else if (r.approach >= 0) {
      const double lateral = std::abs(-dx * sh + dy * ch);
      leader = lateral < 0.5 * (o.truth.w + me.w) + 0.8 && along < 60;
      if (leader && !o.truth.parked && self < static_cast<int>(j)) {
        // Mutual sighting at a crossing: the older car (lower index) keeps the right of way.
        double osh, och;
        DetSinCos(o.truth.yaw, &osh, &och);
        const double back_along = -dx * och - dy * osh;
        const double back_lat = std::abs(dx * osh - dy * och);
        if (back_along > 0 && back_lat < 0.5 * (o.truth.w + me.w) + 0.8) leader = false;
      }
    }
    if (!leader) continue;
    const double gap = std::sqrt(dist2) - 0.5 * (o.truth.l + me.l);
    consider(gap, o.truth.v);
  }
  if (me.agent >= 0) consider(r.path.length() - 10 - c.s - me.l / 2, 0.0);
  if (r.approach >= 0 && !c.passed_box && c.s < r.box_entry) {
    if (c.stop_at_box || !BoxFree(c, self)) consider(r.box_entry - c.s - me.l / 2, 0.0);
  }
  return best;
}

// The intersection box may be entered while no car of another approach is inside it.
bool Simulation::BoxFree(const Car& c, int self) const {
  const int approach = layout_.routes[c.route].approach;
  for (size_t j = 0; j < cars_.size(); ++j) {
    if (static_cast<int>(j) == self || !cars_[j].active) continue;
    const Car& o = cars_[j];
    const Route& r = layout_.routes[o.route];
    if (r.approach < 0 || r.approach == approach || o.truth.parked) continue;
    const bool inside = o.s + o.truth.l / 2 > r.box_entry - 1 && o.s - o.truth.l / 2 < r.box_exit;
    if (inside) return false;
    // A car of another approach about to enter and nearer to the box has the way.
    const double o_to_box = r.box_entry - o.s;
    const double me_to_box = layout_.routes[c.route].box_entry - c.s;
    if (o_to_box > 0 && o_to_box < 6 && o_to_box < me_to_box && o.truth.v > 0.5) return false;
  }
  return true;
}

void Simulation::Respawn(Car& c) {
  for (int attempt = 0; attempt < 30; ++attempt) {
    Car n;
    n.truth.id = next_id_;
    DrawSize(rng_, &n.truth);
    n.route = static_cast<int>(rng_.UniformInt(layout_.routes.size()));
    const Route& r = layout_.routes[n.route];
    n.s = rng_.Uniform(0, r.path.length() - 40);
    if (r.approach >= 0 && n.s > r.box_entry - 2 && n.s < r.box_exit) continue;
    n.d = r.lanes[rng_.UniformInt(r.lanes.size())];
    n.v_des = rng_.Uniform(p_.speed_min, p_.speed_max);
    n.truth.v = n.v_des * rng_.Uniform(0.5, 1.0);
    SetPose(n);
    const SimCar& ego = cars_[0].truth;
    const double dx = n.truth.x - ego.x, dy = n.truth.y - ego.y;
    const double dist = std::sqrt(dx * dx + dy * dy);
    if (dist < 0.6 * p_.traffic_radius || dist > p_.traffic_radius) continue;
    const int self = static_cast<int>(&c - cars_.data());
    if (!Clear(n.truth, self)) continue;
    NewPlan(n);
    ++next_id_;
    c = n;
    return;
  }
  // No free spot this frame: the car is off the scene (not moved, not observed) and tries again
  // next frame.
  c.active = false;
}

void Simulation::Step() {
  for (Car& c : cars_) c.truth.reverted = false;
  const std::vector<Car> before = cars_;
  std::vector<char> moved(cars_.size(), 0);
  for (size_t i = 0; i < cars_.size(); ++i) {
    Car& c = cars_[i];
    if (!c.active) continue;
    if (c.truth.parked) {
      c.truth.a = 0;
      continue;
    }
    const Route& r = layout_.routes[c.route];
    // Plan.
    c.plan_left -= kDt;
    if (c.phase == Phase::kBraking && c.truth.v <= 0.05) {
      c.phase = Phase::kWaiting;
      c.plan_a = 0;
      c.plan_left = rng_.Uniform(1.0, 4.0);
    } else if (c.plan_left <= 0) {
      c.phase = Phase::kCruise;
      NewPlan(c);
    }
    if (r.approach >= 0 && !c.passed_box && c.s < r.box_entry - 30 && c.truth.v > 0) {
      c.stop_at_box = c.stop_at_box || (c.s > r.box_entry - 31 && rng_.Bernoulli(0.3));
    }
    if (c.stop_at_box && c.truth.v < 0.05 && r.box_entry - c.s - c.truth.l / 2 < 4.0) {
      c.stop_at_box = false;  // stopped at the line: may go when the box is free
    }
    if (c.plan_a > 0 && c.truth.v >= c.v_des) c.plan_a = 0;  // reached the desired speed
    double a = std::min(c.plan_a, GapAcceleration(c, static_cast<int>(i)));
    if (c.phase == Phase::kWaiting) a = std::min(a, 0.0);
    a = std::clamp(a, -p_.brake_max, p_.accel_max);
    const double v0 = c.truth.v;
    const double v1 = std::max(0.0, v0 + a * kDt);
    const PathPose pp = r.path.At(c.s);
    const double stretch = 1.0 - c.d * pp.curvature;
    c.s += 0.5 * (v0 + v1) * kDt / stretch;
    c.truth.v = v1;
    c.truth.a = (v1 - v0) / kDt;
    if (r.approach >= 0 && c.s > r.box_entry) c.passed_box = true;
    // Lane changes on multi-lane roads.
    if (c.change_t >= 0) {
      c.change_t = (c.s - c.change_s0) / c.change_len;  // progress in [0, 1]
      if (c.change_t >= 1.0) {
        c.change_t = -1;
        c.d = c.d_to;
      } else {
        c.d = c.d_from + (c.d_to - c.d_from) * Smoothstep(c.change_t);
      }
    } else if (r.lane_changes && c.truth.v > 3.0 && rng_.Bernoulli(p_.lane_change_rate * kDt)) {
      const double target = c.d == r.lanes[0] ? r.lanes[1] : r.lanes[0];
      bool free = true;
      for (size_t j = 0; j < cars_.size() && free; ++j) {
        const Car& o = cars_[j];
        if (j == i || o.route != c.route) continue;
        if ((std::abs(o.d - target) < 2.5 || (o.change_t >= 0 && std::abs(o.d_to - target) < 2.5)) &&
            std::abs(o.s - c.s) < 15 + 2 * c.truth.v)
          free = false;
      }
      if (free) {
        c.d_from = c.d;
        c.d_to = target;
        c.change_t = 0;
        c.change_s0 = c.s;
        c.change_len = std::max(25.0, c.truth.v * rng_.Uniform(3.0, 5.0));  // [m]
      }
    }
    SetPose(c);
    moved[i] = 1;
  }
  // No two footprints may overlap: undo the step of a car that would (repeat until stable).
  for (bool again = true; again;) {
    again = false;
    for (size_t i = 0; i < cars_.size(); ++i) {
      for (size_t j = i + 1; j < cars_.size(); ++j) {
        if (!moved[i] && !moved[j]) continue;
        if (!cars_[i].active || !cars_[j].active) continue;
        if (!Overlap(cars_[i].truth, cars_[j].truth)) continue;
        const size_t undo = moved[j] ? j : i;
        cars_[undo] = before[undo];
        cars_[undo].truth.a = -before[undo].truth.v / kDt;
        cars_[undo].truth.v = 0;
        cars_[undo].truth.reverted = true;
        moved[undo] = 0;
        ++reverts_;
        again = true;
      }
    }
  }
  // Cars leaving the road or the ego's surroundings come back elsewhere as new cars.
  const SimCar ego = cars_[0].truth;
  for (Car& c : cars_) {
    if (c.truth.agent >= 0 || c.truth.parked) continue;
    const Route& r = layout_.routes[c.route];
    const double dx = c.truth.x - ego.x, dy = c.truth.y - ego.y;
    if (!c.active || c.s >= r.path.length() - 1 ||
        dx * dx + dy * dy > p_.traffic_radius * p_.traffic_radius) {
      Respawn(c);
    }
  }
}

// Angular interval [lo, hi] of a footprint seen from the sensor origin, relative to `ref`.
struct Interval {
  double lo = 0, hi = 0;
};

Interval AngularExtent(const double corners[4][2], double ref_c, double ref_s) {
  Interval iv{1e9, -1e9};
  for (int k = 0; k < 4; ++k) {
    const double x = corners[k][0], y = corners[k][1];
    // Angle of the corner relative to the reference direction (cos, sin) = (ref_c, ref_s).
    const double a = DetAtan2(ref_c * y - ref_s * x, ref_c * x + ref_s * y);
    iv.lo = std::min(iv.lo, a);
    iv.hi = std::max(iv.hi, a);
  }
  return iv;
}

SimFrame Simulation::Observe() {
  SimFrame frame;
  const int m = opt_.agents;
  // The cars on the scene; index k of every per-car array refers to obs[k] (and frame.cars[k]).
  std::vector<const Car*> obs;
  for (const Car& c : cars_)
    if (c.active) obs.push_back(&c);
  const size_t n = obs.size();
  for (const Car* c : obs) frame.cars.push_back(c->truth);
  // World poses of the agents' sensors (same x, y, yaw as the car).
  std::vector<Rigid2> world_T_agent(m);
  for (const Car* c : obs)
    if (c->truth.agent >= 0) world_T_agent[c->truth.agent] = {c->truth.x, c->truth.y, c->truth.yaw};
  const Rigid2 ego_T_world = world_T_agent[0].Inverse();
  frame.ego_T_agent_true.resize(m);
  frame.ego_T_agent_reported.resize(m);
  for (int a = 0; a < m; ++a) {
    frame.ego_T_agent_true[a] = ego_T_world.Compose(world_T_agent[a]);
    if (a == 0) {
      frame.ego_T_agent_reported[a] = frame.ego_T_agent_true[a];
      continue;
    }
    Rigid2& e = pose_error_[a];
    const double rho = p_.pose_correlation, q = std::sqrt(1 - rho * rho);
    e.x = rho * e.x + q * rng_.Normal(0, p_.pose_sigma_xy);
    e.y = rho * e.y + q * rng_.Normal(0, p_.pose_sigma_xy);
    e.yaw = rho * e.yaw + q * rng_.Normal(0, p_.pose_sigma_yaw);
    frame.ego_T_agent_reported[a] = frame.ego_T_agent_true[a].Compose(e);
  }

  frame.visibility.assign(m, std::vector<double>(n, 0.0));
  frame.points.assign(m, std::vector<double>(n, 0.0));
  frame.detections_local.resize(m);
  frame.detections_ego.resize(m);
  const double range = p_.lidar_range;
  const double view = range + 5;
  for (int a = 0; a < m; ++a) {
    const Rigid2 agent_T_world = world_T_agent[a].Inverse();
    // Every object that can hide another, cars first (index k < n is obs[k]), then the walls:
    // centre range and bearing, and the angular extent [lo, hi] about that bearing.
    const size_t n_obj = n + layout_.occluders.size();
    std::vector<double> cx(n_obj), cy(n_obj), dist(n_obj), phi(n_obj), lo(n_obj), hi(n_obj);
    std::vector<char> usable(n_obj, 0);
    for (size_t k = 0; k < n_obj; ++k) {
      double wx, wy, l, w, yaw;
      if (k < n) {
        const SimCar& c = obs[k]->truth;
        wx = c.x, wy = c.y, l = c.l, w = c.w, yaw = c.yaw;
      } else {
        const Occluder& o = layout_.occluders[k - n];
        wx = o.x, wy = o.y, l = o.l, w = o.w, yaw = 0;
      }
      agent_T_world.Apply(wx, wy, &cx[k], &cy[k]);
      dist[k] = std::sqrt(cx[k] * cx[k] + cy[k] * cy[k]);
      if (dist[k] > view + 50 || dist[k] < 1e-6) continue;
      const double rc = cx[k] / dist[k], rs = cy[k] / dist[k];
      phi[k] = DetAtan2(cy[k], cx[k]);
      double s, co;
      DetSinCos(yaw + agent_T_world.yaw, &s, &co);
      const double hl = l / 2, hw = w / 2;
      const double local[4][2] = {{hl, hw}, {hl, -hw}, {-hl, -hw}, {-hl, hw}};
      double corners[4][2];
      bool front = true;  // the sensor is outside the object, which lies in front of it
      for (int q = 0; q < 4; ++q) {
        corners[q][0] = cx[k] + co * local[q][0] - s * local[q][1];
        corners[q][1] = cy[k] + s * local[q][0] + co * local[q][1];
        if (corners[q][0] * rc + corners[q][1] * rs <= 0) front = false;
      }
      if (!front) continue;
      const Interval iv = AngularExtent(corners, rc, rs);
      lo[k] = iv.lo;
      hi[k] = iv.hi;
      usable[k] = 1;
    }
    std::vector<Interval> covered;
    for (size_t k = 0; k < n; ++k) {
      if (!usable[k] || obs[k]->truth.agent == a || dist[k] > view) continue;
      const Interval target{lo[k], hi[k]};
      const double width = target.hi - target.lo;
      if (!(width > 0)) continue;
      covered.clear();
      for (size_t j = 0; j < n_obj; ++j) {
        if (j == k || !usable[j] || dist[j] >= dist[k]) continue;
        if (j < n && obs[j]->truth.agent == a) continue;
        const double delta = DetWrapAngle(phi[j] - phi[k]);
        if (std::abs(delta) > kDetPi / 2) continue;
        Interval o{std::max(delta + lo[j], target.lo), std::min(delta + hi[j], target.hi)};
        if (o.hi > o.lo) covered.push_back(o);
      }
      std::sort(covered.begin(), covered.end(), [](const Interval& x, const Interval& y) {
        return x.lo < y.lo || (x.lo == y.lo && x.hi < y.hi);
      });
      double hidden = 0, cur_lo = 0, cur_hi = -1e9;
      for (const Interval& o : covered) {
        if (o.lo > cur_hi) {
          if (cur_hi > cur_lo) hidden += cur_hi - cur_lo;
          cur_lo = o.lo;
          cur_hi = o.hi;
        } else {
          cur_hi = std::max(cur_hi, o.hi);
        }
      }
      if (cur_hi > cur_lo) hidden += cur_hi - cur_lo;
      frame.visibility[a][k] = std::clamp(1.0 - hidden / width, 0.0, 1.0);
      frame.points[a][k] = p_.points_per_sr * (width - hidden) * (obs[k]->truth.h / dist[k]);
    }

    // Detections of visible cars.
    auto& local = frame.detections_local[a];
    for (size_t k = 0; k < n; ++k) {
      const double vis = frame.visibility[a][k];
      if (dist[k] > range || vis < p_.min_visibility) continue;
      const double rr = dist[k] / range;
      const double p_det = (p_.p_detect_near - (p_.p_detect_near - p_.p_detect_far) * rr) *
                           ((1 - p_.visibility_weight) + p_.visibility_weight * vis);
      if (!rng_.Bernoulli(p_det)) continue;
      const double score = rng_.Normal(p_.score_base - p_.score_range_drop * rr +
                                           p_.score_visibility_gain * (vis - 0.5),
                                       p_.score_sigma);
      if (score < p_.score_floor) continue;
      const SimCar& c = obs[k]->truth;
      Box3D box = CarBoxInSensor(c, world_T_agent[a], p_.sensor_height);
      const double sigma = p_.pos_sigma_near + p_.pos_sigma_per_m * dist[k];
      box.x += rng_.Normal(0, sigma);
      box.z += rng_.Normal(0, sigma);
      box.y += rng_.Normal(0, p_.height_sigma);
      box.l *= std::max(0.5, 1 + rng_.Normal(0, p_.size_sigma));
      box.w *= std::max(0.5, 1 + rng_.Normal(0, p_.size_sigma));
      box.h *= std::max(0.5, 1 + rng_.Normal(0, p_.size_sigma));
      box.yaw += rng_.Normal(0, p_.yaw_sigma);
      if (rng_.Bernoulli(p_.flip_probability)) box.yaw += kDetPi;
      box.yaw = DetWrapAngle(box.yaw);
      local.push_back({box, std::min(score, 1.0), c.id, vis, dist[k]});
    }
    // False positives: low-scored boxes anywhere in range.
    const int fps = rng_.Poisson(p_.fp_per_frame);
    for (int f = 0; f < fps; ++f) {
      SimCar ghost;
      DrawSize(rng_, &ghost);
      const double r = range * std::sqrt(rng_.Uniform(0.0025, 1.0));
      double s, co;
      DetSinCos(rng_.Uniform(-kDetPi, kDetPi), &s, &co);
      const Box3D box{r * co, ghost.h / 2 - p_.sensor_height, r * s, ghost.l, ghost.w, ghost.h,
                      rng_.Uniform(-kDetPi, kDetPi)};
      const double u = rng_.Uniform();
      local.push_back({box, p_.score_floor + (p_.fp_score_max - p_.score_floor) * u * u, -1, 0, r});
    }
    // Into the ego frame with the pose the agent reports.
    for (const SimDetection& d : local) {
      SimDetection e = d;
      const Rigid2& t = frame.ego_T_agent_reported[a];
      t.Apply(d.box.x, d.box.z, &e.box.x, &e.box.z);
      e.box.yaw = DetWrapAngle(d.box.yaw + t.yaw);
      frame.detections_ego[a].push_back(e);
    }
  }

  // Ground truth: every car within the annotation range of the ego that some agent has in LiDAR
  // range and partly in view. That includes the ego itself when another agent sees it, as in
  // V2V4Real (whose labels hold a box at the ego's origin in 87% of the frames).
  for (size_t k = 0; k < n; ++k) {
    const SimCar& c = obs[k]->truth;
    const Box3D box = CarBoxInSensor(c, world_T_agent[0], p_.sensor_height);
    if (box.x * box.x + box.z * box.z > p_.label_range * p_.label_range) continue;
    bool labelled = false;
    for (int a = 0; a < m && !labelled; ++a) {
      double x, y;
      world_T_agent[a].Inverse().Apply(c.x, c.y, &x, &y);
      labelled = frame.visibility[a][k] >= p_.label_min_visibility &&
                 frame.points[a][k] >= p_.label_min_points && x * x + y * y <= range * range;
    }
    if (labelled) frame.labels.push_back({c.id, box});
  }
  return frame;
}

SimSequence Simulation::Run(int index) {
  SimSequence seq;
  char name[16];
  std::snprintf(name, sizeof(name), "%04d", index);
  seq.name = name;
  seq.layout = layout_.name;
  PlaceCars();
  seq.num_cars = static_cast<int>(cars_.size());
  pose_error_.assign(opt_.agents, Rigid2{});
  for (int a = 1; a < opt_.agents; ++a) {  // start in the stationary distribution
    pose_error_[a] = {rng_.Normal(0, p_.pose_sigma_xy), rng_.Normal(0, p_.pose_sigma_xy),
                      rng_.Normal(0, p_.pose_sigma_yaw)};
  }
  for (int f = 0; f < opt_.frames; ++f) {
    if (f > 0) Step();
    seq.frames.push_back(Observe());
  }
  seq.reverts = reverts_;
  for (const SimFrame& f : seq.frames) seq.num_labels += static_cast<int64_t>(f.labels.size());
  return seq;
}

}  // namespace

Rigid2 Rigid2::Compose(const Rigid2& b) const {
  double qx, qy;
  Apply(b.x, b.y, &qx, &qy);
  return {qx, qy, DetWrapAngle(yaw + b.yaw)};
}

Rigid2 Rigid2::Inverse() const {
  double s, c;
  DetSinCos(yaw, &s, &c);
  return {-(c * x + s * y), -(-s * x + c * y), DetWrapAngle(-yaw)};
}

void Rigid2::Apply(double px, double py, double* qx, double* qy) const {
  double s, c;
  DetSinCos(yaw, &s, &c);
  *qx = c * px - s * py + x;
  *qy = s * px + c * py + y;
}

Box3D CarBoxInSensor(const SimCar& car, const Rigid2& world_T_sensor, double sensor_height) {
  double x, y;
  world_T_sensor.Inverse().Apply(car.x, car.y, &x, &y);
  // File convention: x forward, y the centre's height in the sensor frame, z lateral (left).
  return Box3D{x, car.h / 2 - sensor_height, y, car.l, car.w, car.h,
               DetWrapAngle(car.yaw - world_T_sensor.yaw)};
}

std::vector<std::string> ProfileNames() { return {"v2v4real", "easy", "hard"}; }

Result<SimProfile> ProfileByName(const std::string& name) {
  SimProfile p;  // the defaults are the v2v4real profile
  if (name == "v2v4real") return p;
  if (name == "easy") {
    p.min_cars = 10;
    p.max_cars = 25;
    p.parked_fraction = 0.2;
    p.p_detect_far = 0.8;
    p.pos_sigma_per_m = 0.002;
    p.flip_probability = 0.01;
    p.fp_per_frame = 0.8;
    p.pose_sigma_xy = 0.05;
    p.pose_sigma_yaw = 0.002;
    p.stop_probability = 0.05;
    return p;
  }
  if (name == "hard") {
    p.min_cars = 50;
    p.max_cars = 80;
    p.parked_fraction = 0.45;
    p.p_detect_far = 0.4;
    p.pos_sigma_per_m = 0.007;
    p.flip_probability = 0.06;
    p.fp_per_frame = 5.0;
    p.pose_sigma_xy = 0.8;
    p.pose_sigma_yaw = 0.02;
    p.stop_probability = 0.2;
    p.lane_change_rate = 0.06;
    return p;
  }
  return Status::InvalidArgument("unknown profile '" + name + "' (v2v4real, easy, hard)");
}

Status ValidateSimOptions(const SimOptions& o) {
  auto bad = [](const std::string& field, const std::string& why) {
    return Status::InvalidArgument("simulation option '" + field + "': " + why);
  };
  if (o.sequences < 1 || o.sequences > 1000) return bad("sequences", "must be in 1..1000");
  if (o.frames < 1 || o.frames > 100000) return bad("frames", "must be in 1..100000");
  if (o.agents < 1 || o.agents > 16) return bad("agents", "must be in 1..16");
  const SimProfile& p = o.profile;
  if (p.min_cars < o.agents || p.max_cars < p.min_cars || p.max_cars > 200) {
    return bad("profile.min_cars/max_cars", "need agents <= min_cars <= max_cars <= 200");
  }
  if (!(p.lidar_range > 1 && p.lidar_range <= 300)) return bad("profile.lidar_range", "in (1, 300]");
  if (!(p.pose_correlation >= 0 && p.pose_correlation < 1)) {
    return bad("profile.pose_correlation", "must be in [0, 1)");
  }
  if (!(p.fp_per_frame >= 0 && p.fp_per_frame <= 50)) return bad("profile.fp_per_frame", "in [0, 50]");
  if (!(p.speed_min >= 0 && p.speed_max >= p.speed_min && p.speed_max <= 40)) {
    return bad("profile.speed_min/speed_max", "need 0 <= speed_min <= speed_max <= 40");
  }
  return Status::Ok();
}

Result<SimSequence> SimulateSequence(const SimOptions& options, int index) {
  CDKF_RETURN_IF_ERROR(ValidateSimOptions(options));
  Simulation sim(options, index);
  return sim.Run(index);
}

}  // namespace cdkf::dataset
