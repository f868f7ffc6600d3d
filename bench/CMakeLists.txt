add_executable(map_bench map_bench.cc)
target_link_libraries(map_bench PRIVATE covplan::conformal covplan::linalg)
target_compile_definitions(map_bench PRIVATE
  COVPLAN_REFERENCE_DIR="${PROJECT_SOURCE_DIR}/tests/data/reference")

add_executable(plan_bench plan_bench.cc)
target_link_libraries(plan_bench PRIVATE covplan::coverage covplan::geometry covplan::mesh)
target_compile_definitions(plan_bench PRIVATE COVPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(load_bench load_bench.cc)
target_link_libraries(load_bench PRIVATE covplan::proto gRPC::grpc++ Threads::Threads)
target_compile_definitions(load_bench PRIVATE COVPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                              COVPLAN_SERVER_PATH="$<TARGET_FILE:covplan-server>")
add_dependencies(load_bench covplan-server)
if(COVPLAN_BUILD_TESTS)
  # The replicas' scenario starts PostgreSQL and Redis as the tests do (tests/testing).
  target_link_libraries(load_bench PRIVATE covplan_testing)
  target_compile_definitions(load_bench PRIVATE COVPLAN_BENCH_REPLICAS=1)
endif()

# The REST probes' latency beside 1,000 held event streams and 100 slow clients (in-process server).
add_executable(probe_bench probe_bench.cc ${PROJECT_SOURCE_DIR}/tests/testing/raw_http.cc)  # the tests' raw HTTP
target_include_directories(probe_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(probe_bench PRIVATE covplan::server spdlog::spdlog)
target_compile_definitions(probe_bench PRIVATE COVPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The map of sites with several obstacles (examples/warehouse.geojson, examples/campus.geojson).
add_executable(slit_map_bench slit_map_bench.cc)
target_link_libraries(slit_map_bench PRIVATE covplan::conformal covplan::geometry)
target_compile_definitions(slit_map_bench PRIVATE COVPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
