# cdkf_transport: the Cyclone DDS adapter (C API wrapped in RAII; wire <-> C++ conversion).
#
# The wire types come from schema/idl/cdkf.idl through idlc; the generated C source compiles into
# this library and its header is private, as is Cyclone itself, so nothing above the adapter gets
# the DDS include path. The IDL needs idlc's case-sensitive mode (Frame has a field `frame`).
find_package(CycloneDDS REQUIRED)

idlc_generate(TARGET cdkf_idl FILES ${PROJECT_SOURCE_DIR}/schema/idl/cdkf.idl
  FEATURES case-sensitive)

add_library(cdkf_transport
  src/dds_participant.cpp  # domains, the configuration file, Entity, Participant, Wakeup
  src/dds_endpoints.cpp    # Writer and Reader
  src/dds_discovery.cpp    # Participant::Peers, SubscriptionWatcher
  src/dds_codec.cpp        # wire <-> C conversion of the samples
  src/dds_validation.cpp   # checks of a batch from the wire; client partitions
  src/dds_support.cpp)     # errors, deadlines, QoS, waitsets, GUIDs and partitions as text
target_include_directories(cdkf_transport PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cdkf_transport PUBLIC cdkf_core PRIVATE cdkf_idl CycloneDDS::ddsc)
# The loopback configuration used when neither DdsConfig::config_path nor CYCLONEDDS_URI is set.
target_compile_definitions(cdkf_transport PRIVATE
  CDKF_TRANSPORT_LOOPBACK_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/cyclonedds-loopback.xml")
