find_package(SQLite3 REQUIRED)  # a test edits the store's file as a crash or an operator would
include(GoogleTest)

pkg_check_modules(TEST_LIBPQ REQUIRED IMPORTED_TARGET libpq)  # the tests' PostgreSQL server (postgres_server.h)

add_library(covplan_testing STATIC testing/regions.cc testing/maps.cc testing/world_integration.cc
                                   testing/postgres_server.cc testing/store_sql.cc testing/child_process.cc
                                   testing/redis_server.cc testing/raw_http.cc)
target_include_directories(covplan_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(covplan_testing PUBLIC covplan::conformal covplan::density covplan::coverage GTest::gtest
                                      absl::statusor PRIVATE PkgConfig::TEST_LIBPQ SQLite::SQLite3 absl::strings)
target_compile_definitions(covplan_testing PUBLIC
  COVPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  COVPLAN_REFERENCE_DIR="${PROJECT_SOURCE_DIR}/tests/data/reference")

# The server's suites carry the label "server" (scripts/sanitize.sh runs them under TSan).
function(covplan_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE covplan_testing GTest::gtest_main ${ARG_LIBS})
  # A suite's files compile as one unit (CMake's unity build, up to 8 files a unit): each server
  # test file spent 12 of its 21 s in the same headers (gtest, gRPC, httplib, the server's), and
  # the three builds CI makes (release, ASan, TSan) compile every suite. Release on 2 cores: the
  # tests' compile time 564 -> 329 CPU-s, the whole build 1089 -> 865. A file's helpers in an
  # anonymous namespace therefore share a unit with its suite's other files: shared ones live in
  # testing/.
  set_target_properties(${name} PROPERTIES UNITY_BUILD ON)
  set(labels other)
  if(name MATCHES "^server_")
    set(labels server)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 LABELS ${labels})
endfunction()

covplan_test(geometry_test SOURCES core/geometry/region_test.cc core/geometry/geojson_test.cc
                                   core/geometry/similarity_test.cc core/geometry/polygon_paths_test.cc
                                   core/geometry/visibility_test.cc
                                   core/geometry/polyline_simplify_test.cc core/geometry/nearest_free_point_test.cc
                                   core/geometry/free_space_test.cc)
covplan_test(crs_test SOURCES core/crs/site_frame_test.cc LIBS covplan::crs)
covplan_test(mesh_test SOURCES core/mesh/tri_mesh_test.cc core/mesh/mesh_io_test.cc
                               core/mesh/mesher_test.cc core/mesh/point_locator_test.cc)
covplan_test(linalg_test SOURCES core/linalg/sparse_cholesky_test.cc)
covplan_test(conformal_test SOURCES core/conformal/annulus_map_test.cc
                                    core/conformal/modulus_test.cc core/conformal/beltrami_test.cc
                                    core/conformal/map_io_test.cc core/conformal/narrow_parts_test.cc
                                    core/conformal/slit_map_test.cc
                    LIBS nlohmann_json::nlohmann_json)
covplan_test(density_test SOURCES core/density/density_test.cc core/density/mass_elements_test.cc)
covplan_test(coverage_test SOURCES core/coverage/length_metric_test.cc core/coverage/pushed_mass_test.cc
                                   core/coverage/bar_dynamics_test.cc core/coverage/balanced_partition_test.cc
                                   core/coverage/sector_cost_test.cc core/coverage/sector_dynamics_test.cc
                                   core/coverage/planner_test.cc core/coverage/slit_plan_test.cc
                  LIBS covplan::coverage)
covplan_test(cli_test SOURCES client/cli_test.cc LIBS covplan_cli covplan::proto nlohmann_json::nlohmann_json)
target_compile_definitions(cli_test PRIVATE COVPLAN_CLI_PATH="$<TARGET_FILE:covplan>")
add_dependencies(cli_test covplan)
covplan_test(server_test SOURCES server/store_test.cc server/map_cache_test.cc server/redis_bus_test.cc
                 LIBS covplan::store covplan::map_cache covplan::redis_bus)
covplan_test(server_target_worker_test SOURCES server/target_worker_test.cc LIBS covplan::live)
covplan_test(server_e2e_test SOURCES server/grpc_api_test.cc server/sessions_test.cc server/http_test.cc
                                       server/session_pause_test.cc server/session_kinematics_test.cc
                                       server/session_report_test.cc
                                       server/fleet_test.cc server/resume_test.cc server/lonlat_test.cc
                                       server/shared_store_test.cc
                 LIBS covplan::server PkgConfig::HTTPLIB nlohmann_json::nlohmann_json SQLite::SQLite3)
