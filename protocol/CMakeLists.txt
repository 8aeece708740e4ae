# cdkf_protocol: what cdkf-server and the cdkf client say to each other above the DDS transport:
# the typed request and reply messages with their one JSON codec (messages.h), the latency
# histograms of the status reply, and the wire frames built from a data set on disk (the frames
# `cdkf submit` sends, wire_frames.h), shared by the client and the service benchmark, and the
# history query over stored runs that the server and the client's --db share (run_query.h).
find_package(nlohmann_json 3 REQUIRED)
add_library(cdkf_protocol src/messages.cpp src/json_fields.cpp src/row_json.cpp src/latency_histogram.cpp src/wire_frames.cpp
            src/announcement.cpp src/server_probe.cpp src/run_query.cpp)
target_include_directories(cdkf_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cdkf_protocol PUBLIC cdkf_dataset cdkf_transport cdkf_store_port
                      nlohmann_json::nlohmann_json)
