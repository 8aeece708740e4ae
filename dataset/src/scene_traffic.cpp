// The scene generator's traffic (scene_sim_internal.h): cars placed, planned, moved and
// brought back.
#include <algorithm>
#include <cmath>

#include "cdkf/geometry/iou.h"
#include "scene_sim_internal.h"

namespace cdkf::dataset::internal {
namespace {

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

}  // namespace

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
    const double s_star =
        p_.min_gap +
        std::max(0.0,
                 me.v * p_.headway + me.v * dv / (2 * std::sqrt(p_.accel_max * p_.brake_comfort)));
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
      leader = o.s > c.s &&
               (std::abs(o.d - c.d) < 0.5 * (o.truth.w + me.w) + 0.6 ||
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
    UpdatePlan(c);
    Advance(c, static_cast<int>(i));
    ChangeLane(c, i);
    SetPose(c);
    moved[i] = 1;
  }
  UndoOverlaps(before, &moved);
  RespawnLeavers();
}

// Braking turns into waiting at a standstill, a plan that ran out gives way to a new one, and a
// car nearing an intersection may decide to stop at its line.
void Simulation::UpdatePlan(Car& c) {
  const Route& r = layout_.routes[c.route];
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
}

// The step's acceleration (the plan's, held back by the gap ahead and the car's limits) and the
// move along the route it gives.
void Simulation::Advance(Car& c, int self) {
  const Route& r = layout_.routes[c.route];
  if (c.plan_a > 0 && c.truth.v >= c.v_des) c.plan_a = 0;  // reached the desired speed
  double a = std::min(c.plan_a, GapAcceleration(c, self));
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
}

// Lane changes on multi-lane roads: one in progress goes on, and a new one starts now and then
// when the other lane is free around the car.
void Simulation::ChangeLane(Car& c, size_t self) {
  const Route& r = layout_.routes[c.route];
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
      if (j == self || o.route != c.route) continue;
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
}

// No two footprints may overlap: undo the step of a car that would (repeat until stable).
void Simulation::UndoOverlaps(const std::vector<Car>& before, std::vector<char>* moved_flags) {
  std::vector<char>& moved = *moved_flags;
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
}

// Cars leaving the road or the ego's surroundings come back elsewhere as new cars.
void Simulation::RespawnLeavers() {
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

}  // namespace cdkf::dataset::internal
