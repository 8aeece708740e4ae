# The storage port and its SQLite adapter. Migrations by PRAGMA user_version.
#
# The schema files schema/sql/<dialect>/NNN_name.sql are compiled in, in version order, so the library
# needs no files at run time. Versions must run 1, 2, 3, ... without gaps.
# cdkf_embed_migrations(DIALECT FUNCTION OUTPUT): schema/sql/DIALECT/NNN_name.sql compiled into
# OUTPUT as cdkf::storage::internal::FUNCTION(), a vector of {version, name, sql} in version order.
function(cdkf_embed_migrations dialect function output)
  file(GLOB files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/schema/sql/${dialect}/*.sql)
  list(SORT files)
  set(cpp "// Generated from schema/sql/${dialect}/*.sql by storage/CMakeLists.txt.\n")
  string(APPEND cpp "#include <vector>\n")
  string(APPEND cpp "namespace cdkf::storage::internal {\n")
  string(APPEND cpp "struct Migration { int version; const char* name; const char* sql; };\n")
  string(APPEND cpp "const std::vector<Migration>& ${function}() {\n")
  string(APPEND cpp "  static const std::vector<Migration> migrations = {\n")
  set(expected_version 1)
  foreach(file IN LISTS files)
    get_filename_component(name ${file} NAME)
    if(NOT name MATCHES "^([0-9][0-9][0-9])_[A-Za-z0-9_]+\\.sql$")
      message(FATAL_ERROR "schema/sql/${dialect}/${name}: migration files must be named NNN_name.sql")
    endif()
    string(REGEX REPLACE "^0+" "" version "${CMAKE_MATCH_1}")
    if(NOT version EQUAL expected_version)
      message(FATAL_ERROR "schema/sql/${dialect}/${name}: expected migration ${expected_version} next")
    endif()
    math(EXPR expected_version "${expected_version} + 1")
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${file})
    file(READ ${file} text)
    if(text MATCHES "\\)cdkfsql\"")
      message(FATAL_ERROR "schema/sql/${dialect}/${name}: contains the raw-string delimiter )cdkfsql\"")
    endif()
    string(APPEND cpp "      {${version}, \"${name}\", R\"cdkfsql(${text})cdkfsql\"},\n")
  endforeach()
  if(expected_version EQUAL 1)
    message(FATAL_ERROR "schema/sql/${dialect}: no migration files found")
  endif()
  string(APPEND cpp "  };\n  return migrations;\n}\n}  // namespace cdkf::storage::internal\n")
  file(GENERATE OUTPUT ${output} CONTENT "${cpp}")
endfunction()
cdkf_embed_migrations(sqlite EmbeddedMigrations ${CMAKE_CURRENT_BINARY_DIR}/migrations_generated.cpp)

find_package(SQLite3 REQUIRED)

# cdkf_store_port: the storage port (run_store.h: the RunStore interface and the row types),
# with no database behind it; what the service and the wire messages need. With it the
# encodings every store keeps a run in: its input, content-addressed (input_codec.h: zlib's
# deflate, OpenSSL's SHA-256), and its tracks (track_codec.h).
find_package(ZLIB REQUIRED)
find_package(OpenSSL REQUIRED)
add_library(cdkf_store_port
  src/run_store.cpp
  src/row_mapping.cpp         # the stores' shared row <-> struct mapping
  src/compact_bytes.cpp       # varints, short-decimal reals, deflate
  src/input_codec.cpp         # a batch's input: manifest and content-addressed parts
  src/legacy_frame_codec.cpp  # the input encoding of schema versions 2-7 (migration 008)
  src/track_codec.cpp)        # a batch's tracks of a sequence: one block
target_include_directories(cdkf_store_port PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cdkf_store_port PUBLIC cdkf_core PRIVATE ZLIB::ZLIB OpenSSL::Crypto)

# cdkf_storage: the SQLite implementation of the port (sqlite_run_store.h) and its WAL
# checkpointer.
add_library(cdkf_storage
  src/checkpointer.cpp
  src/database_lock.cpp
  src/writer_gate.cpp
  src/sqlite_run_store.cpp    # the connection: open, size limit, checkpoint
  src/sqlite_statement.cpp    # SQLite's C API as Status and RAII types
  src/sqlite_schema.cpp       # the migrations and the schema check of a reader's file
  src/sqlite_writes.cpp       # runs begun, changed and finished; batches committed
  src/sqlite_queries.cpp      # runs listed and read; batches, frames and tracks read
  ${CMAKE_CURRENT_BINARY_DIR}/migrations_generated.cpp
)
target_include_directories(cdkf_storage PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# SQLite is private: the public header only forward-declares sqlite3, so nothing above the
# adapter gets SQLite's include path.
target_link_libraries(cdkf_storage PUBLIC cdkf_store_port PRIVATE SQLite::SQLite3)

# cdkf_storage_pg: the PostgreSQL implementation of the port (postgres_run_store.h), built when
# libpq is installed (Debian: libpq-dev); its migrations are schema/sql/postgresql/.
find_package(PostgreSQL QUIET)
if(PostgreSQL_FOUND)
  cdkf_embed_migrations(postgresql EmbeddedPostgresMigrations
                        ${CMAKE_CURRENT_BINARY_DIR}/postgres_migrations_generated.cpp)
  add_library(cdkf_storage_pg src/postgres_run_store.cpp
              ${CMAKE_CURRENT_BINARY_DIR}/postgres_migrations_generated.cpp)
  target_include_directories(cdkf_storage_pg PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(cdkf_storage_pg PUBLIC cdkf_store_port PRIVATE PostgreSQL::PostgreSQL)
else()
  message(STATUS "libpq not found (apt-get install libpq-dev): no PostgreSQL run store")
endif()
