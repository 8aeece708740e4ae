# cdkf_server_lib: the tracking service's logic over the run store (the DDS front end comes with
# transport/).
add_library(cdkf_server_lib src/tracking_service.cpp src/frame_codec.cpp src/latency_histogram.cpp
            src/server_config.cpp src/server_host.cpp)
target_include_directories(cdkf_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cdkf_server_lib PUBLIC cdkf_dataset cdkf_storage)

if(TARGET cdkf_transport)
  target_sources(cdkf_server_lib PRIVATE src/dds_frontend.cpp)
  target_link_libraries(cdkf_server_lib PUBLIC cdkf_transport)
  find_package(CLI11 REQUIRED)
  find_package(Threads REQUIRED)
  find_package(nlohmann_json 3 REQUIRED)
  add_executable(cdkf-server main.cpp)
  target_link_libraries(cdkf-server PRIVATE cdkf_server_lib cdkf_version CLI11::CLI11 Threads::Threads
                        nlohmann_json::nlohmann_json)
endif()
