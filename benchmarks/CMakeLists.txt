# Google Benchmark programs. Speed is measured here, never asserted in a test.
find_package(benchmark REQUIRED)

add_executable(cdkf_bench ab3dmot_bench.cpp kernels_bench.cpp scaling_bench.cpp)
target_link_libraries(cdkf_bench PRIVATE cdkf_dataset benchmark::benchmark benchmark::benchmark_main)
target_compile_definitions(cdkf_bench PRIVATE
  CDKF_SAMPLE_DIR="${PROJECT_SOURCE_DIR}/data/sample"
  CDKF_CLI="$<TARGET_FILE:cdkf>")
add_dependencies(cdkf_bench cdkf)  # BM_TrackProcess runs it

# The service end to end (cdkf-server + cdkf client sessions on loopback) and the DDS, SQLite and
# tracking limits it is built from, measured in one run: a plain program (see service/main.cpp),
# one file per phase (service/phases.h), the tables and the JSON in service/report.cpp.
if(TARGET cdkf-server AND TARGET cdkf_support)
  add_executable(cdkf_service_bench
    service/main.cpp
    service/report.cpp
    service/stats.cpp
    service/payload.cpp
    service/clients.cpp
    service/echo.cpp
    service/tracking_phase.cpp
    service/in_process_phase.cpp
    service/sqlite_phase.cpp
    service/dds_phase.cpp
    service/service_phase.cpp
    service/scaling_phase.cpp)
  target_link_libraries(cdkf_service_bench PRIVATE cdkf_client_lib cdkf_server_lib cdkf_protocol
                        cdkf_support)
  target_compile_definitions(cdkf_service_bench PRIVATE
    CDKF_SAMPLE_DIR="${PROJECT_SOURCE_DIR}/data/sample"
    CDKF_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  add_dependencies(cdkf_service_bench cdkf-server)
endif()
