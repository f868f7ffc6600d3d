add_executable(map_bench map_bench.cc)
target_link_libraries(map_bench PRIVATE covplan::conformal covplan::linalg)
target_compile_definitions(map_bench PRIVATE
  COVPLAN_SHARED_REFERENCE_DIR="${PROJECT_SOURCE_DIR}/../shared/reference")
