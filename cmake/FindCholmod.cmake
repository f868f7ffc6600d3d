# SuiteSparse 5.12 (Debian bookworm) ships no CMake package for CHOLMOD: find it by hand and
# expose an imported target covplan_cholmod::cholmod.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(SUITESPARSE_CONFIG_LIBRARY suitesparseconfig REQUIRED)
if(NOT TARGET covplan_cholmod::cholmod)
  add_library(covplan_cholmod::cholmod UNKNOWN IMPORTED)
  set_target_properties(covplan_cholmod::cholmod PROPERTIES
    IMPORTED_LOCATION "${CHOLMOD_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${CHOLMOD_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES "${SUITESPARSE_CONFIG_LIBRARY}")
endif()
message(STATUS "CHOLMOD: ${CHOLMOD_LIBRARY} (${CHOLMOD_INCLUDE_DIR})")
