// covplan-server's command line: every ServerConfig setting is a flag with an environment variable
// of the same name (--grpc-port and COVPLAN_GRPC_PORT); a flag wins over the variable. The
// binary's layer alone parses flags (CLI11 stays out of the libraries).
//
//   absl::StatusOr<std::optional<ServerConfig>> config = ParseServerConfig(argc, argv, std::cout);
#ifndef COVPLAN_SERVER_SERVER_FLAGS_H_
#define COVPLAN_SERVER_SERVER_FLAGS_H_

#include <optional>
#include <ostream>

#include "absl/status/statusor.h"
#include "covplan/server/config.h"

namespace covplan {

// nullopt with a message on `out` for --help; InvalidArgument naming the flag for bad values.
absl::StatusOr<std::optional<ServerConfig>> ParseServerConfig(int argc, const char* const* argv, std::ostream& out);

}  // namespace covplan

#endif  // COVPLAN_SERVER_SERVER_FLAGS_H_
