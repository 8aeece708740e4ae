# Optional: the libtorch training program and its tests, built only when Torch is found. Nothing
# else links libtorch; the tracker runs the trained networks in Eigen (core/filter).
find_package(Torch QUIET)
if(NOT Torch_FOUND)
  message(STATUS "libtorch not found: cdkf-train and its tests are not built")
  return()
endif()
message(STATUS "libtorch found: building cdkf-train")
find_package(CLI11 REQUIRED)

add_library(cdkf_train_lib STATIC learned_kf_torch.cpp)
target_include_directories(cdkf_train_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cdkf_train_lib PUBLIC cdkf_dataset ${TORCH_LIBRARIES})
target_compile_options(cdkf_train_lib PUBLIC ${TORCH_CXX_FLAGS} -Wno-unused-parameter)

add_executable(cdkf-train train_main.cpp)
target_link_libraries(cdkf-train PRIVATE cdkf_train_lib CLI11::CLI11)

if(CDKF_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_executable(cdkf_training_tests learned_kf_torch_test.cpp)
  target_link_libraries(cdkf_training_tests PRIVATE cdkf_train_lib GTest::gtest GTest::gtest_main)
  gtest_discover_tests(cdkf_training_tests PROPERTIES LABELS training DISCOVERY_TIMEOUT 120)
endif()
