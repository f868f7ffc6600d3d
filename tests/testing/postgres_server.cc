#include "testing/postgres_server.h"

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

int FreePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof(addr);
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0) {
    port = ntohs(addr.sin_port);
  }
  ::close(fd);
  return port;
}

std::string Tail(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  const std::string s = text.str();
  return s.size() > 2000 ? s.substr(s.size() - 2000) : s;
}

// fork + exec of argv as (uid, gid), output to `log`. With `die_with_parent`, the child gets
// SIGQUIT (PostgreSQL's immediate shutdown) when the test process dies. Everything the child
// does before exec is async-signal-safe: the test process has threads.
pid_t Spawn(const std::vector<std::string>& argv, uid_t uid, gid_t gid, const std::string& log, bool die_with_parent) {
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  if (fd >= 0) {
    ::dup2(fd, 1);
    ::dup2(fd, 2);
  }
  if (::getuid() == 0) {
    if (::setgid(gid) != 0 || ::setuid(uid) != 0) ::_exit(126);
  }
  // After setuid, which clears a parent-death signal set before it.
  if (die_with_parent && (::prctl(PR_SET_PDEATHSIG, SIGQUIT) != 0 || ::getppid() != parent)) ::_exit(125);
  ::execv(args[0], args.data());
  ::_exit(127);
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
  const pid_t initdb =
      Spawn({pg->bin_ + "/initdb", "-D", data, "-A", "trust", "-U", "covplan", "-E", "UTF8", "--locale=C", "--no-sync"},
            pg->uid_, pg->gid_, pg->dir_ + "/initdb.log", true);
  int status = 0;
  if (::waitpid(initdb, &status, 0) != initdb || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    return absl::InternalError(absl::StrCat("initdb failed: ", Tail(pg->dir_ + "/initdb.log")));
  }
  // A free port can be taken between the probe and the server's bind: try a few.
  absl::Status launched;
  for (int attempt = 0; attempt < 3; ++attempt) {
    pg->port_ = FreePort();
    launched = pg->Launch();
    if (launched.ok()) return pg;
  }
  return launched;
}

absl::Status PostgresServer::Launch() {
  const std::string log = dir_ + "/server.log";
  // fsync off: a test's cluster is thrown away, and durability against a machine crash is not
  // what the tests measure (a killed server process loses nothing either way).
  pid_ = Spawn({bin_ + "/postgres", "-D", dir_ + "/data", "-p", std::to_string(port_), "-k", dir_, "-c",
                "listen_addresses=127.0.0.1", "-c", "fsync=off", "-c", "full_page_writes=off", "-c",
                "max_connections=200", "-c", "shared_buffers=32MB"},
               uid_, gid_, log, true);
  const std::string conninfo = absl::StrCat("host=127.0.0.1 port=", port_, " user=covplan dbname=postgres");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < deadline) {
    if (PQping(conninfo.c_str()) == PQPING_OK) return absl::OkStatus();
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return absl::UnavailableError(absl::StrCat("postgres exited: ", Tail(log)));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ::kill(pid_, SIGQUIT);
  ::waitpid(pid_, nullptr, 0);
  pid_ = -1;
  return absl::UnavailableError(absl::StrCat("postgres did not come up within 30 s: ", Tail(log)));
}

absl::Status PostgresServer::Stop() {
  if (pid_ < 0) return absl::OkStatus();
  ::kill(pid_, SIGINT);  // fast shutdown: connections closed, a clean checkpoint
  ::waitpid(pid_, nullptr, 0);
  pid_ = -1;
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

PostgresServer& SharedPostgres() {
  static PostgresServer* shared = [] {
    absl::StatusOr<std::unique_ptr<PostgresServer>> pg = PostgresServer::Start();
    if (!pg.ok()) {
      ADD_FAILURE() << "PostgreSQL for the tests: " << pg.status();
      std::abort();  // every later step of the test needs it
    }
    return pg->release();
  }();
  static const bool stop_at_exit = [] {
    std::atexit([] { delete shared; });
    return true;
  }();
  (void)stop_at_exit;
  return *shared;
}

}  // namespace covplan::testing
