# Tests mirror the source folders. Every *_test.cpp in a folder joins that folder's test program,
# and each GoogleTest case becomes one ctest entry labelled with the folder name, so
# `ctest -L core` (or dataset, client, conformance) runs a slice.
find_package(GTest REQUIRED)
include(GoogleTest)

function(cdkf_test_program name label)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${label}/*_test.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(${name} ${sources})
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    CDKF_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    CDKF_SAMPLE_DIR="${PROJECT_SOURCE_DIR}/data/sample"
    CDKF_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  # The run credentials `cdkf submit` keeps go to the build folder, not to the user's home.
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60
                       ENVIRONMENT "CDKF_CREDENTIALS=${CMAKE_BINARY_DIR}/test-credentials")
endfunction()

cdkf_test_program(cdkf_core_tests core cdkf_core)
cdkf_test_program(cdkf_dataset_tests dataset cdkf_dataset)
find_package(SQLite3 REQUIRED)
cdkf_test_program(cdkf_storage_tests storage cdkf_storage SQLite::SQLite3)
if(TARGET cdkf_storage_pg)
  target_link_libraries(cdkf_storage_tests PRIVATE cdkf_storage_pg)
  target_compile_definitions(cdkf_storage_tests PRIVATE CDKF_HAVE_POSTGRES=1)
endif()
cdkf_test_program(cdkf_transport_tests transport cdkf_transport)
cdkf_test_program(cdkf_server_tests server cdkf_server_lib SQLite::SQLite3)
# The server's internal parts (server/src: the registry's fairness rule, the rate limiter).
target_include_directories(cdkf_server_tests PRIVATE ${PROJECT_SOURCE_DIR}/server/src)
cdkf_test_program(cdkf_protocol_tests protocol cdkf_protocol)
cdkf_test_program(cdkf_client_tests client cdkf_client_lib cdkf_server_lib cdkf_support
                  cdkf_version SQLite::SQLite3)
# tests/client/hostile_participant_test.cpp speaks DDS as an attacker would: Cyclone's C API and
# idlc's C types of the wire (cdkf_idl), not the project's transport.
if(TARGET cdkf_client_tests)
  find_package(CycloneDDS REQUIRED)
  target_link_libraries(cdkf_client_tests PRIVATE cdkf_idl CycloneDDS::ddsc)
endif()
if(TARGET cdkf_storage_pg AND TARGET cdkf_client_tests)
  target_compile_definitions(cdkf_client_tests PRIVATE CDKF_HAVE_POSTGRES=1)
endif()
# A hostile participant written with Cyclone's C API against the real programs (issue 29): the
# generated wire types (cdkf_idl) and Cyclone itself, which the project's own code keeps inside
# transport/.
if(TARGET cdkf_client_lib AND TARGET cdkf_support)
  find_package(CycloneDDS REQUIRED)
  cdkf_test_program(cdkf_hostile_tests hostile cdkf_client_lib cdkf_server_lib cdkf_support
                    cdkf_version SQLite::SQLite3 cdkf_idl CycloneDDS::ddsc)
endif()
# A hostile participant as a process of its own (a flood of BeginRuns, a run of a thousand
# detections a frame): driven by tests/client/hostile_load_test.cpp, and by hand to measure.
if(TARGET cdkf_client_tests)
  add_executable(cdkf_hostile_peer client/hostile_peer.cpp)
  target_link_libraries(cdkf_hostile_peer PRIVATE cdkf_client_lib)
  add_dependencies(cdkf_client_tests cdkf_hostile_peer)
endif()
cdkf_test_program(cdkf_conformance_tests conformance cdkf_dataset)
cdkf_test_program(cdkf_security_tests security cdkf_client_lib cdkf_server_lib)

# The Docker image's scripts, run without Docker (tests/docker/docker_scripts_test.sh).
add_test(NAME DockerScripts.WithoutDocker
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/docker/docker_scripts_test.sh
                 ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(DockerScripts.WithoutDocker PROPERTIES LABELS docker TIMEOUT 300)
# The image built and run for real where Docker can run (tests/docker/docker_image_test.sh):
# exit 77 (skipped, with the reason) elsewhere. Alone, so that its build does not slow the
# timing-sensitive tests; a cold build takes about 15 minutes on 2 cores.
add_test(NAME DockerImage.BuiltAndRun
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/docker/docker_image_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(DockerImage.BuiltAndRun PROPERTIES LABELS docker TIMEOUT 2700
                     SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)

# The map (ARCHITECTURE.md): every #include of the tree follows its table of what each folder may
# include, and the checker finds a planted violation of each kind (scripts/check_layering.py).
if(EXISTS /usr/bin/python3)
  add_test(NAME Architecture.IncludesFollowTheMap
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/check_layering.py
                   ${PROJECT_SOURCE_DIR})
  add_test(NAME Architecture.TheCheckerFindsEachKindOfViolation
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/check_layering.py --self-test)
  set_tests_properties(Architecture.IncludesFollowTheMap
                       Architecture.TheCheckerFindsEachKindOfViolation PROPERTIES LABELS architecture)
else()
  message(STATUS "/usr/bin/python3 not found: the include map test (ARCHITECTURE.md) is not run")
endif()

# The Python package (python/): each tests/python/test_*.py file is one ctest entry run by pytest
# with Debian's interpreter, the package imported from build/python.
if(TARGET _cdkf)
  file(GLOB cdkf_python_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/test_*.py)
  foreach(test_file ${cdkf_python_tests})
    get_filename_component(test_name ${test_file} NAME_WE)
    add_test(NAME Python.${test_name}
             COMMAND ${CDKF_PYTHON} -m pytest -q -rs -p no:cacheprovider ${test_file}
             WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python)
    set_tests_properties(Python.${test_name} PROPERTIES LABELS python TIMEOUT 900 ENVIRONMENT
      "PYTHONPATH=${CMAKE_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1;CDKF_BIN_DIR=${CMAKE_RUNTIME_OUTPUT_DIRECTORY};CDKF_SAMPLE_DIR=${PROJECT_SOURCE_DIR}/data/sample;CDKF_BUILD_DIR=${CMAKE_BINARY_DIR};MPLBACKEND=Agg")
  endforeach()
endif()
