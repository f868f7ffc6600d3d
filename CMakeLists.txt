cmake_minimum_required(VERSION 3.25)
project(covplan VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(COVPLAN_BUILD_TESTS "Build the GoogleTest suites" ON)
option(COVPLAN_BUILD_BENCH "Build the benchmarks" ON)

# CGAL must not take over the build type or pull in Qt.
set(CGAL_DO_NOT_WARN_ABOUT_CMAKE_BUILD_TYPE TRUE)
find_package(CGAL REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(absl REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
include(cmake/FindCholmod.cmake)
include(cmake/PublicHeaders.cmake)
find_package(Threads REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(spdlog REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(PROJ CONFIG REQUIRED)  # Debian libproj-dev: target PROJ::proj
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
# GCC 12 reports -Wrestrict inside libstdc++'s std::string on correct code (GCC PR 105329).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options(-Wno-restrict)
endif()
# Lock discipline the compiler checks: ABSL_GUARDED_BY and friends (clang only).
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  add_compile_options(-Wthread-safety)
endif()
option(COVPLAN_WERROR "Treat warnings as errors (CI)" OFF)
# Fuzzing (scripts/sanitize.sh, clang): the fuzz targets link libFuzzer, and only the sources they
# drive (the parsers and validators of regions, densities and meshes, the API's conversions, the
# HTTP and report paths: covplan_fuzzed_sources in each directory) get its coverage
# instrumentation. On the whole build it made the numerical suites under ASan 2.7 times slower
# (SectorDynamics.AgentsReachTheirCentroidsAndStayInTheAnnulus: 81.6 s against 30.4 s).
# Within those sources, the inline functions of the libraries they instantiate (Eigen, the
# standard library, Abseil, protobuf, JSON, Boost) are left out by their mangled names
# (cmake/fuzz_coverage_ignorelist.txt): the linker keeps one copy of each for the whole binary,
# and kept the instrumented one for the core's loops too; a plan of 2 agents on 1,000 vertices took
# 78 s in the HTTP fuzz target so, 15.8 s with them left out (0.18 s in release).
option(COVPLAN_FUZZ "Link the fuzz targets with libFuzzer and instrument what they drive (clang)" OFF)
set(covplan_fuzz_options
    -fsanitize=fuzzer-no-link -fsanitize-coverage-ignorelist=${PROJECT_SOURCE_DIR}/cmake/fuzz_coverage_ignorelist.txt)
function(covplan_fuzzed_sources)
  if(COVPLAN_FUZZ)
    set_source_files_properties(${ARGN} PROPERTIES COMPILE_OPTIONS "${covplan_fuzz_options}")
  endif()
endfunction()
# A whole target's sources (one with unity groups: a source with options of its own would leave
# its group and compile alone).
function(covplan_fuzzed_target target)
  if(COVPLAN_FUZZ)
    target_compile_options(${target} PRIVATE ${covplan_fuzz_options})
  endif()
endfunction()
if(COVPLAN_WERROR)
  add_compile_options(-Werror)
endif()

add_subdirectory(core)
add_subdirectory(proto)
add_subdirectory(api)
add_subdirectory(server)
add_subdirectory(client)

if(COVPLAN_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(COVPLAN_BUILD_BENCH)
  add_subdirectory(bench)
endif()