# The same end-to-end suite with every test server's store in PostgreSQL (a real server the
# test process starts, testing/postgres_server.h), for what differs between the stores: records
# written, listed, paged and read back, restarts and resumes, stored updates, map builds and their
# locks. Left out: the test that holds the SQLite file's write lock from a second connection, the
# replicas' test (on PostgreSQL already), and the tests that read or write no record once their
# session or map is made (plans, streams, reports, limits, the web view's files): 87 s of the
# re-run's 149 s (2026-12-22). A new test runs on both stores unless it is named here.
set(covplan_store_agnostic
  FleetTest.* LonLatTest.* SessionsTest.AgentsDriveIntoADrivewayToTheWorkAtItsEnd
  SessionsTest.ASlowWatcherSkipsStaleFramesInsteadOfQueueing SessionsTest.WatchStreamsNumberedFullStateFramesAtTheRate
  SessionsTest.ReportsAreCheckedOneByOneAndTheStreamGoesOn SessionsTest.EveryAgentCanBeLostIncludingOneThatNeverReported
  SessionsTest.SilentAgentIsLostAndRejoins SessionsTest.StreamsCancelledWhileTheyOpenEndAndGiveTheirSlotsBack
  SessionsTest.ANewerDriveStreamTakesOver SessionsTest.SessionAndStreamCapsAnswerResourceExhausted
  GrpcApiTest.RequestsBeyondTheInFlightLimitAreRefused GrpcApiTest.PlanIsTheSameAsALocalPlan
  GrpcApiTest.StreamedPlanReportsTheBuildAndTheSearchThenThePlan GrpcApiTest.BadInputIsRefusedByName
  GrpcApiTest.OversizedRequestIsRefused GrpcApiTest.ReflectionListsTheServices GrpcApiTest.HealthIsServingUntilDrain
  GrpcApiTest.BuildProgressStreamsStagesThenTheSummary GrpcApiTest.MapMeshIsTheMapsMeshWithItsDistortion
  HttpTest.ServesTheWebViewWithEveryModuleItImports HttpTest.ErrorsHaveOneShapeAndNameTheField
  SessionPauseTest.PauseAndResumeOverRestNameABadAgent SessionPauseTest.ALostAgentIsShownWhereItWasLastKnown
  SessionKinematicsTest.* SessionReportTest.ReportsCarryTimeAndPoseAndALateOneIsRefusedByName
  SessionReportTest.DensityUpdatesAreBuiltBesideTheRunningSession)
list(JOIN covplan_store_agnostic ":" covplan_store_agnostic)
gtest_discover_tests(server_e2e_test TEST_SUFFIX .postgresql DISCOVERY_TIMEOUT 60
                     TEST_FILTER "-SessionsTest.AnUpdateTheStoreRefusesChangesNothing:SharedStoreTest.*:${covplan_store_agnostic}"
                     PROPERTIES ENVIRONMENT COVPLAN_TEST_STORE=postgresql TIMEOUT 300 LABELS server)
covplan_test(server_hostile_test SOURCES server/hostile_test.cc server/request_cost_test.cc
                                         server/descriptor_limit_test.cc server/rest_deadline_test.cc
                 LIBS covplan::server PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
covplan_test(server_security_test SOURCES server/security_test.cc server/tls_files_test.cc
                                         server/tenant_quotas_test.cc
                 LIBS covplan::server PkgConfig::HTTPLIB nlohmann_json::nlohmann_json OpenSSL::SSL OpenSSL::Crypto
                      spdlog::spdlog)
covplan_test(world_target_test SOURCES core/coverage/world_target_test.cc LIBS covplan::coverage)
covplan_test(live_coverage_test SOURCES core/coverage/live_coverage_test.cc core/coverage/setpoint_tracker_test.cc
                                        core/coverage/kinematic_limits_test.cc
                                        core/coverage/slit_live_test.cc
                 LIBS covplan::coverage)
covplan_test(server_binary_test SOURCES server/server_binary_test.cc
                 LIBS covplan::server covplan::server_flags PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
target_compile_definitions(server_binary_test PRIVATE COVPLAN_SERVER_PATH="$<TARGET_FILE:covplan-server>")
add_dependencies(server_binary_test covplan-server)
covplan_test(server_fault_test SOURCES server/fault_test.cc server/replicas_test.cc server/fleet_kinematics_test.cc
                 LIBS covplan::server PkgConfig::HTTPLIB nlohmann_json::nlohmann_json SQLite::SQLite3)
target_compile_definitions(server_fault_test PRIVATE COVPLAN_SERVER_PATH="$<TARGET_FILE:covplan-server>")
add_dependencies(server_fault_test covplan-server)
covplan_test(container_files_test SOURCES docker/container_files_test.cc LIBS covplan::server_flags)
target_compile_definitions(container_files_test PRIVATE COVPLAN_SERVER_PATH="$<TARGET_FILE:covplan-server>")
add_dependencies(container_files_test covplan-server)
covplan_test(remote_cli_test SOURCES client/remote_cli_test.cc
                 LIBS covplan_cli covplan::server nlohmann_json::nlohmann_json util)
target_compile_definitions(remote_cli_test PRIVATE COVPLAN_CLI_PATH="$<TARGET_FILE:covplan>")
add_dependencies(remote_cli_test covplan)
covplan_test(render_test SOURCES client/render_test.cc LIBS covplan_cli nlohmann_json::nlohmann_json)

covplan_test(examples_test SOURCES client/examples_test.cc LIBS covplan::server)
target_compile_definitions(examples_test PRIVATE COVPLAN_WATCH_EXAMPLE="$<TARGET_FILE:covplan_watch_example>")
add_dependencies(examples_test covplan_watch_example)
add_subdirectory(fuzz)

# The web view in a real browser: Debian's chromium driven by playwright-core (tests/browser,
# installed from npm by scripts/install-browser-deps.sh) against the covplan-server built here.
# Label "browser": the sanitizer runs leave it out (it tests the page, and the server's suites
# run there already).
find_program(COVPLAN_NODE node REQUIRED)
add_test(NAME web_view_browser_test
         COMMAND ${COVPLAN_NODE} --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR}/browser/web_view_test.mjs)
set_tests_properties(web_view_browser_test PROPERTIES
  ENVIRONMENT "COVPLAN_SERVER=$<TARGET_FILE:covplan-server>" TIMEOUT 600 LABELS browser)
