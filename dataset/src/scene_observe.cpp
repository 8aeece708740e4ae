// What the scene generator's agents observe (scene_sim_internal.h): their poses, occlusion,
// detections with their noise and false positives, and the labels.
#include <algorithm>
#include <cmath>

#include "scene_sim_internal.h"

namespace cdkf::dataset::internal {
namespace {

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

}  // namespace

SimFrame Simulation::Observe() {
  SimFrame frame;
  // The cars on the scene; index k of every per-car array refers to obs[k] (and frame.cars[k]).
  std::vector<const Car*> obs;
  for (const Car& c : cars_)
    if (c.active) obs.push_back(&c);
  const size_t n = obs.size();
  for (const Car* c : obs) frame.cars.push_back(c->truth);
  const std::vector<Rigid2> world_T_agent = AgentPoses(obs, &frame);

  const int m = opt_.agents;
  frame.visibility.assign(m, std::vector<double>(n, 0.0));
  frame.points.assign(m, std::vector<double>(n, 0.0));
  frame.detections_local.resize(m);
  frame.detections_ego.resize(m);
  Sightings sight;
  for (int a = 0; a < m; ++a) {
    Sight(obs, world_T_agent[a], &sight);
    Occlusion(obs, sight, a, &frame);
    Detect(obs, sight, world_T_agent[a], a, &frame);
    AddFalsePositives(&frame.detections_local[a]);
    // Into the ego frame with the pose the agent reports.
    for (const SimDetection& d : frame.detections_local[a]) {
      SimDetection e = d;
      const Rigid2& t = frame.ego_T_agent_reported[a];
      t.Apply(d.box.x, d.box.z, &e.box.x, &e.box.z);
      e.box.yaw = DetWrapAngle(d.box.yaw + t.yaw);
      frame.detections_ego[a].push_back(e);
    }
  }
  Label(obs, world_T_agent, &frame);
  return frame;
}

// The world poses of the agents' sensors (same x, y, yaw as the car), returned, and their poses
// in the ego frame, true and as reported (the true pose with the agent's AR(1) error, which
// steps here).
std::vector<Rigid2> Simulation::AgentPoses(const std::vector<const Car*>& obs, SimFrame* frame) {
  const int m = opt_.agents;
  std::vector<Rigid2> world_T_agent(m);
  for (const Car* c : obs)
    if (c->truth.agent >= 0) world_T_agent[c->truth.agent] = {c->truth.x, c->truth.y, c->truth.yaw};
  const Rigid2 ego_T_world = world_T_agent[0].Inverse();
  frame->ego_T_agent_true.resize(m);
  frame->ego_T_agent_reported.resize(m);
  for (int a = 0; a < m; ++a) {
    frame->ego_T_agent_true[a] = ego_T_world.Compose(world_T_agent[a]);
    if (a == 0) {
      frame->ego_T_agent_reported[a] = frame->ego_T_agent_true[a];
      continue;
    }
    Rigid2& e = pose_error_[a];
    const double rho = p_.pose_correlation, q = std::sqrt(1 - rho * rho);
    e.x = rho * e.x + q * rng_.Normal(0, p_.pose_sigma_xy);
    e.y = rho * e.y + q * rng_.Normal(0, p_.pose_sigma_xy);
    e.yaw = rho * e.yaw + q * rng_.Normal(0, p_.pose_sigma_yaw);
    frame->ego_T_agent_reported[a] = frame->ego_T_agent_true[a].Compose(e);
  }
  return world_T_agent;
}

// Every object that can hide another as the sensor at `world_T_agent` sees it (Sightings).
void Simulation::Sight(const std::vector<const Car*>& obs, const Rigid2& world_T_agent,
                       Sightings* out) const {
  const size_t n = obs.size();
  const double view = p_.lidar_range + 5;
  const Rigid2 agent_T_world = world_T_agent.Inverse();
  const size_t n_obj = n + layout_.occluders.size();
  Sightings& sg = *out;
  sg.cx.assign(n_obj, 0.0);
  sg.cy.assign(n_obj, 0.0);
  sg.dist.assign(n_obj, 0.0);
  sg.phi.assign(n_obj, 0.0);
  sg.lo.assign(n_obj, 0.0);
  sg.hi.assign(n_obj, 0.0);
  sg.usable.assign(n_obj, 0);
  std::vector<double>&cx = sg.cx, &cy = sg.cy, &dist = sg.dist, &phi = sg.phi, &lo = sg.lo,
  &hi = sg.hi;
  std::vector<char>& usable = sg.usable;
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
}

// The visibility and LiDAR points of every car for `agent`: the share of its angular extent that
// nearer objects leave uncovered.
void Simulation::Occlusion(const std::vector<const Car*>& obs, const Sightings& sight, int a,
                           SimFrame* frame) const {
  const size_t n = obs.size();
  const double view = p_.lidar_range + 5;
  const size_t n_obj = sight.dist.size();
  const std::vector<double>&dist = sight.dist, &phi = sight.phi, &lo = sight.lo, &hi = sight.hi;
  const std::vector<char>& usable = sight.usable;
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
    frame->visibility[a][k] = std::clamp(1.0 - hidden / width, 0.0, 1.0);
    frame->points[a][k] = p_.points_per_sr * (width - hidden) * (obs[k]->truth.h / dist[k]);
  }
}

