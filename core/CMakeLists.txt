# One library per module. Public headers expose std, Abseil status and Eigen types only; CGAL and
# CHOLMOD stay in the .cc files.
function(covplan_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(covplan_${name} ${ARG_SOURCES})
  add_library(covplan::${name} ALIAS covplan_${name})
  # Its own public headers only, and its own private ones (core/src/<name>/*.h as "<name>/x.h").
  covplan_public_header_dir(covplan_${name} covplan/${name} ${CMAKE_CURRENT_SOURCE_DIR}/include/covplan/${name})
  set(private ${CMAKE_BINARY_DIR}/private/covplan_${name})
  file(REMOVE_RECURSE ${private})
  file(MAKE_DIRECTORY ${private})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/${name})
    file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/src/${name} ${private}/${name} SYMBOLIC)
  endif()
  target_include_directories(covplan_${name} PRIVATE ${private})
  target_link_libraries(covplan_${name} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE})
endfunction()

# The project's annotated mutex (header only; see covplan/sync/mutex.h).
add_library(covplan_sync INTERFACE)
add_library(covplan::sync ALIAS covplan_sync)
covplan_public_header_dir(covplan_sync covplan/sync ${CMAKE_CURRENT_SOURCE_DIR}/include/covplan/sync)
target_link_libraries(covplan_sync INTERFACE absl::base Threads::Threads)

covplan_module(geometry
  SOURCES src/geometry/region.cc src/geometry/obstacle_union.cc src/geometry/geojson.cc src/geometry/similarity.cc
          src/geometry/polygon_paths.cc src/geometry/visibility.cc
          src/geometry/polyline_simplify.cc src/geometry/nearest_free_point.cc src/geometry/free_space.cc
  PUBLIC Eigen3::Eigen absl::status absl::statusor
  PRIVATE nlohmann_json::nlohmann_json CGAL::CGAL)

# Input coordinate systems and the local metric frame (PROJ stays in the .cc).
covplan_module(crs
  SOURCES src/crs/site_frame.cc
  PUBLIC Eigen3::Eigen absl::status absl::statusor
  PRIVATE PROJ::proj absl::strings covplan::sync)

covplan_module(mesh
  SOURCES src/mesh/tri_mesh.cc src/mesh/mesh_io.cc src/mesh/mesher.cc src/mesh/point_locator.cc
  PUBLIC covplan::geometry Eigen3::Eigen absl::status absl::statusor
  PRIVATE CGAL::CGAL)

covplan_module(linalg
  SOURCES src/linalg/sparse_cholesky.cc
  PUBLIC Eigen3::Eigen absl::status absl::statusor
  PRIVATE covplan_cholmod::cholmod ${CMAKE_DL_LIBS})

covplan_module(conformal
  SOURCES src/conformal/cotan_laplacian.cc src/conformal/beltrami.cc src/conformal/annulus_map.cc
          src/conformal/map_io.cc src/conformal/narrow_parts.cc
  PUBLIC covplan::mesh covplan::geometry covplan::linalg Eigen3::Eigen absl::status absl::statusor
  PRIVATE Threads::Threads)

covplan_module(density
  SOURCES src/density/density.cc src/density/mass_elements.cc
  PUBLIC covplan::mesh Eigen3::Eigen absl::status absl::statusor
  PRIVATE nlohmann_json::nlohmann_json)

covplan_module(coverage
  SOURCES src/coverage/length_metric.cc src/coverage/pushed_mass.cc src/coverage/sector_quadrature.cc
          src/coverage/sector_cost.cc src/coverage/bar_dynamics.cc src/coverage/balanced_partition.cc
          src/coverage/sector_dynamics.cc src/coverage/fleet_start.cc src/coverage/lloyd_dynamics.cc
          src/coverage/bar_preimage.cc src/coverage/coverage_model.cc src/coverage/coverage_cost.cc
          src/coverage/plan_setup.cc src/coverage/path_recorder.cc src/coverage/computed_search.cc
          src/coverage/literal_search.cc src/coverage/sectorial_plan.cc src/coverage/voronoi_plan.cc
          src/coverage/planner.cc src/coverage/live_coverage.cc src/coverage/setpoint_tracker.cc
          src/coverage/world_target.cc src/coverage/world_approach.cc src/coverage/live_targets.cc
          src/coverage/kinematic_limits.cc
  PUBLIC covplan::conformal covplan::density covplan::geometry covplan::mesh Eigen3::Eigen
         absl::status absl::statusor
  PRIVATE Threads::Threads)

# What the fuzz targets drive (tests/fuzz): region, GeoJSON, CRS, density and mesh file parsing.
covplan_fuzzed_sources(src/geometry/region.cc src/geometry/obstacle_union.cc src/geometry/geojson.cc src/crs/site_frame.cc src/density/density.cc
                       src/mesh/mesh_io.cc)

# CGAL's arrangements (the Boolean operations of obstacle_union.cc) cast their DCEL's base faces to
# the arrangement's derived Face type, which adds no member: UB by the letter and CGAL's design, and
# UBSan's vptr check aborts on it. That one check is off for that one file; every other check of
# -fsanitize=undefined stays on there, and vptr stays on everywhere else. (A no-op without UBSan.)
set_property(SOURCE src/geometry/obstacle_union.cc APPEND PROPERTY COMPILE_OPTIONS -fno-sanitize=vptr)
