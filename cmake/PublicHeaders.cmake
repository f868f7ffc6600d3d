# Each library exposes only its own headers, so that the build refuses an include of a library a
# target does not link. The headers stay where they are in the source tree; a directory of the
# build tree of the library's own (include/<target>/) holds links to them under their include
# names, and that directory alone is the library's PUBLIC include path. A file that includes
# "covplan/<module>/x.h" of a library its target does not link (directly or through a PUBLIC
# dependency) fails to compile with "file not found".
#
#   covplan_public_header_dir(covplan_mesh covplan/mesh ${CMAKE_CURRENT_SOURCE_DIR}/include/covplan/mesh)
#   covplan_public_headers(covplan_store covplan/server include/covplan/server/store.h)

# Links the directory `source_dir` as <prefix> in `target`'s own include directory (every header
# of the directory, present and future).
function(covplan_public_header_dir target prefix source_dir)
  set(root ${CMAKE_BINARY_DIR}/include/${target})
  file(REMOVE_RECURSE ${root})
  get_filename_component(parent ${root}/${prefix} DIRECTORY)
  file(MAKE_DIRECTORY ${parent})
  file(CREATE_LINK ${source_dir} ${root}/${prefix} SYMBOLIC)
  get_target_property(type ${target} TYPE)
  if(type STREQUAL "INTERFACE_LIBRARY")
    target_include_directories(${target} INTERFACE ${root})
  else()
    target_include_directories(${target} PUBLIC ${root})
  endif()
endfunction()

# Links each header (paths relative to the current source directory) as <prefix>/<name> in
# `target`'s own include directory.
function(covplan_public_headers target prefix)
  set(root ${CMAKE_BINARY_DIR}/include/${target})
  file(REMOVE_RECURSE ${root})
  file(MAKE_DIRECTORY ${root}/${prefix})
  foreach(header ${ARGN})
    get_filename_component(name ${header} NAME)
    file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/${header} ${root}/${prefix}/${name} SYMBOLIC)
  endforeach()
  target_include_directories(${target} PUBLIC ${root})
endfunction()
