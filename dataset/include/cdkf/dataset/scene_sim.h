// SceneSimulator: seeded synthetic cooperative driving scenes in the V2V4Real mould.
//
// A sequence is a road layout (straight road, curve, or intersection) with traffic at 10 Hz.
// Moving cars follow lanes with piecewise-constant acceleration plans (speeding up, braking,
// stopping and starting), change lanes, and turn at intersections; their curvature is piecewise
// constant along lines and arcs, so the motion is piecewise constant-turn-rate-and-acceleration.
// An intelligent-driver gap term keeps a safe distance to the car ahead, and a final check
// guarantees that no two footprints ever overlap (a step that would overlap is undone; the
// number of such reverts is reported and is zero in practice). Parked cars line the kerbs.
//
// The first `agents` moving cars are connected vehicles (agent 0 the ego). Each has a LiDAR of
// range `lidar_range`: every other car (agents included) is visible by the fraction of its
// bird's-eye-view angular extent not hidden behind nearer cars (ray casting over footprints);
// cars below `min_visibility` are never detected; detection probability falls with range and
// occlusion; centre noise grows with range; size and yaw are noisy with occasional pi flips;
// scores are higher for well-visible near objects; false positives have low scores.
//
// Frames: an agent's sensor frame has x forward, y left, z up, origin at the sensor (height
// `sensor_height` above the ground at the car's centre). Boxes are written in V2V4Real's file
// convention (Box3D x = forward, Box3D y = the box centre's height in the sensor frame, Box3D z =
// lateral (left), yaw counter-clockwise from forward). ego_T_agent maps agent sensor coordinates
// into the ego's; its reported version carries a localization error (AR(1) in time, stationary
// standard deviations `pose_sigma_xy` and `pose_sigma_yaw`, applied in the agent's frame).
//
// Everything is computed with Rng and det_math.h, so a seed gives identical output everywhere.
// Pure computation (no I/O); SceneWriter (scene_writer.h) writes the files. Thread-compatible.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "cdkf/geometry/box.h"
#include "cdkf/status.h"

