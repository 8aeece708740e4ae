// The scene generator (scene_sim.h): its public pieces, and Simulation::Run, which places the
// cars and alternates the traffic's steps (scene_traffic.cpp) with observations
// (scene_observe.cpp) on a layout (scene_layout.cpp).
#include "cdkf/dataset/scene_sim.h"

#include <cstdio>

#include "cdkf/dataset/det_math.h"
#include "scene_sim_internal.h"

namespace cdkf::dataset {

namespace internal {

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

}  // namespace internal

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
  return Box3D{x,
               car.h / 2 - sensor_height,
               y,
               car.l,
               car.w,
               car.h,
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
  if (!(p.lidar_range > 1 && p.lidar_range <= 300))
    return bad("profile.lidar_range", "in (1, 300]");
  if (!(p.pose_correlation >= 0 && p.pose_correlation < 1)) {
    return bad("profile.pose_correlation", "must be in [0, 1)");
  }
  if (!(p.fp_per_frame >= 0 && p.fp_per_frame <= 50))
    return bad("profile.fp_per_frame", "in [0, 50]");
  if (!(p.speed_min >= 0 && p.speed_max >= p.speed_min && p.speed_max <= 40)) {
    return bad("profile.speed_min/speed_max", "need 0 <= speed_min <= speed_max <= 40");
  }
  return Status::Ok();
}

Result<SimSequence> SimulateSequence(const SimOptions& options, int index) {
  CDKF_RETURN_IF_ERROR(ValidateSimOptions(options));
  internal::Simulation sim(options, index);
  return sim.Run(index);
}

}  // namespace cdkf::dataset
