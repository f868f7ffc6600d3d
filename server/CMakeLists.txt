# The server: the embedded store, the map cache, the transport-free backend and sessions, the
# gRPC and REST faces, and the covplan-server executable.
find_package(SQLite3 REQUIRED)

add_library(covplan_store src/store.cc)
add_library(covplan::store ALIAS covplan_store)
target_include_directories(covplan_store PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(covplan_store PUBLIC absl::status absl::statusor PRIVATE absl::strings SQLite::SQLite3)

add_library(covplan_map_cache src/map_cache.cc)
add_library(covplan::map_cache ALIAS covplan_map_cache)
target_include_directories(covplan_map_cache PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(covplan_map_cache PUBLIC covplan::conformal Threads::Threads)

# Between the API's messages and the core's types (shared with the CLI).
add_library(covplan_api src/convert.cc src/region_record.cc src/input_coordinates.cc)
add_library(covplan::api ALIAS covplan_api)
target_include_directories(covplan_api PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(covplan_api PUBLIC covplan::coverage covplan::crs covplan::proto
                                  PRIVATE covplan::geometry OpenSSL::Crypto absl::strings nlohmann_json::nlohmann_json)

# Regions, maps, densities, plans and live sessions on proto messages; no transport.
add_library(covplan_service
  src/backend.cc src/config.cc src/errors.cc src/metrics.cc src/session.cc src/thread_pool.cc
  src/session_spec.cc src/session_frame.cc src/session_manager.cc src/report_inbox.cc src/untrusted_text.cc src/api_keys.cc)
add_library(covplan::service ALIAS covplan_service)
target_include_directories(covplan_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(covplan_service
  PUBLIC covplan::store covplan::map_cache covplan::api covplan::coverage covplan::proto absl::statusor
  PRIVATE covplan::geometry spdlog::spdlog nlohmann_json::nlohmann_json CLI11::CLI11 absl::strings OpenSSL::Crypto)

# HTTP/1.1 on Boost.Beast (header-only, Debian's libboost-dev), optionally over OpenSSL.
find_package(Boost 1.74 REQUIRED)
add_library(covplan_http_server src/http_server.cc)
add_library(covplan::http_server ALIAS covplan_http_server)
target_include_directories(covplan_http_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(covplan_http_server PUBLIC absl::statusor PRIVATE Boost::boost OpenSSL::SSL absl::strings Threads::Threads)

# The transports and the assembled server.
add_library(covplan_server_lib src/grpc_services.cc src/grpc_status.cc src/http_service.cc src/server.cc src/reflection_v1.cc)
add_library(covplan::server ALIAS covplan_server_lib)
target_include_directories(covplan_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(covplan_server_lib
  PUBLIC covplan::service gRPC::grpc++
  PRIVATE covplan::http_server gRPC::grpc++_reflection spdlog::spdlog nlohmann_json::nlohmann_json absl::strings)

add_executable(covplan-server src/main.cc)
target_link_libraries(covplan-server PRIVATE covplan::server spdlog::spdlog)
install(TARGETS covplan-server RUNTIME DESTINATION bin)
