#include "cdkf/dataset/scene_writer.h"

#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cdkf/dataset/det_math.h"
#include "cdkf/dataset/kitti_io.h"

namespace cdkf::dataset {

namespace {

namespace fs = std::filesystem;

Status MakeDirs(const fs::path& p) {
  std::error_code ec;
  fs::create_directories(p, ec);
  if (ec) return Status::IoError(p.string() + ": cannot create folder: " + ec.message());
  return Status::Ok();
}

void AppendF(std::string* out, const char* fmt, ...) __attribute__((format(printf, 2, 3)));
void AppendF(std::string* out, const char* fmt, ...) {
  char buf[1024];
  va_list args;
  va_start(args, fmt);
  const int n = std::vsnprintf(buf, sizeof(buf), fmt, args);  // callers pass +0.0-normalised values
  va_end(args);
  if (n > 0) out->append(buf, std::min<size_t>(static_cast<size_t>(n), sizeof(buf) - 1));
}

// x + 0.0 turns -0.0 into +0.0, so no "-0.000000" is printed.
double Z(double x) { return x + 0.0; }

void AppendDetection(std::string* out, int frame, const SimDetection& d) {
  const Box3D& b = d.box;
  AppendF(out, "%d,2,0,0,0,0,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,0.0000\n", frame, Z(d.score),
          Z(b.h), Z(b.w), Z(b.l), Z(b.x), Z(b.y), Z(b.z), Z(b.yaw));
}

nlohmann::json ProfileJson(const SimProfile& p) {
  return {{"min_cars", p.min_cars},
          {"max_cars", p.max_cars},
          {"parked_fraction", p.parked_fraction},
          {"speed_min_mps", p.speed_min},
          {"speed_max_mps", p.speed_max},
          {"accel_max_mps2", p.accel_max},
          {"brake_comfort_mps2", p.brake_comfort},
          {"brake_max_mps2", p.brake_max},
          {"stop_probability", p.stop_probability},
          {"lane_change_rate_per_s", p.lane_change_rate},
          {"headway_s", p.headway},
          {"min_gap_m", p.min_gap},
          {"traffic_radius_m", p.traffic_radius},
          {"lidar_range_m", p.lidar_range},
          {"sensor_height_m", p.sensor_height},
          {"min_visibility", p.min_visibility},
          {"label_min_visibility", p.label_min_visibility},
          {"label_range_m", p.label_range},
          {"points_per_sr", p.points_per_sr},
          {"label_min_points", p.label_min_points},
          {"convoy_max_gap_m", p.convoy_max_gap},
          {"p_detect_near", p.p_detect_near},
          {"p_detect_far", p.p_detect_far},
          {"visibility_weight", p.visibility_weight},
          {"pos_sigma_near_m", p.pos_sigma_near},
          {"pos_sigma_per_m", p.pos_sigma_per_m},
          {"height_sigma_m", p.height_sigma},
          {"size_sigma", p.size_sigma},
          {"yaw_sigma_rad", p.yaw_sigma},
          {"flip_probability", p.flip_probability},
          {"score_base", p.score_base},
          {"score_range_drop", p.score_range_drop},
          {"score_visibility_gain", p.score_visibility_gain},
          {"score_sigma", p.score_sigma},
          {"score_floor", p.score_floor},
          {"fp_per_frame", p.fp_per_frame},
          {"fp_score_max", p.fp_score_max},
          {"pose_sigma_xy_m", p.pose_sigma_xy},
          {"pose_sigma_yaw_rad", p.pose_sigma_yaw},
          {"pose_correlation", p.pose_correlation}};
}

}  // namespace

std::string AgentName(int agent) { return agent == 0 ? "ego" : std::to_string(agent); }

std::vector<double> Rigid2Matrix(const Rigid2& t) {
  double s, c;
  DetSinCos(t.yaw, &s, &c);
  return {c, -s, 0, t.x, s, c, 0, t.y, 0, 0, 1, 0, 0, 0, 0, 1};
}

Status WriteSimSequence(const std::string& dir, const SimOptions& options, const SimSequence& seq) {
  const fs::path root(dir);
  const std::string file = seq.name + ".txt";
  std::string labels;
  for (size_t f = 0; f < seq.frames.size(); ++f)
    for (const SimLabel& l : seq.frames[f].labels) {
      const Box3D& b = l.box;
      AppendF(&labels, "%d %d Car 0 0 0 0 0 0 0 %.4f %.4f %.4f %.4f %.4f %.4f %.4f\n",
              static_cast<int>(f), l.id, Z(b.h), Z(b.w), Z(b.l), Z(b.x), Z(b.y), Z(b.z), Z(b.yaw));
    }
  CDKF_RETURN_IF_ERROR(MakeDirs(root / "label"));
  CDKF_RETURN_IF_ERROR(WriteTextFile((root / "label" / file).string(), labels));
  for (int a = 0; a < options.agents; ++a) {
    std::string ego, local, pose;
    for (size_t f = 0; f < seq.frames.size(); ++f) {
      const SimFrame& fr = seq.frames[f];
      const int frame = static_cast<int>(f);
      for (const SimDetection& d : fr.detections_ego[a]) AppendDetection(&ego, frame, d);
      for (const SimDetection& d : fr.detections_local[a]) AppendDetection(&local, frame, d);
      AppendF(&pose, "%d", frame);
      for (const Rigid2* t : {&fr.ego_T_agent_reported[a], &fr.ego_T_agent_true[a]})
        for (double v : Rigid2Matrix(*t)) AppendF(&pose, " %.6f", Z(v));
      pose += "\n";
    }
    const std::string name = AgentName(a);
    for (const auto& [folder, text] :
         {std::pair<const char*, const std::string*>{"detection", &ego},
          {"detection_local", &local},
          {"pose", &pose}}) {
      CDKF_RETURN_IF_ERROR(MakeDirs(root / folder / name));
      CDKF_RETURN_IF_ERROR(WriteTextFile((root / folder / name / file).string(), *text));
    }
  }
  return Status::Ok();
}

Status WriteSimIndex(const std::string& dir, const SimOptions& options,
                     const std::vector<SimSequence>& sequences) {
  const fs::path root(dir);
  CDKF_RETURN_IF_ERROR(MakeDirs(root));
  std::string seqmap;
  nlohmann::json seqs = nlohmann::json::array();
  for (const SimSequence& s : sequences) {
    AppendF(&seqmap, "%s empty %06d %06d\n", s.name.c_str(), 0, options.frames - 1);
    seqs.push_back({{"name", s.name},
                    {"layout", s.layout},
                    {"cars", s.num_cars},
                    {"labels", s.num_labels},
                    {"overlap_reverts", s.reverts}});
  }
  CDKF_RETURN_IF_ERROR(WriteTextFile((root / "seqmap.txt").string(), seqmap));
  std::vector<std::string> agents;
  for (int a = 0; a < options.agents; ++a) agents.push_back(AgentName(a));
  const nlohmann::json scene = {
      {"generator", "cdkf simulate"},
      {"format_version", 1},
      {"seed", options.seed},
      {"sequences", options.sequences},
      {"frames", options.frames},
      {"frame_rate_hz", 10},
      {"agents", agents},
      {"profile", options.profile_name},
      {"parameters", ProfileJson(options.profile)},
      {"coordinates",
       "boxes in V2V4Real file convention: x forward, y = box centre height in the sensor frame, "
       "z lateral (left), ry yaw counter-clockwise from forward; pose files hold ego_T_agent as "
       "row-major 4x4 matrices in sensor axes (x forward, y left, z up), reported then true"},
      {"per_sequence", seqs}};
  return WriteTextFile((root / "scene.json").string(), scene.dump(2) + "\n");
}

}  // namespace cdkf::dataset
