#include "cli.h"

#include <CLI/CLI.hpp>

#include "cli_command.h"
#include "remote_commands.h"

namespace covplan {

int ExitCodeFor(const absl::Status& status) {
  switch (status.code()) {
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kNotFound:
    case absl::StatusCode::kOutOfRange:
      return kExitUsage;
    default:
      return kExitFailure;
  }
}

int Fail(std::ostream& err, const absl::Status& status) {
  err << "covplan: error: " << status.message() << "\n";
  return ExitCodeFor(status);
}

int RunCli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  CLI::App app{"covplan: coverage plans for robot fleets in regions with an obstacle", "covplan"};
  app.require_subcommand(1);
  app.fallthrough();  // --server, --quiet also after the subcommand (inherited by every subcommand)
  app.set_version_flag("--version", "covplan 0.1.0");

  RemoteContext remote;
  app.add_option("--server", remote.server, "covplan-server address host:port (default: work locally)")
      ->envname("COVPLAN_SERVER");
  app.add_flag("--tls", remote.tls, "TLS to the server (verified with the system's CAs, or --ca)")
      ->envname("COVPLAN_TLS");
  app.add_option("--ca", remote.ca, "PEM file of the CA that signed the server's certificate (implies --tls)")
      ->envname("COVPLAN_CA")
      ->check(CLI::ExistingFile);
  app.add_option("--api-key", remote.api_key, "API key sent on every call (better: COVPLAN_API_KEY)")
      ->envname("COVPLAN_API_KEY");
  app.add_flag("--quiet,-q", remote.quiet, "No progress bar");

  std::vector<CliCommand> commands;
  AddLocalCommands(app, remote, &commands);
  AddRemoteCommands(app, remote, &commands);

  // CLI11 would only say "a subcommand is required"; name the unknown one instead.
  if (args.size() > 1 && !args[1].empty() && args[1][0] != '-') {
    try {
      app.get_subcommand(args[1]);
    } catch (const CLI::OptionNotFound&) {
      err << "covplan: error: unknown command '" << args[1] << "' (run with --help for the commands)\n";
      return kExitUsage;
    }
  }
  std::vector<std::string> reversed(args.rbegin(), args.rend() - (args.empty() ? 0 : 1));
  try {
    app.parse(reversed);
  } catch (const CLI::ParseError& e) {
    // --help and --version arrive as "errors" with exit code 0; CLI11 prints the right page.
    if (e.get_exit_code() == 0) return app.exit(e, out, err);
    err << "covplan: error: " << e.what() << " (run with --help for usage)\n";
    return kExitUsage;
  }
  for (const CliCommand& command : commands) {
    if (!command.app->parsed()) continue;
    if (command.needs_server && remote.server.empty()) {
      err << "covplan: error: --server: this command needs a server (--server host:port or COVPLAN_SERVER)\n";
      return kExitUsage;
    }
    return command.run(out, err);
  }
  return kExitUsage;
}

}  // namespace covplan
