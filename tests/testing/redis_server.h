// A real Redis server for tests: Debian's redis-server on a free loopback port, with no
// persistence, in a fresh temporary directory. It stops when the object is destroyed, and by
// itself if the test process dies (a parent-death signal). Stop and Restart (the same port)
// let a test take Redis away under a server.
//
//   RedisServer& redis = SharedRedis();  // one per test process, started on first use
//   config.redis = redis.address();      // "127.0.0.1:<port>"
#ifndef COVPLAN_TESTS_TESTING_REDIS_SERVER_H_
#define COVPLAN_TESTS_TESTING_REDIS_SERVER_H_

#include <sys/types.h>

#include <memory>
#include <string>

#include "absl/status/statusor.h"

namespace covplan::testing {

class RedisServer {
 public:
  // UNAVAILABLE (with the server's log) when it does not answer within 10 s.
  static absl::StatusOr<std::unique_ptr<RedisServer>> Start();
  ~RedisServer();
  RedisServer(const RedisServer&) = delete;
  RedisServer& operator=(const RedisServer&) = delete;

  absl::Status Stop();
  absl::Status Restart();
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  int port() const { return port_; }
  pid_t pid() const { return pid_; }  // -1 when stopped

 private:
  RedisServer() = default;
  absl::Status Launch();
  std::string dir_;
  int port_ = 0;
  pid_t pid_ = -1;
};

// The test process's server, started on first use; a failed start aborts the test.
RedisServer& SharedRedis();

}  // namespace covplan::testing

#endif  // COVPLAN_TESTS_TESTING_REDIS_SERVER_H_