namespace cdkf::dataset {

// Every generation parameter, with its unit. Profiles are named presets of this struct.
struct SimProfile {
  // Traffic.
  int min_cars = 45;  // cars per sequence (agents and parked cars included)
  int max_cars = 75;
  double parked_fraction = 0.45;  // share of the non-agent cars parked at the kerb
  double speed_min = 4.0;         // [m/s] desired speeds are drawn in [speed_min, speed_max]
  double speed_max = 20.0;
  double accel_max = 2.5;          // [m/s^2] strongest planned acceleration
  double brake_comfort = 3.0;      // [m/s^2] strongest planned deceleration
  double brake_max = 8.0;          // [m/s^2] emergency deceleration for gap keeping
  double stop_probability = 0.12;  // chance that a new plan segment is a stop-and-wait
  double lane_change_rate = 0.03;  // [1/s] per car on multi-lane roads
  double headway = 1.2;            // [s] desired time gap to the car ahead
  double min_gap = 2.5;            // [m] standstill gap
  double traffic_radius = 140.0;   // [m] moving cars farther than this from the ego respawn
  // Sensing.
  double lidar_range = 70.0;           // [m]
  double sensor_height = 2.0;          // [m] above the ground
  double min_visibility = 0.15;        // visible fraction below which nothing is detected
  double label_min_visibility = 0.10;  // a car is labelled when an agent in range sees this much
  double points_per_sr = 40000.0;      // [1/sr] LiDAR returns per steradian (beam spacing)
  double label_min_points = 50.0;      // ... and that agent gets this many returns from it
  double label_range = 100.0;          // [m] ... and it is this close to the ego (annotation range)
  double convoy_max_gap = 25.0;        // [m] other agents keep within this of the ego
  double p_detect_near = 0.97;         // detection probability at range 0, fully visible
  double p_detect_far = 0.80;          // ... at lidar_range
  double visibility_weight = 0.5;      // p *= (1 - w) + w * visibility
  double pos_sigma_near = 0.15;        // [m] centre noise at range 0
  double pos_sigma_per_m = 0.006;      // [m/m] growth of centre noise with range
  double height_sigma = 0.06;          // [m]
  double size_sigma = 0.08;            // relative size noise (l, w, h)
  double yaw_sigma = 0.08;             // [rad]
  double flip_probability = 0.03;      // heading reported turned by pi
  double score_base = 0.60;            // mean score of a fully visible detection at range 0
  double score_range_drop = 0.30;      // mean score lost at lidar_range
  double score_visibility_gain = 0.25;  // mean score gained from visibility 0 to 1
  double score_sigma = 0.17;
  double score_floor = 0.2;   // the detector drops boxes below this score
  double fp_per_frame = 2.5;  // false positives per agent per frame (Poisson mean)
  double fp_score_max = 0.7;  // false-positive scores: floor + (max - floor) u^2
  // Localization error of the reported ego_T_agent (non-ego agents).
  double pose_sigma_xy = 0.25;     // [m] per axis
  double pose_sigma_yaw = 0.006;   // [rad]
  double pose_correlation = 0.95;  // AR(1) coefficient from one frame to the next
};

// The named profiles: "v2v4real" (calibrated against the real training split), "easy", "hard".
Result<SimProfile> ProfileByName(const std::string& name);
std::vector<std::string> ProfileNames();

struct SimOptions {
  int sequences = 2;
  int frames = 150;  // per sequence, at 10 Hz
  int agents = 2;    // connected vehicles, >= 1; agent 0 is the ego
  uint64_t seed = 1;
  std::string profile_name = "v2v4real";
  SimProfile profile;
};

// A planar rigid transform with yaw (z up): p' = R(yaw) p + (x, y); z is unchanged.
struct Rigid2 {
  double x = 0, y = 0, yaw = 0;
  Rigid2 Compose(const Rigid2& b) const;  // this * b
  Rigid2 Inverse() const;
  void Apply(double px, double py, double* qx, double* qy) const;
};

// One car's ground truth in the world at one frame.
struct SimCar {
  int id = 0;
  double x = 0, y = 0, yaw = 0;  // [m], [m], [rad] world pose of the footprint centre
  double v = 0, a = 0;           // [m/s] speed, [m/s^2] acceleration over the last step
  double l = 0, w = 0, h = 0;    // [m]
  int agent = -1;                // agent index, or -1
  bool parked = false;
  bool reverted = false;  // this frame's step was undone to avoid an overlap (v set to 0)
};

// One detection of one agent, in that agent's sensor frame (file convention).
struct SimDetection {
  Box3D box;
  double score = 0;
  int gt_id = -1;         // the detected car, or -1 for a false positive
  double visibility = 0;  // of the detected car from this agent
  double range = 0;       // [m]
};

struct SimLabel {
  int id = 0;
  Box3D box;  // in the ego sensor frame (file convention), from the true ego pose
};

struct SimFrame {
  std::vector<SimCar> cars;
  std::vector<SimLabel> labels;
  std::vector<std::vector<SimDetection>> detections_local;  // [agent]
  std::vector<std::vector<SimDetection>> detections_ego;    // [agent], via the reported pose
  std::vector<Rigid2> ego_T_agent_true;                     // [agent]
  std::vector<Rigid2> ego_T_agent_reported;                 // [agent]
  // visibility[agent][k]: visible fraction of cars[k] from that agent (0 when out of range or
  // for the agent's own car); points[agent][k]: the LiDAR returns it gets from that car, about
  // points_per_sr x visible angular width x angular height.
  std::vector<std::vector<double>> visibility;
  std::vector<std::vector<double>> points;
};

struct SimSequence {
  std::string name;    // "0000", "0001", ...
  std::string layout;  // "straight", "curve", "intersection"
  int num_cars = 0;
  int reverts = 0;         // steps undone to avoid an overlap (diagnostic)
  int64_t num_labels = 0;  // ground-truth boxes over all frames
  std::vector<SimFrame> frames;
};

// Validates the options (names the bad field) and simulates sequence `index`.
Result<SimSequence> SimulateSequence(const SimOptions& options, int index);
Status ValidateSimOptions(const SimOptions& options);

// The box of a car as agent `sensor` (world pose) sees it, in the file convention.
Box3D CarBoxInSensor(const SimCar& car, const Rigid2& world_T_sensor, double sensor_height);

}  // namespace cdkf::dataset
