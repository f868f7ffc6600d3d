# Server-side libraries (no gRPC yet): the embedded store and the map cache.
find_package(SQLite3 REQUIRED)

add_library(covplan_store src/store.cc)
add_library(covplan::store ALIAS covplan_store)
target_include_directories(covplan_store PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(covplan_store PUBLIC absl::status absl::statusor PRIVATE absl::strings SQLite::SQLite3)

add_library(covplan_map_cache src/map_cache.cc)
add_library(covplan::map_cache ALIAS covplan_map_cache)
target_include_directories(covplan_map_cache PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(covplan_map_cache PUBLIC covplan::conformal Threads::Threads)
