add_library(covplan_cli STATIC cli.cc region_input.cc plan_command.cc progress.cc remote_commands.cc render.cc)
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
