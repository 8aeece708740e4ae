# cdkf_protocol: what goes on the wire built from a data set on disk (the frames `cdkf submit`
# sends), shared by the client and the service benchmark.
add_library(cdkf_protocol src/wire_frames.cpp)
target_include_directories(cdkf_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cdkf_protocol PUBLIC cdkf_dataset cdkf_transport)
