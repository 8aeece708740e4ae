# cdkf_dataset: file formats (AB3DMOT detections, KITTI tracking labels/results, seqmaps).
add_library(cdkf_dataset
  src/text_fields.cpp
  src/kitti_io.cpp
  src/dataset_stats.cpp
  src/det_math.cpp
  src/rng.cpp
  src/scene_sim.cpp
  src/scene_writer.cpp
)
target_include_directories(cdkf_dataset PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
find_package(nlohmann_json 3 REQUIRED)
target_link_libraries(cdkf_dataset PUBLIC cdkf_core PRIVATE nlohmann_json::nlohmann_json)
