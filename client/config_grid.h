// A parameter grid file, as cdkf sweep and cdkf cv take it:
//
//   {"preset": "cdkf", "grid": {"tracker.min_hits": [1, 2], "clustering.eps_m": [1.0, 1.5]}}
//
// Each point's configuration is the preset's full configuration with one value per grid key set
// (a dotted path into the configuration JSON, dataset/config.h); every point is checked by the
// configuration parser when the file is read.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "cdkf/status.h"

namespace cdkf::client {

struct GridPoint {
  std::vector<std::pair<std::string, nlohmann::json>> values;  // grid key -> value, in order
  std::string config;                                          // the full configuration JSON
  std::string label;                                           // "key=value, ..."
  std::string preset;                                          // the grid's preset, under them
};

// The points of the grid file at `path`, at most 1,000. InvalidArgument naming the file and the
// key for an unknown key, a key that names no section of the preset's configuration, an empty
// list, or a point the configuration parser refuses.
Result<std::vector<GridPoint>> ReadGrid(const std::string& path);

}  // namespace cdkf::client
