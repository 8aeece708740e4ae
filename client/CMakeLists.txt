# cdkf: the command-line client (CLI11).
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_library(cdkf_client_lib
  progress.cpp
  parallel.cpp
  eval_command.cpp
  track_command.cpp
  stats_command.cpp
  simulate_command.cpp
  rpc.cpp
  credentials.cpp
  service_commands.cpp
  gate_command.cpp
  svg_plot.cpp
  report_scene.cpp
  report_player.cpp
  report_plots.cpp
  report_run.cpp
  report_pages.cpp
  report_command.cpp
  fit_errors_command.cpp
  sweep_command.cpp
  confidence_report.cpp
  config_grid.cpp
  cv_command.cpp
  iso_time.cpp
  history.cpp
  history_commands.cpp
  compare_command.cpp
  source_commit.cpp
  fit_confidence_command.cpp
)
target_include_directories(cdkf_client_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cdkf_client_lib PUBLIC cdkf_core cdkf_dataset cdkf_transport cdkf_protocol cdkf_storage cdkf_version CLI11::CLI11
                      nlohmann_json::nlohmann_json)

add_executable(cdkf main.cpp)
target_link_libraries(cdkf PRIVATE cdkf_client_lib cdkf_version)
