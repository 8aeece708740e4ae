# cdkf_server_lib: the tracking service's logic over the run store (the DDS front end comes with
# transport/).
# server/README.md draws its parts.
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenSSL REQUIRED)  # SHA-256 of the run credentials
add_library(cdkf_server_lib
  src/tracking_service.cpp   # the service: policy, and the parts wired together
  src/run_session.cpp        # one run: pipeline, counting, state, its two halves
  src/run_registry.cpp       # the runs in progress, their limits and the fairness at the limit
  src/rate_limiter.cpp       # token buckets: BeginRuns per client
  src/failure_ledger.cpp     # failures the store has not taken yet
  src/credential.cpp         # run credentials and their digests (ownership)
  src/frames.cpp             # ValidFrames: frames checked once
  src/evaluation.cpp         # per-frame counts and the run's evaluation
  src/input_fingerprint.cpp  # SHA-256 of what a run received: its evaluation's "input"
  src/serial_executor.cpp    # jobs in order per run, runs in parallel
  src/server_config.cpp      # the one server configuration
  src/server_host.cpp)       # the store opened as cdkf-server opens it
target_include_directories(cdkf_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cdkf_server_lib PUBLIC cdkf_dataset cdkf_store_port cdkf_storage Threads::Threads
                      nlohmann_json::nlohmann_json PRIVATE OpenSSL::Crypto)
if(TARGET cdkf_storage_pg)  # cdkf-server --store postgresql://...
  target_link_libraries(cdkf_server_lib PUBLIC cdkf_storage_pg)
  target_compile_definitions(cdkf_server_lib PRIVATE CDKF_HAVE_POSTGRES=1)
endif()

if(TARGET cdkf_transport)
  target_sources(cdkf_server_lib PRIVATE
    src/wire_adapter.cpp       # a wire FrameBatch into ValidFrames
    src/request_handlers.cpp   # one handler per request kind, on typed messages
    src/peer_check.cpp         # no second server with another database on the partition
    src/dds_frontend.cpp       # the DDS threads: requests, batches, workers, evaluator, committer
    src/dds_frontend_peers.cpp # which of several servers answers; another server's warning
    src/reply_writers.cpp)     # the reply writers, shared or one per client partition
  target_link_libraries(cdkf_server_lib PUBLIC cdkf_transport cdkf_protocol)
  find_package(CLI11 REQUIRED)
  find_package(Threads REQUIRED)
  find_package(nlohmann_json 3 REQUIRED)
  add_executable(cdkf-server main.cpp)
  target_link_libraries(cdkf-server PRIVATE cdkf_server_lib cdkf_version CLI11::CLI11 Threads::Threads
                        nlohmann_json::nlohmann_json)
endif()
