# The remote commands (remote_commands.h), one file per resource under remote/ with what they
# share (remote/remote_call.h), compile as one unit (a unity group: each parses gRPC's headers).
set(covplan_remote_sources remote/remote_call.cc remote/region_commands.cc remote/density_commands.cc
    remote/remote_plan.cc remote/session_commands.cc remote/stream_commands.cc)
# The command line (cli.cc) and its commands' definitions (cli_command.h: here or on a server),
# one unit too (each parses CLI11).
set(covplan_cli_sources cli.cc local_commands.cc server_commands.cc)
add_library(covplan_cli STATIC ${covplan_cli_sources} map_command.cc region_input.cc plan_command.cc progress.cc
                               render.cc ${covplan_remote_sources})
set_target_properties(covplan_cli PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
set_source_files_properties(${covplan_remote_sources} PROPERTIES UNITY_GROUP remote)
set_source_files_properties(${covplan_cli_sources} PROPERTIES UNITY_GROUP cli)
target_include_directories(covplan_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# PNG output: librsvg rasterises the SVG figures (real SVG rendering, text included).
pkg_check_modules(RSVG REQUIRED IMPORTED_TARGET librsvg-2.0 cairo)
target_link_libraries(covplan_cli
  PUBLIC covplan::conformal covplan::coverage covplan::crs nlohmann_json::nlohmann_json
  PRIVATE CLI11::CLI11 covplan::api covplan::proto gRPC::grpc++ PkgConfig::RSVG)

add_executable(covplan main.cc)
target_link_libraries(covplan PRIVATE covplan_cli)
install(TARGETS covplan RUNTIME DESTINATION bin)

# Client examples written from the proto alone (tested in tests/client/examples_test.cc).
add_executable(covplan_watch_example examples/cpp/watch_session.cc)
target_link_libraries(covplan_watch_example PRIVATE covplan::proto gRPC::grpc++)
