# cdkf_server_lib: the tracking service's logic over the run store (the DDS front end comes with
# transport/).
add_library(cdkf_server_lib src/tracking_service.cpp)
target_include_directories(cdkf_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cdkf_server_lib PUBLIC cdkf_dataset cdkf_storage)
