#include "config_grid.h"

#include <sstream>

#include "cdkf/dataset/bounded_json.h"
#include "cdkf/dataset/config.h"

namespace cdkf::client {

using nlohmann::json;

Result<std::vector<GridPoint>> ReadGrid(const std::string& path) {
  CDKF_ASSIGN_OR_RETURN(const std::string text,
                        dataset::ReadBoundedFile(path, dataset::kMaxJsonBytes, "the grid file"));
  CDKF_ASSIGN_OR_RETURN(const json doc, dataset::ParseJson(text, path));
  if (!doc.is_object()) return Status::InvalidArgument(path + ": not a JSON object");
  for (auto it = doc.begin(); it != doc.end(); ++it) {
    if (it.key() != "preset" && it.key() != "grid") {
      return Status::InvalidArgument(path + ": unknown key '" + it.key() + "' (preset, grid)");
    }
  }
  const std::string preset = doc.value("preset", std::string("cdkf"));
  CDKF_ASSIGN_OR_RETURN(tracker::CdkfParams base, dataset::PresetByName(preset));
  if (!doc.contains("grid") || !doc["grid"].is_object() || doc["grid"].empty()) {
    return Status::InvalidArgument(path + ": grid: must be an object of keys to lists of values");
  }
  std::vector<std::pair<std::string, std::vector<json>>> axes;
  for (auto it = doc["grid"].begin(); it != doc["grid"].end(); ++it) {
    if (!it->is_array() || it->empty()) {
      return Status::InvalidArgument(path + ": grid." + it.key() + ": must be a non-empty list");
    }
    axes.push_back({it.key(), std::vector<json>(it->begin(), it->end())});
  }
  size_t total = 1;
  for (const auto& [key, values] : axes) {
    total *= values.size();
    if (total > 1000) return Status::InvalidArgument(path + ": grid: more than 1000 runs");
  }
  std::vector<GridPoint> points;
  const json base_json = json::parse(dataset::ConfigToJson(base));
  for (size_t i = 0; i < total; ++i) {
    GridPoint p;
    json config = base_json;
    size_t rest = i;
    for (const auto& [key, values] : axes) {
      const json& v = values[rest % values.size()];
      rest /= values.size();
      json::json_pointer at;
      std::string part;
      std::stringstream parts(key);
      while (std::getline(parts, part, '.')) at /= part;
      if (!config.contains(at.parent_pointer())) {
        return Status::InvalidArgument(path + ": grid." + key + ": no such section in the " +
                                       preset + " configuration");
      }
      config[at] = v;
      p.values.push_back({key, v});
      p.label += (p.label.empty() ? "" : ", ") + key + "=" + v.dump();
    }
    p.config = config.dump();
    p.preset = preset;
    if (Result<tracker::CdkfParams> ok =
            dataset::ParseConfig(p.config, path + " (" + p.label + ")");
        !ok.ok()) {
      return ok.status();
    }
    points.push_back(std::move(p));
  }
  return points;
}

}  // namespace cdkf::client
