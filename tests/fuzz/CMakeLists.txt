# libFuzzer targets with their seed corpora (corpus/<name>/). With COVPLAN_FUZZ (clang, the build
# under ASan/UBSan and the sources the targets drive instrumented for coverage: the top-level
# CMakeLists.txt, scripts/sanitize.sh) they are fuzzers; otherwise each is linked with
# replay_main.cc and ctest replays its corpus (fuzz_replay.<name>).

function(covplan_fuzz name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  if(COVPLAN_FUZZ)
    add_executable(${name}_fuzz ${name}_fuzz.cc)
    target_compile_options(${name}_fuzz PRIVATE -fsanitize=fuzzer-no-link)
    target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(${name}_fuzz ${name}_fuzz.cc replay_main.cc)
    add_test(NAME fuzz_replay.${name} COMMAND ${name}_fuzz ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    set_tests_properties(fuzz_replay.${name} PROPERTIES TIMEOUT 120)
  endif()
  target_include_directories(${name}_fuzz PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name}_fuzz PRIVATE COVPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(${name}_fuzz PRIVATE ${ARG_LIBS})
endfunction()

covplan_fuzz(geojson LIBS covplan::api)
covplan_fuzz(mesh_io LIBS covplan::mesh)
covplan_fuzz(density LIBS covplan::api covplan::density)
covplan_fuzz(http_request LIBS covplan::server spdlog::spdlog)
covplan_fuzz(drive_report LIBS covplan::server spdlog::spdlog)
covplan_fuzz(report_body LIBS covplan::server spdlog::spdlog nlohmann_json::nlohmann_json)
covplan_fuzz(drive_stream LIBS covplan::server spdlog::spdlog)
