# Google Benchmark programs. Speed is measured here, never asserted in a test.
find_package(benchmark REQUIRED)

add_executable(cdkf_bench ab3dmot_bench.cpp geometry_bench.cpp)
target_link_libraries(cdkf_bench PRIVATE cdkf_dataset benchmark::benchmark benchmark::benchmark_main)
target_compile_definitions(cdkf_bench PRIVATE
  CDKF_SAMPLE_DIR="${PROJECT_SOURCE_DIR}/data/sample")
