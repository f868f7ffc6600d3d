// The covplan command line, callable in-process so that tests can run it without a subprocess.
// Exit codes: 0 success, 1 runtime failure, 2 bad usage or bad input.
//
//   int code = RunCli({"covplan", "map", "yard.geojson", "--json"}, std::cout, std::cerr);
#ifndef COVPLAN_CLIENT_CLI_H_
#define COVPLAN_CLIENT_CLI_H_

#include <ostream>
#include <string>
#include <vector>

#include "absl/status/status.h"

namespace covplan {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

// Every status code that means "the input was wrong" (InvalidArgument, NotFound, OutOfRange)
// maps to kExitUsage, the rest to kExitFailure: the CLI's one place for status -> exit code.
int ExitCodeFor(const absl::Status& status);
// Prints "covplan: error: <message>" as one line and returns ExitCodeFor(status).
int Fail(std::ostream& err, const absl::Status& status);

int RunCli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace covplan

#endif  // COVPLAN_CLIENT_CLI_H_
