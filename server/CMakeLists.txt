# The server: the embedded store, the map cache, the transport-free backend and sessions, the
# gRPC and REST faces, and the covplan-server executable.
find_package(SQLite3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)

# The store: one interface, the embedded SQLite backend and the PostgreSQL one (libpq).
# The PostgreSQL backend's parts (the connection, a statement, the pool, the schema; the store's
# records, maps and leases) compile as one unit (a unity group).
set(covplan_postgres_sources src/store/pg_connection.cc src/store/pg_statement.cc src/store/pg_pool.cc
    src/store/pg_schema.cc src/store/postgres_store.cc src/store/postgres_maps.cc src/store/postgres_leases.cc)
add_library(covplan_store src/store/store.cc src/store/sqlite_store.cc ${covplan_postgres_sources})
add_library(covplan::store ALIAS covplan_store)
set_target_properties(covplan_store PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
set_source_files_properties(${covplan_postgres_sources} PROPERTIES UNITY_GROUP postgres)
covplan_public_headers(covplan_store covplan/server include/covplan/server/store.h)
target_include_directories(covplan_store PRIVATE src/store)
target_link_libraries(covplan_store PUBLIC absl::status absl::statusor covplan::sync
                                    PRIVATE absl::strings SQLite::SQLite3 PkgConfig::LIBPQ)

# Publish/subscribe between replicas over Redis (hiredis, Debian's libhiredis-dev).
pkg_check_modules(HIREDIS REQUIRED IMPORTED_TARGET hiredis)
add_library(covplan_redis_bus src/relay/redis_bus.cc)
add_library(covplan::redis_bus ALIAS covplan_redis_bus)
covplan_public_headers(covplan_redis_bus covplan/server include/covplan/server/redis_bus.h)
target_link_libraries(covplan_redis_bus PUBLIC absl::statusor covplan::sync Threads::Threads
                                        PRIVATE absl::strings spdlog::spdlog PkgConfig::HIREDIS)

add_library(covplan_map_cache src/map_cache.cc)
add_library(covplan::map_cache ALIAS covplan_map_cache)
covplan_public_headers(covplan_map_cache covplan/server include/covplan/server/map_cache.h)
target_link_libraries(covplan_map_cache PUBLIC covplan::conformal covplan::sync Threads::Threads)

# The server's layers, bottom up; each exposes only its own headers, so the build refuses an
# include of a layer above (cmake/PublicHeaders.cmake):
#   covplan::server_base  the configuration's fields, metrics, threads, request context, mailboxes
#   covplan::catalog      regions, maps, densities and plans on proto messages (Backend)
#   covplan::live         a live session: its loop, reports, frames, target searches
#   covplan::placement    which replica runs which session: the manager, leases, take-over, relay
#   covplan::server       the transports (gRPC, REST) and their status tables, API keys
#   covplan-server        the binary: flags (server_flags.h) and signals
add_library(covplan_server_base src/config.cc src/metrics.cc src/request_context.cc src/thread_pool.cc src/untrusted_text.cc
                                src/tenant_quotas.cc)
add_library(covplan::server_base ALIAS covplan_server_base)
covplan_public_headers(covplan_server_base covplan/server
  include/covplan/server/config.h include/covplan/server/frame_sink.h include/covplan/server/latest_value_mailbox.h
  include/covplan/server/metrics.h include/covplan/server/request_context.h include/covplan/server/thread_pool.h
  include/covplan/server/untrusted_text.h include/covplan/server/tenant_quotas.h)
target_link_libraries(covplan_server_base PUBLIC absl::status absl::statusor covplan::sync Threads::Threads
                                          PRIVATE absl::strings)

add_library(covplan_catalog src/backend.cc)
add_library(covplan::catalog ALIAS covplan_catalog)
covplan_public_headers(covplan_catalog covplan/server include/covplan/server/backend.h)
target_link_libraries(covplan_catalog
  PUBLIC covplan::server_base covplan::store covplan::map_cache covplan::api covplan::coverage covplan::proto
  PRIVATE covplan::geometry spdlog::spdlog nlohmann_json::nlohmann_json absl::strings)

# A session's implementation, one file per concern (src/session.cc its start, src/session/ how it
# ends, its streams, reports, loop, updates and record), compiles as one unit (a unity group).
set(covplan_session_sources src/session.cc src/session/session_end.cc src/session/session_streams.cc
    src/session/session_reports.cc src/session/session_loop.cc src/session/session_update.cc
    src/session/session_record.cc)
add_library(covplan_live ${covplan_session_sources} src/session_spec.cc src/session_frame.cc src/report_inbox.cc
                         src/target_worker.cc)
add_library(covplan::live ALIAS covplan_live)
set_target_properties(covplan_live PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
set_source_files_properties(${covplan_session_sources} PROPERTIES UNITY_GROUP session)
target_include_directories(covplan_live PRIVATE src)
covplan_public_headers(covplan_live covplan/server
  include/covplan/server/live_session.h include/covplan/server/report_inbox.h include/covplan/server/session.h
  include/covplan/server/session_frame.h include/covplan/server/session_spec.h
  include/covplan/server/target_worker.h)
target_link_libraries(covplan_live PUBLIC covplan::catalog
                                   PRIVATE spdlog::spdlog nlohmann_json::nlohmann_json absl::strings)

# The manager's parts (its API in src/session_manager.cc; restore, leases and shutdown in
# src/placement/) compile as one unit (a unity group).
set(covplan_manager_sources src/session_manager.cc src/placement/session_restore.cc src/placement/session_leases.cc
    src/placement/session_shutdown.cc)
add_library(covplan_placement ${covplan_manager_sources} src/relay/session_relay.cc src/relay/relayed_session.cc)
add_library(covplan::placement ALIAS covplan_placement)
set_target_properties(covplan_placement PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
set_source_files_properties(${covplan_manager_sources} PROPERTIES UNITY_GROUP manager)
covplan_public_headers(covplan_placement covplan/server
  include/covplan/server/relayed_session.h include/covplan/server/session_manager.h
  include/covplan/server/session_relay.h)
target_link_libraries(covplan_placement PUBLIC covplan::live covplan::redis_bus
                                        PRIVATE spdlog::spdlog nlohmann_json::nlohmann_json absl::strings)

# HTTP/1.1 on Boost.Beast (header-only, Debian's libboost-dev), optionally over OpenSSL.
find_package(Boost 1.74 REQUIRED)
# The server (src/http_server.cc: accepting, starting, stopping), its state and connections
# (src/http/server_impl.h, connection.h), its route table and requests.
add_library(covplan_http_server src/http_server.cc src/http/route_table.cc src/http/http_request.cc)
add_library(covplan::http_server ALIAS covplan_http_server)
covplan_public_headers(covplan_http_server covplan/server include/covplan/server/http_server.h)
target_include_directories(covplan_http_server PRIVATE src)
target_link_libraries(covplan_http_server PUBLIC absl::statusor covplan::sync PRIVATE Boost::boost OpenSSL::SSL absl::strings Threads::Threads)

# The web view (web/): its files built into the binary as byte arrays.
file(GLOB COVPLAN_WEB_FILES RELATIVE ${PROJECT_SOURCE_DIR}/web CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/web/*.html ${PROJECT_SOURCE_DIR}/web/*.js ${PROJECT_SOURCE_DIR}/web/*.css
     ${PROJECT_SOURCE_DIR}/web/*.svg)
list(SORT COVPLAN_WEB_FILES)
list(TRANSFORM COVPLAN_WEB_FILES PREPEND ${PROJECT_SOURCE_DIR}/web/ OUTPUT_VARIABLE covplan_web_paths)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cc
  COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR}/web "-DFILES=${COVPLAN_WEB_FILES}"
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/web_assets.cc -P ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake
  DEPENDS ${covplan_web_paths} ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake
  COMMENT "Embedding the web view (${CMAKE_CURRENT_BINARY_DIR}/web_assets.cc)"
  VERBATIM)
add_library(covplan_web_assets ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cc)
add_library(covplan::web_assets ALIAS covplan_web_assets)
covplan_public_headers(covplan_web_assets covplan/server include/covplan/server/web_assets.h)

# The transports and the assembled server: the status tables (errors.h for HTTP, grpc_status.h)
# and the API keys are theirs.
# The gRPC face's parts (src/rpc/, one concept a file: the call's environment, the unary offload,
# the stream sink and reactors, a file per service) compile as one unit: each would otherwise parse
# gRPC's and the generated headers again (a unity group; a file with its own compile options, as
# a fuzzed one has, compiles alone).
set(covplan_rpc_sources src/grpc_services.cc src/rpc/call_env.cc src/rpc/watch_reactor.cc src/rpc/drive_reactor.cc
    src/rpc/regions_service.cc src/rpc/densities_service.cc src/rpc/plans_service.cc src/rpc/sessions_service.cc
    src/rpc/undecodable_request_interceptor.cc)
# The REST face's parts likewise (src/rest/: the route shape, the request's parameters, the event
# streams' sink and JSON cache, a file per resource's routes).
set(covplan_rest_sources src/http_service.cc src/rest/json_route.cc src/rest/request_params.cc
    src/rest/region_routes.cc src/rest/density_routes.cc src/rest/plan_routes.cc src/rest/session_routes.cc
    src/rest/session_events.cc src/rest/probe_routes.cc src/rest/web_routes.cc src/rest/browser_guard.cc)
add_library(covplan_server_lib ${covplan_rpc_sources} ${covplan_rest_sources} src/grpc_status.cc src/server.cc
                               src/reflection_v1.cc src/errors.cc src/api_keys.cc src/tls_files.cc
                               src/descriptor_limit.cc src/heavy_methods.cc)
add_library(covplan::server ALIAS covplan_server_lib)
set_target_properties(covplan_server_lib PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
set_source_files_properties(${covplan_rpc_sources} PROPERTIES UNITY_GROUP rpc)
set_source_files_properties(${covplan_rest_sources} PROPERTIES UNITY_GROUP rest)
target_include_directories(covplan_server_lib PRIVATE src)
covplan_public_headers(covplan_server_lib covplan/server
  include/covplan/server/api_keys.h include/covplan/server/errors.h include/covplan/server/guarded_call.h
  include/covplan/server/grpc_services.h include/covplan/server/grpc_status.h include/covplan/server/http_service.h
  include/covplan/server/reflection_v1.h include/covplan/server/server.h include/covplan/server/tls_files.h
  include/covplan/server/descriptor_limit.h include/covplan/server/heavy_methods.h)
target_link_libraries(covplan_server_lib
  PUBLIC covplan::placement gRPC::grpc++
  PRIVATE covplan::http_server covplan::web_assets gRPC::grpc++_reflection spdlog::spdlog nlohmann_json::nlohmann_json
          absl::strings OpenSSL::Crypto)

# The binary's layer: its flags (CLI11).
add_library(covplan_server_flags src/server_flags.cc)
add_library(covplan::server_flags ALIAS covplan_server_flags)
covplan_public_headers(covplan_server_flags covplan/server include/covplan/server/server_flags.h)
target_link_libraries(covplan_server_flags PUBLIC covplan::server_base PRIVATE CLI11::CLI11 absl::strings)

add_executable(covplan-server src/main.cc)
target_link_libraries(covplan-server PRIVATE covplan::server covplan::server_flags spdlog::spdlog absl::synchronization)
install(TARGETS covplan-server RUNTIME DESTINATION bin)

# What the fuzz targets drive (tests/fuzz): HTTP requests and a fleet's reports.
# The transports whole (no numerical loop runs in them).
covplan_fuzzed_sources(src/untrusted_text.cc)
covplan_fuzzed_target(covplan_http_server)
covplan_fuzzed_target(covplan_live)
covplan_fuzzed_target(covplan_server_lib)
