# cdkf_support: code the tests and the benchmarks share (child processes, /proc readers, the
# service wired in process as cdkf-server wires it). Never linked into cdkf or cdkf-server.
find_package(Threads REQUIRED)
add_library(cdkf_support src/process.cpp src/proc.cpp src/in_process_server.cpp)
target_include_directories(cdkf_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cdkf_support PUBLIC cdkf_server_lib Threads::Threads)
