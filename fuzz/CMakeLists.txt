# Fuzz targets (issue 7): one libFuzzer target per input surface, each fuzz/<name>_fuzz.cpp
# defining LLVMFuzzerTestOneInput, with seed inputs in corpus/<name>/ and the inputs of every
# crash found so far in regressions/<name>/.
#
# Always (any compiler, when CDKF_BUILD_TESTS): cdkf_fuzz_replay_<name>, the target linked with
# replay_main.cpp, and a ctest entry fuzz.<name> (label "fuzz") that replays the corpus and the
# regressions. With CDKF_FUZZ=ON (clang only; scripts/fuzz.sh): cdkf_fuzz_<name>, the libFuzzer
# binary, with the libraries it links built with ASan + UBSan and coverage instrumentation.
set(CDKF_FUZZ_TARGETS
  text_fields     # dataset/text_fields.h: Trim, SplitFields, ParseDouble, ParseIntegral
  seqmap          # dataset/kitti_io.h: ReadSeqmap
  detections      # dataset/kitti_io.h: ReadDetections, GroupByFrame
  tracking_file   # dataset/kitti_io.h: ReadTrackingFile, FormatResultLine round trip
  dataset_stats   # dataset/dataset_stats.h: a data-set folder through ComputeDatasetStats
  learned_kf      # dataset/learned_kf_io.h: ParseLearnedKf, WriteLearnedKf round trip
  config          # dataset/config.h: ParseConfig, ConfigToJson round trip
  frame_batch     # transport + server: FramesFromWire, SubmitBatch
  wire_body       # protocol/messages.h: every request and reply body, any nesting
  stored_input    # storage/input_codec.h, track_codec.h: what a store reads back
)
# frame_batch needs the DDS front end's conversion functions (built with cdkf_transport).
if(NOT TARGET cdkf_transport)
  list(REMOVE_ITEM CDKF_FUZZ_TARGETS frame_batch wire_body)
endif()

function(cdkf_fuzz_libs out name)
  if(name STREQUAL "frame_batch")
    set(${out} cdkf_server_lib cdkf_transport cdkf_storage PARENT_SCOPE)
  elseif(name STREQUAL "wire_body")
    set(${out} cdkf_protocol PARENT_SCOPE)
  elseif(name STREQUAL "stored_input")
    set(${out} cdkf_store_port PARENT_SCOPE)
  else()
    set(${out} cdkf_dataset PARENT_SCOPE)
  endif()
endfunction()

if(CDKF_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "CDKF_FUZZ=ON needs clang (libFuzzer): configure with "
                        "-DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # A UBSan finding aborts like an ASan one, so libFuzzer keeps the input.
  set(CDKF_SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  foreach(lib cdkf_core cdkf_dataset cdkf_storage cdkf_store_port cdkf_transport cdkf_protocol
          cdkf_server_lib)
    if(TARGET ${lib})
      target_compile_options(${lib} PRIVATE ${CDKF_SANITIZE} -fsanitize=fuzzer-no-link)
      target_link_options(${lib} INTERFACE ${CDKF_SANITIZE})
    endif()
  endforeach()
  foreach(name IN LISTS CDKF_FUZZ_TARGETS)
    cdkf_fuzz_libs(libs ${name})
    add_executable(cdkf_fuzz_${name} ${name}_fuzz.cpp)
    target_link_libraries(cdkf_fuzz_${name} PRIVATE ${libs})
    target_include_directories(cdkf_fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR}/storage/src)
    target_compile_options(cdkf_fuzz_${name} PRIVATE ${CDKF_SANITIZE} -fsanitize=fuzzer)
    target_link_options(cdkf_fuzz_${name} PRIVATE ${CDKF_SANITIZE} -fsanitize=fuzzer)
  endforeach()
  list(TRANSFORM CDKF_FUZZ_TARGETS PREPEND cdkf_fuzz_ OUTPUT_VARIABLE fuzzers)
  add_custom_target(cdkf_fuzzers DEPENDS ${fuzzers})
endif()

if(CDKF_BUILD_TESTS)
  foreach(name IN LISTS CDKF_FUZZ_TARGETS)
    cdkf_fuzz_libs(libs ${name})
    add_executable(cdkf_fuzz_replay_${name} ${name}_fuzz.cpp replay_main.cpp)
    target_link_libraries(cdkf_fuzz_replay_${name} PRIVATE ${libs})
    # stored_input deflates as the store does (storage/src/compact_bytes.h, internal).
    target_include_directories(cdkf_fuzz_replay_${name} PRIVATE ${PROJECT_SOURCE_DIR}/storage/src)
    if(CDKF_FUZZ)
      target_compile_options(cdkf_fuzz_replay_${name} PRIVATE ${CDKF_SANITIZE})
      target_link_options(cdkf_fuzz_replay_${name} PRIVATE ${CDKF_SANITIZE})
    endif()
    add_test(NAME fuzz.${name}
             COMMAND cdkf_fuzz_replay_${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
                     ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 120)
  endforeach()
  list(TRANSFORM CDKF_FUZZ_TARGETS PREPEND cdkf_fuzz_replay_ OUTPUT_VARIABLE replays)
  add_custom_target(cdkf_fuzz_replays DEPENDS ${replays})
endif()
