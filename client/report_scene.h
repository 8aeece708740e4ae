// The bird's-eye view of one frame, as cdkf report draws it: what each box is (ground truth
// tracked, missed or ignored; a track that is a true positive, a false positive, an ID switch,
// ignored or under the best-MOTA threshold, by the evaluator's own final pass:
// eval::EvaluateWithMarks), each agent's detections and the pipeline's representatives, laid out
// in pixels with the track ids placed so that no two labels overlap and none leaves the plot
// area (a leader line where a label sits away from its box, left out where no place is free).
//
// One layout serves both outputs: the static SVG (SceneSvg) and the sequence player's frames
// (LayoutJson, drawn by the player's script with the same styles, StylesJson). Pure: no I/O.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cdkf/geometry/box.h"
#include "svg_plot.h"

namespace cdkf::client {

// What a drawn box is. The order is the drawing order's within a layer and the legend's.
enum class Look : int {
  kGtTracked,      // ground truth matched by a track
  kGtMissed,       // ground truth no track matched: a false negative
  kGtIgnored,      // ground truth the evaluator ignores (a neighbouring class, occluded)
  kGtUnmarked,     // ground truth of a frame drawn without marks
  kTrackTp,        // a track matched to ground truth
  kTrackIdSwitch,  // a match the evaluator counts as an ID switch
  kTrackFp,        // a track matched to nothing: a false positive
  kTrackIgnored,   // a track the evaluator ignores
  kTrackBelow,     // a track whose mean score is under the best-MOTA threshold
  kTrackUnmarked,  // a track of a frame drawn without ground truth
  kRepresentative,
  kDetection,  // an agent's detection (SceneBox::agent)
  kCount
};

struct SceneBox {
  Look look = Look::kTrackUnmarked;
  Box3D box;
  int agent = -1;    // kDetection: the agent's index
  int id = -1;       // the track or ground-truth id
  int matched = -1;  // the id it matched (a track's ground truth, a ground truth's track), or -1
  double score = 0;  // tracks, detections and representatives
};

struct FrameScene {
  std::string sequence;
  int frame = 0;
  std::vector<SceneBox> boxes;
  std::vector<std::string> agents;  // names of the agents whose detections are drawn
  bool has_ground_truth = false;
  bool has_representatives = false;
};

// The counts a frame's caption and the player show.
struct SceneCounts {
  int ground_truth = 0, missed = 0, tracks = 0, true_positives = 0, false_positives = 0,
      id_switches = 0, representatives = 0;
  std::vector<int> detections;  // per agent
};
SceneCounts CountScene(const FrameScene& scene);
// "12 ground truth (2 missed), 11 tracks (1 false positive, 1 ID switch), ..." for a caption.
std::string DescribeCounts(const SceneCounts& c, const FrameScene& scene);

// Data limits (x forward, z left, metres) of one or several scenes: every drawn corner and the
// ego origin, with a 4 m margin.
struct ViewBox {
  double x0 = -10, x1 = 10, z0 = -10, z1 = 10;
};
ViewBox ExtentOf(const std::vector<const FrameScene*>& scenes);

// An empty plot of `view` (frame, axes, titles, legend of every look in `scene`'s kinds), sized
// so that metres are square: what SceneSvg draws into and the player draws its frames over.
SvgPlot ScenePlot(const std::string& id, const std::string& title, const ViewBox& view,
                  const FrameScene& legend_of);

// The layout of a scene on `plot`, in pixels.
struct Drawn {
  Look look;
  int agent = -1;
  std::vector<SvgPlot::Point> corners;  // the footprint
  SvgPlot::Point centre, front;         // the heading segment (tracks), centre markers
  std::string tooltip;
};
struct DrawnLabel {
  std::string text;
  Look look;
  SvgPlot::Point at;    // baseline start
  bool leader = false;  // a line from the label to its box
  SvgPlot::Point leader_from, leader_to;
  PixelRect box;  // the room it takes (TextBox)
};
struct Layout {
  std::vector<Drawn> shapes;  // in drawing order
  std::vector<DrawnLabel> labels;
  int labels_left_out = 0;  // ids with no free place (in their box's tooltip still)
};
Layout LayOut(const FrameScene& scene, const SvgPlot& plot);

// The static view: `plot` (ScenePlot) with the layout drawn into it.
std::string SceneSvg(SvgPlot plot, const Layout& layout);

// The player's record of a frame: {"s": [[look, agent, "x,y x,y ...", cx, cy, fx, fy, tip]],
// "l": [[text, look, x, y, leader(0/1), x1, y1, x2, y2]], "o": left out}, pixels as in SceneSvg.
nlohmann::json LayoutJson(const Layout& layout);
// Each look's stroke, width, fill, opacity, dash, marker (for the player's script), indexed by
// Look, and the agents' colours and shapes.
nlohmann::json StylesJson();

}  // namespace cdkf::client
