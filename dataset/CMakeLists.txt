# cdkf_dataset: file formats (AB3DMOT detections, KITTI tracking labels/results, seqmaps).
add_library(cdkf_dataset
  src/text_fields.cpp
  src/kitti_io.cpp
)
target_include_directories(cdkf_dataset PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cdkf_dataset PUBLIC cdkf_core)
