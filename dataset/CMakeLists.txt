# cdkf_dataset: file formats (AB3DMOT detections, KITTI tracking labels/results, seqmaps,
# tracker configs), the scene generator and data-set statistics.

# The tracker presets configs/presets/<name>.json are compiled in (Table II order).
set(CDKF_PRESETS ab3dmot tracker-only dbscan graph-dbscan cdkf-paper cdkf cascade-fixed cascade)
set(presets_cpp "// Generated from configs/presets/*.json by dataset/CMakeLists.txt.\n")
string(APPEND presets_cpp "#include <string>\n#include <utility>\n#include <vector>\n")
string(APPEND presets_cpp "namespace cdkf::dataset {\n")
string(APPEND presets_cpp "const std::vector<std::pair<std::string, std::string>>& EmbeddedPresets() {\n")
string(APPEND presets_cpp "  static const std::vector<std::pair<std::string, std::string>> presets = {\n")
foreach(name IN LISTS CDKF_PRESETS)
  set(file ${PROJECT_SOURCE_DIR}/configs/presets/${name}.json)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${file})
  file(READ ${file} text)
  string(APPEND presets_cpp "      {\"${name}\", R\"cdkfjson(${text})cdkfjson\"},\n")
endforeach()
string(APPEND presets_cpp "  };\n  return presets;\n}\n")
# Appends `const std::string& FUNCTION()` returning the bytes of models/FILE (empty when the
# file is missing) to presets_cpp.
function(cdkf_embed_bytes function file)
  set(path ${PROJECT_SOURCE_DIR}/models/${file})
  set(hex "")
  set(size 0)
  if(EXISTS ${path})
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${path})
    file(READ ${path} hex HEX)
    file(SIZE ${path} size)
    string(REGEX REPLACE "([0-9a-f][0-9a-f])" "\\\\x\\1" hex "${hex}")
  endif()
  string(APPEND presets_cpp "const std::string& ${function}() {\n")
  string(APPEND presets_cpp "  static const std::string bytes(\"${hex}\", ${size});\n")
  string(APPEND presets_cpp "  return bytes;\n}\n")
  set(presets_cpp "${presets_cpp}" PARENT_SCOPE)
endfunction()
# The shipped learned-filter weights, and the noise-aware ones (the gain also takes the error
# model's sigma), as bytes.
cdkf_embed_bytes(EmbeddedLearnedKf learned_kf.bin)
cdkf_embed_bytes(EmbeddedLearnedKfNoise learned_kf_noise.bin)
# Appends `const std::string& FUNCTION()` returning the text of models/FILE (empty when the
# file is missing) to presets_cpp.
function(cdkf_embed_text function file)
  set(path ${PROJECT_SOURCE_DIR}/models/${file})
  set(text "")
  if(EXISTS ${path})
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${path})
    file(READ ${path} text)
  endif()
  string(APPEND presets_cpp "const std::string& ${function}() {\n")
  string(APPEND presets_cpp "  static const std::string text(R\"cdkfjson(${text})cdkfjson\");\n")
  string(APPEND presets_cpp "  return text;\n}\n")
  set(presets_cpp "${presets_cpp}" PARENT_SCOPE)
endfunction()
# The shipped detection error model and track confidence model, as text.
cdkf_embed_text(EmbeddedErrorModel error_model.json)
cdkf_embed_text(EmbeddedTrackConfidence track_confidence.json)
string(APPEND presets_cpp "}  // namespace cdkf::dataset\n")
file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/presets_generated.cpp CONTENT "${presets_cpp}")

add_library(cdkf_dataset
  src/text_fields.cpp
  src/kitti_io.cpp
  src/agent_delay.cpp     # an agent's detections delayed by whole frames (cdkf track --agent-delay)
  src/dataset_stats.cpp
  src/det_math.cpp
  src/rng.cpp
  src/scene_sim.cpp       # the generator's public pieces and its run
  src/scene_layout.cpp    # the road layouts
  src/scene_traffic.cpp   # cars placed, planned, moved and brought back
  src/scene_observe.cpp   # agent poses, occlusion, detections and labels
  src/scene_writer.cpp
  src/config.cpp
  src/config_params.cpp
  src/learned_kf_io.cpp
  src/error_model_io.cpp
  src/track_confidence_io.cpp
  src/eval_json.cpp
  src/bounded_json.cpp
  src/paired_bootstrap.cpp
  src/evaluated_data.cpp
  src/sha256.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/presets_generated.cpp
)
target_include_directories(cdkf_dataset PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
find_package(nlohmann_json 3 REQUIRED)
# OpenSSL's libcrypto: SHA-256 of the weights files a configuration uses (sha256.h).
find_package(OpenSSL REQUIRED)
target_link_libraries(cdkf_dataset PUBLIC cdkf_core nlohmann_json::nlohmann_json
                      PRIVATE OpenSSL::Crypto)
