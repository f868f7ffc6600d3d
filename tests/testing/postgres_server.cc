#include "testing/postgres_server.h"

#include "testing/child_process.h"

#include <fcntl.h>
#include <libpq-fe.h>
#include <netinet/in.h>
#include <pwd.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"

namespace covplan::testing {
namespace {

// The newest /usr/lib/postgresql/<version>/bin holding a postgres binary.
std::string FindBinaries() {
  std::string best;
  int best_version = -1;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/usr/lib/postgresql", ec)) {
    const std::string bin = entry.path().string() + "/bin";
    if (!std::filesystem::exists(bin + "/postgres")) continue;
    const int version = std::atoi(entry.path().filename().c_str());
    if (version > best_version) {
      best_version = version;
      best = bin;
    }
  }
  return best;
}

struct ConnDeleter {
  void operator()(PGconn* c) const { PQfinish(c); }
};
struct ResultDeleter {
  void operator()(PGresult* r) const { PQclear(r); }
};

absl::StatusOr<std::string> RunSql(int port, const std::string& database, const std::string& sql) {
  const std::string conninfo =
      absl::StrCat("host=127.0.0.1 port=", port, " user=covplan dbname=", database, " connect_timeout=10");
  std::unique_ptr<PGconn, ConnDeleter> c(PQconnectdb(conninfo.c_str()));
  if (PQstatus(c.get()) != CONNECTION_OK) {
    return absl::UnavailableError(absl::StrCat("postgres: connect: ", PQerrorMessage(c.get())));
  }
  PQsetNoticeProcessor(
      c.get(), [](void*, const char*) {}, nullptr);
  std::unique_ptr<PGresult, ResultDeleter> r(PQexec(c.get(), sql.c_str()));
  const ExecStatusType status = PQresultStatus(r.get());
  if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK) {
    return absl::InternalError(absl::StrCat("postgres: ", sql, ": ", PQresultErrorMessage(r.get())));
  }
  if (PQntuples(r.get()) == 0 || PQnfields(r.get()) == 0) return std::string();
  return std::string(PQgetvalue(r.get(), 0, 0));
}

}  // namespace

std::string DatabaseNameFor(const std::string& data_dir) {
  std::string base = std::filesystem::path(data_dir).filename().string();
  std::string name = "t_";
  for (const char ch : base) {
    const char lower = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    name += std::isalnum(static_cast<unsigned char>(lower)) ? lower : '_';
  }
  return name.substr(0, 63);
}

absl::StatusOr<std::unique_ptr<PostgresServer>> PostgresServer::Start() {
  std::unique_ptr<PostgresServer> pg(new PostgresServer());
  pg->bin_ = FindBinaries();
  if (pg->bin_.empty()) {
    return absl::FailedPreconditionError(
        "no PostgreSQL server under /usr/lib/postgresql/*/bin (scripts/install-deps.sh installs postgresql)");
  }
  pg->uid_ = ::getuid();
  pg->gid_ = ::getgid();
  if (pg->uid_ == 0) {
    const passwd* user = ::getpwnam("postgres");
    if (user == nullptr) return absl::FailedPreconditionError("running as root and there is no user postgres");
    pg->uid_ = user->pw_uid;
    pg->gid_ = user->pw_gid;
  }
  std::string pattern = ::testing::TempDir() + "/covplan_pg_XXXXXX";
  if (::mkdtemp(pattern.data()) == nullptr) return absl::InternalError("mkdtemp failed");
  pg->dir_ = pattern;
  if (::chown(pg->dir_.c_str(), pg->uid_, pg->gid_) != 0) return absl::InternalError("chown of the cluster failed");
  const std::string data = pg->dir_ + "/data";
  const pid_t initdb = SpawnChild(
      {pg->bin_ + "/initdb", "-D", data, "-A", "trust", "-U", "covplan", "-E", "UTF8", "--locale=C", "--no-sync"},
      pg->uid_, pg->gid_, pg->dir_ + "/initdb.log", SIGQUIT);
  int status = 0;
  if (::waitpid(initdb, &status, 0) != initdb || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    return absl::InternalError(absl::StrCat("initdb failed: ", FileTail(pg->dir_ + "/initdb.log")));
  }
  // A free port can be taken between the probe and the server's bind: try a few.
  absl::Status launched;
  for (int attempt = 0; attempt < 3; ++attempt) {
    pg->port_ = FreeLoopbackPort();
    launched = pg->Launch();
    if (launched.ok()) return pg;
  }
  return launched;
}

