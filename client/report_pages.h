// The pages cdkf report writes (report_command.cpp): a run's own page with its sequence
// players, and the page comparing several runs. Each page is self-contained HTML (inline CSS,
// SVG and script); every plot is also written as an .svg file beside it.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "cdkf/status.h"
#include "commands.h"
#include "report_run.h"

namespace cdkf::client::report {

// Where a page goes, and the plots it drew (id, svg).
struct Output {
  std::filesystem::path dir;
  std::vector<std::pair<std::string, std::string>> svgs;
};

// A run's page (index.html, summary.json, the .svg files, player-<seq>.html) in out->dir;
// `back`: the href of the comparison it belongs to, or "".
Status WriteRunPage(const ReportArgs& a, const ReportRun& run, const std::vector<FrameRef>& frames,
                    const std::string& title, const std::string& back, Output* out);
// The comparison of `runs` (index.html and its .svg files) in out->dir.
Status WriteComparePage(const ReportArgs& a, const std::vector<ReportRun>& runs,
                        const std::vector<FrameRef>& frames, const std::string& title, Output* out);
// A folder-safe form of a run's name.
std::string Slug(const std::string& s);

}  // namespace cdkf::client::report
