// The commands of the covplan command line (RunCli), each defined apart: its flags on the CLI11
// app, and what it runs once parsed. Local commands (map, plan, render) run here or against a
// server; the others need one (--server or COVPLAN_SERVER). Private to the covplan_cli target.
//
//   RemoteContext remote;   // filled by the global flags
//   std::vector<CliCommand> commands;
//   AddMapCommand(app, remote, &commands);
//   for (const CliCommand& c : commands) if (c.app->parsed()) return c.run(out, err);
#ifndef COVPLAN_CLIENT_CLI_COMMAND_H_
#define COVPLAN_CLIENT_CLI_COMMAND_H_

#include <functional>
#include <ostream>
#include <vector>

#include <CLI/CLI.hpp>

#include "remote_commands.h"

namespace covplan {

struct CliCommand {
  CLI::App* app;      // the (sub)command's own app: run when it was parsed
  bool needs_server;  // false: runs here without --server
  std::function<int(std::ostream& out, std::ostream& err)> run;
};

// `remote` holds the global flags (--server, --tls, --json, ...); it outlives the commands.
// map, plan, render: here, or on the server with --server.
void AddLocalCommands(CLI::App& app, RemoteContext& remote, std::vector<CliCommand>* commands);
// region, density, session, watch, drive: on the server.
void AddRemoteCommands(CLI::App& app, RemoteContext& remote, std::vector<CliCommand>* commands);

}  // namespace covplan

#endif  // COVPLAN_CLIENT_CLI_COMMAND_H_
