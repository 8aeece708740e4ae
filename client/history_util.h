// What the history commands share (history_commands.cpp: runs, summary, show, tracks, export,
// tag, delete; compare_command.cpp: compare): reading a run's evaluation document and the options
// they all take.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <string>

#include "cdkf/protocol/messages.h"
#include "cdkf/storage/run_store.h"
#include "commands.h"

namespace cdkf::client {

// The object under `key` of `j`; an empty one for anything else.
const nlohmann::json& Part(const nlohmann::json& j, const std::string& key);

// Why a run's evaluation has no metrics ("" when it has them): not finished, aborted, failed,
// not evaluated.
std::string NoMetrics(const nlohmann::json& evaluation);

// "run 7 'name'", the name printed escaped (printable.h).
std::string RunLabel(const storage::RunRow& run);

// --json, --credentials and the DDS options of every history command, and --db for those that
// only read.
void AddHistoryOptions(CLI::App* cmd, ServiceArgs& a, bool reads);

// cdkf compare (compare_command.cpp), registered by RegisterHistory.
void RegisterCompare(CLI::App& app, ServiceArgs& a, int& exit_code);

}  // namespace cdkf::client
