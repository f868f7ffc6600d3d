// A real PostgreSQL server for tests: Debian's postgres binaries (/usr/lib/postgresql/<v>/bin),
// a cluster made by initdb in a fresh temporary directory, the server on a free loopback port.
// It stops (immediate shutdown) and its directory goes when the object is destroyed, and the
// server stops by itself if the test process dies (a parent-death signal). As root, which initdb
// refuses, the server runs as the user `postgres`.
//
//   PostgresServer& pg = SharedPostgres();            // one per test process, started on first use
//   absl::StatusOr<std::string> url = pg.Database("t_regions");  // created when missing
//   ServerConfig c = ...; c.store = *url;
#ifndef COVPLAN_TESTS_TESTING_POSTGRES_SERVER_H_
#define COVPLAN_TESTS_TESTING_POSTGRES_SERVER_H_

#include <sys/types.h>

#include <memory>
#include <string>

#include "absl/status/statusor.h"

namespace covplan::testing {

class PostgresServer {
 public:
  // Unavailable (with the server's log) when it does not come up within 30 s.
  static absl::StatusOr<std::unique_ptr<PostgresServer>> Start();
  ~PostgresServer();
  PostgresServer(const PostgresServer&) = delete;
  PostgresServer& operator=(const PostgresServer&) = delete;

  // postgresql://covplan@127.0.0.1:<port>/<name> for database `name` (lower-case letters, digits
  // and '_'), created when missing.
  absl::StatusOr<std::string> Database(const std::string& name);
  // Drops the database when present (a test's fresh start).
  absl::Status DropDatabase(const std::string& name);
  // Runs `sql` on database `name`; the first column of the first row as text ("" for none).
  absl::StatusOr<std::string> Query(const std::string& name, const std::string& sql);

  // A fast shutdown (connections closed), and the same cluster started again on the same port.
  absl::Status Stop();
  absl::Status Restart();
  // Stops (SIGSTOP) and continues (SIGCONT) the postmaster and every process of it: a database
  // that hangs with its connections open, as a stalled disk or a frozen VM does.
  absl::Status Pause();
  absl::Status Resume();

  int port() const { return port_; }

 private:
  PostgresServer() = default;
  absl::Status Launch();
  std::string bin_;  // the directory of initdb and postgres
  std::string dir_;  // the cluster and its socket
  int port_ = 0;
  pid_t pid_ = -1;  // the postmaster, -1 when stopped
  uid_t uid_ = 0;   // whom the server runs as
  gid_t gid_ = 0;
};

// The test process's server, started on first use; a failed start fails the calling test.
PostgresServer& SharedPostgres();

// A database name for a test's data directory: its last component, made a valid name.
std::string DatabaseNameFor(const std::string& data_dir);

}  // namespace covplan::testing

#endif  // COVPLAN_TESTS_TESTING_POSTGRES_SERVER_H_
