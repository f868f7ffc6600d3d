# Between the API's messages (covplan.v1, proto/) and the core's types: the conversions, region
# records and input coordinates that the CLI and the server share. No transport.
add_library(covplan_api src/convert.cc src/region_record.cc src/input_coordinates.cc)
add_library(covplan::api ALIAS covplan_api)
covplan_public_header_dir(covplan_api covplan/api ${CMAKE_CURRENT_SOURCE_DIR}/include/covplan/api)
target_link_libraries(covplan_api PUBLIC covplan::coverage covplan::crs covplan::proto absl::status absl::statusor
                                  PRIVATE covplan::geometry OpenSSL::Crypto absl::strings nlohmann_json::nlohmann_json)
covplan_fuzzed_sources(src/convert.cc src/region_record.cc src/input_coordinates.cc)  # tests/fuzz
