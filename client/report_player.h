// The sequence player of cdkf report: one self-contained HTML page per sequence (inline script,
// styles and data; no network, no server) that steps or plays through the sequence's frames over
// one fixed bird's-eye view: a slider, buttons, the keys Left/Right (a frame), Space (play or
// pause), Home/End, and the frame's counts. Each frame is the layout cdkf report draws
// (report_scene.h), so a frame of the player and the static view of that frame are the same
// drawing. The page's URL fragment #f=FRAME opens that frame.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

namespace cdkf::client {

struct PlayerFrame {
  int frame = 0;
  std::string counts;     // DescribeCounts
  nlohmann::json layout;  // LayoutJson
};

// `plot_svg`: the empty plot the frames are drawn over (ScenePlot rendered), `ego_px` where its
// origin lies. `back`: the href of the report page.
std::string PlayerPage(const std::string& title, const std::string& plot_svg,
                       std::pair<double, double> ego_px, const std::vector<PlayerFrame>& frames,
                       const std::string& back);

}  // namespace cdkf::client
