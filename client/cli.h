// The covplan command line, callable in-process so that tests can run it without a subprocess.
// Exit codes: 0 success, 1 runtime failure, 2 bad usage or bad input.
//
//   int code = RunCli({"covplan", "map", "yard.geojson", "--json"}, std::cout, std::cerr);
#ifndef COVPLAN_CLIENT_CLI_H_
#define COVPLAN_CLIENT_CLI_H_

#include <ostream>
#include <string>
#include <vector>

namespace covplan {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

int RunCli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace covplan

#endif  // COVPLAN_CLIENT_CLI_H_
