#include "testing/redis_server.h"

#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"
#include "testing/child_process.h"

namespace covplan::testing {
namespace {

// Whether a PING on loopback `port` is answered +PONG.
bool Pings(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<uint16_t>(port));
  bool ok = false;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0) {
    const char ping[] = "PING\r\n";
    char answer[16] = {};
    ok = ::write(fd, ping, sizeof ping - 1) == static_cast<ssize_t>(sizeof ping - 1) &&
         ::read(fd, answer, sizeof answer - 1) > 0 && std::string(answer).rfind("+PONG", 0) == 0;
  }
  ::close(fd);
  return ok;
}

}  // namespace

absl::StatusOr<std::unique_ptr<RedisServer>> RedisServer::Start() {
  std::unique_ptr<RedisServer> redis(new RedisServer());
  std::string pattern = (std::filesystem::temp_directory_path() / "covplan-redis-XXXXXX").string();
  if (::mkdtemp(pattern.data()) == nullptr) return absl::InternalError("mkdtemp failed");
  redis->dir_ = pattern;
  absl::Status launched;
  for (int attempt = 0; attempt < 3; ++attempt) {  // a free port can be taken before the bind
    redis->port_ = FreeLoopbackPort();
    launched = redis->Launch();
    if (launched.ok()) return redis;
  }
  return launched;
}

absl::Status RedisServer::Launch() {
  const std::string log = dir_ + "/server.log";
  pid_ = SpawnChild({"/usr/bin/redis-server", "--port", std::to_string(port_), "--bind", "127.0.0.1", "--save", "",
                     "--appendonly", "no", "--dir", dir_, "--daemonize", "no", "--protected-mode", "yes"},
                    ::getuid(), ::getgid(), log, SIGTERM);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < deadline) {
    if (Pings(port_)) return absl::OkStatus();
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return absl::UnavailableError(absl::StrCat("redis-server exited: ", FileTail(log)));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  (void)Stop();
  return absl::UnavailableError(absl::StrCat("redis-server did not answer within 10 s: ", FileTail(log)));
}

absl::Status RedisServer::Stop() {
  if (pid_ < 0) return absl::OkStatus();
  ::kill(pid_, SIGKILL);  // as a crash would: what its clients see is the connection dropping
  int status = 0;
  ::waitpid(pid_, &status, 0);
  pid_ = -1;
  return absl::OkStatus();
}

absl::Status RedisServer::Restart() {
  if (absl::Status s = Stop(); !s.ok()) return s;
  return Launch();
}

RedisServer::~RedisServer() {
  (void)Stop();
  std::error_code ec;
  std::filesystem::remove_all(dir_, ec);
}

RedisServer& SharedRedis() { return SharedServer<RedisServer>("Redis"); }

}  // namespace covplan::testing