// The detections of the cars `agent` sees well enough, in its sensor frame, with the profile's
// noise.
void Simulation::Detect(const std::vector<const Car*>& obs, const Sightings& sight,
                        const Rigid2& world_T_agent, int a, SimFrame* frame) {
  const size_t n = obs.size();
  const double range = p_.lidar_range;
  const std::vector<double>& dist = sight.dist;
  auto& local = frame->detections_local[a];
  for (size_t k = 0; k < n; ++k) {
    const double vis = frame->visibility[a][k];
    if (dist[k] > range || vis < p_.min_visibility) continue;
    const double rr = dist[k] / range;
    const double p_det = (p_.p_detect_near - (p_.p_detect_near - p_.p_detect_far) * rr) *
                         ((1 - p_.visibility_weight) + p_.visibility_weight * vis);
    if (!rng_.Bernoulli(p_det)) continue;
    const double score = rng_.Normal(
        p_.score_base - p_.score_range_drop * rr + p_.score_visibility_gain * (vis - 0.5),
        p_.score_sigma);
    if (score < p_.score_floor) continue;
    const SimCar& c = obs[k]->truth;
    Box3D box = CarBoxInSensor(c, world_T_agent, p_.sensor_height);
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
}

// False positives: low-scored boxes anywhere in range.
void Simulation::AddFalsePositives(std::vector<SimDetection>* local) {
  const double range = p_.lidar_range;
  const int fps = rng_.Poisson(p_.fp_per_frame);
  for (int f = 0; f < fps; ++f) {
    SimCar ghost;
    DrawSize(rng_, &ghost);
    const double r = range * std::sqrt(rng_.Uniform(0.0025, 1.0));
    double s, co;
    DetSinCos(rng_.Uniform(-kDetPi, kDetPi), &s, &co);
    const Box3D box{r * co,  ghost.h / 2 - p_.sensor_height, r * s, ghost.l, ghost.w,
                    ghost.h, rng_.Uniform(-kDetPi, kDetPi)};
    const double u = rng_.Uniform();
    local->push_back({box, p_.score_floor + (p_.fp_score_max - p_.score_floor) * u * u, -1, 0, r});
  }
}

// Ground truth: every car within the annotation range of the ego that some agent has in LiDAR
// range and partly in view. That includes the ego itself when another agent sees it, as in
// V2V4Real (whose labels hold a box at the ego's origin in 87% of the frames).
void Simulation::Label(const std::vector<const Car*>& obs, const std::vector<Rigid2>& world_T_agent,
                       SimFrame* frame) const {
  const size_t n = obs.size();
  const int m = opt_.agents;
  const double range = p_.lidar_range;
  for (size_t k = 0; k < n; ++k) {
    const SimCar& c = obs[k]->truth;
    const Box3D box = CarBoxInSensor(c, world_T_agent[0], p_.sensor_height);
    if (box.x * box.x + box.z * box.z > p_.label_range * p_.label_range) continue;
    bool labelled = false;
    for (int a = 0; a < m && !labelled; ++a) {
      double x, y;
      world_T_agent[a].Inverse().Apply(c.x, c.y, &x, &y);
      labelled = frame->visibility[a][k] >= p_.label_min_visibility &&
                 frame->points[a][k] >= p_.label_min_points && x * x + y * y <= range * range;
    }
    if (labelled) frame->labels.push_back({c.id, box});
  }
}

}  // namespace cdkf::dataset::internal
