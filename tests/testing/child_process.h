// Helpers for the servers tests start as real processes (PostgreSQL, Redis): a free loopback
// port, a child process started as another user that dies with the test process, and the end of
// its log for an error message.
//
//   pid_t pid = SpawnChild({"/usr/bin/redis-server", "--port", "6390"}, uid, gid, log, SIGTERM);
#ifndef COVPLAN_TESTS_TESTING_CHILD_PROCESS_H_
#define COVPLAN_TESTS_TESTING_CHILD_PROCESS_H_

#include <sys/types.h>

#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace covplan::testing {

// A loopback TCP port free now (a race with other processes is possible, and unlikely).
int FreeLoopbackPort();
// The last 2000 characters of a file.
std::string FileTail(const std::string& path);
// fork + exec of argv (argv[0] a path) as (uid, gid) when the test runs as root, output appended
// to `log`. With `die_signal` != 0 the child gets that signal when the test process dies.
// Everything the child does before exec is async-signal-safe: the test process has threads.
pid_t SpawnChild(const std::vector<std::string>& argv, uid_t uid, gid_t gid, const std::string& log, int die_signal);

// The test process's one `Server` (PostgresServer, RedisServer: a static Start() giving a
// StatusOr<unique_ptr>), started on first use and stopped at exit. A failed start fails the
// calling test and aborts: every later step of it needs the server.
template <typename Server>
Server& SharedServer(const char* what) {
  static Server* shared = [what] {
    auto started = Server::Start();
    if (!started.ok()) {
      ADD_FAILURE() << what << " for the tests: " << started.status();
      std::abort();
    }
    return started->release();
  }();
  static const bool stop_at_exit = [] {
    std::atexit([] { delete shared; });
    return true;
  }();
  (void)stop_at_exit;
  return *shared;
}

}  // namespace covplan::testing

#endif  // COVPLAN_TESTS_TESTING_CHILD_PROCESS_H_