absl::Status PostgresServer::Launch() {
  const std::string log = dir_ + "/server.log";
  // fsync off: a test's cluster is thrown away, and durability against a machine crash is not
  // what the tests measure (a killed server process loses nothing either way).
  pid_ = SpawnChild({bin_ + "/postgres", "-D", dir_ + "/data", "-p", std::to_string(port_), "-k", dir_, "-c",
                     "listen_addresses=127.0.0.1", "-c", "fsync=off", "-c", "full_page_writes=off", "-c",
                     "max_connections=200", "-c", "shared_buffers=32MB"},
                    uid_, gid_, log, SIGQUIT);  // SIGQUIT: PostgreSQL's immediate shutdown
  const std::string conninfo = absl::StrCat("host=127.0.0.1 port=", port_, " user=covplan dbname=postgres");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < deadline) {
    if (PQping(conninfo.c_str()) == PQPING_OK) return absl::OkStatus();
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return absl::UnavailableError(absl::StrCat("postgres exited: ", FileTail(log)));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ::kill(pid_, SIGQUIT);
  ::waitpid(pid_, nullptr, 0);
  pid_ = -1;
  return absl::UnavailableError(absl::StrCat("postgres did not come up within 30 s: ", FileTail(log)));
}

absl::Status PostgresServer::Stop() {
  if (pid_ < 0) return absl::OkStatus();
  ::kill(pid_, SIGINT);  // fast shutdown: connections closed, a clean checkpoint
  ::waitpid(pid_, nullptr, 0);
  pid_ = -1;
  return absl::OkStatus();
}

namespace {

// The postmaster `root` and its children (the backends, the checkpointer, ...), from /proc.
std::vector<pid_t> ClusterProcesses(pid_t root) {
  std::vector<pid_t> pids = {root};
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream in(entry.path() / "stat");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t close = text.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream fields(text.substr(close + 2));
    std::string state;
    pid_t parent = 0;
    if (fields >> state >> parent && parent == root) pids.push_back(static_cast<pid_t>(std::stoi(name)));
  }
  return pids;
}

}  // namespace

absl::Status PostgresServer::Pause() {
  if (pid_ < 0) return absl::FailedPreconditionError("the server is stopped");
  for (pid_t p : ClusterProcesses(pid_)) ::kill(p, SIGSTOP);
  return absl::OkStatus();
}

absl::Status PostgresServer::Resume() {
  if (pid_ < 0) return absl::FailedPreconditionError("the server is stopped");
  for (pid_t p : ClusterProcesses(pid_)) ::kill(p, SIGCONT);
  return absl::OkStatus();
}

absl::Status PostgresServer::Restart() {
  if (absl::Status s = Stop(); !s.ok()) return s;
  return Launch();
}

PostgresServer::~PostgresServer() {
  if (pid_ > 0) {
    ::kill(pid_, SIGQUIT);
    ::waitpid(pid_, nullptr, 0);
  }
  std::error_code ec;
  if (!dir_.empty()) std::filesystem::remove_all(dir_, ec);
}

absl::StatusOr<std::string> PostgresServer::Database(const std::string& name) {
  absl::StatusOr<std::string> exists =
      RunSql(port_, "postgres", absl::StrCat("SELECT 1 FROM pg_database WHERE datname = '", name, "'"));
  if (!exists.ok()) return exists.status();
  if (exists->empty()) {
    if (absl::StatusOr<std::string> r = RunSql(port_, "postgres", absl::StrCat("CREATE DATABASE ", name)); !r.ok()) {
      return r.status();
    }
  }
  return absl::StrCat("postgresql://covplan@127.0.0.1:", port_, "/", name);
}

absl::Status PostgresServer::DropDatabase(const std::string& name) {
  absl::StatusOr<std::string> r =
      RunSql(port_, "postgres", absl::StrCat("DROP DATABASE IF EXISTS ", name, " WITH (FORCE)"));
  return r.ok() ? absl::OkStatus() : r.status();
}

absl::StatusOr<std::string> PostgresServer::Query(const std::string& name, const std::string& sql) {
  return RunSql(port_, name, sql);
}

PostgresServer& SharedPostgres() { return SharedServer<PostgresServer>("PostgreSQL"); }

}  // namespace covplan::testing
