# cdkf_core: the algorithm library. Eigen and the standard library only: no DDS, SQLite, files,
# clocks or logging. Nothing here gets an include path to an adapter's dependency.
add_library(cdkf_core
  src/status.cpp
  src/geometry/box.cpp
  src/geometry/iou.cpp
  src/geometry/ciou.cpp
  src/geometry/grid_index.cpp
  src/cluster/dbscan.cpp
  src/smoothing/haar_wavelet.cpp
  src/fusion/graph_laplacian.cpp
  src/fusion/error_model.cpp
  src/assoc/hungarian.cpp
  src/assoc/munkres.cpp
  src/assoc/sparse_assignment.cpp
  src/eval/tracking_eval.cpp               # the evaluation's entry points and recall sweep
  src/eval/tracking_eval_prepare.cpp       # boxes filtered by class, gated pairs, trajectories
  src/eval/tracking_eval_pass.cpp          # one pass at a score threshold, one frame of it
  src/eval/tracking_eval_trajectories.cpp  # MT/PT/ML, ID switches, fragmentations of a pass
  src/eval/tracking_eval_marks.cpp         # the final pass's marks of every box
  src/eval/coverage.cpp
  src/eval/trackeval.cpp
  src/tracker/ab3dmot.cpp
  src/tracker/track_motion.cpp
  src/tracker/cdkf_pipeline.cpp
  src/tracker/latency_compensation.cpp
  src/tracker/track_confidence.cpp
  src/filter/learned_kf.cpp
)
target_include_directories(cdkf_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# core/src: private headers of the library (workspace_access.h).
target_include_directories(cdkf_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(cdkf_core PUBLIC Eigen3::Eigen)
