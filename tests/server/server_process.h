// covplan-server as a child process, for the tests that run the binary as its users do: flags,
// signals, kill -9. The child's output goes to a log file (a pipe nobody reads would block its
// logging); the helper waits for the line that says it serves.
//
//   ServerProcess server = SpawnServer(dir, {"--load-region", yard});
//   httplib::Client http("127.0.0.1", server.http_port);
//   server.Kill(SIGKILL);
#ifndef COVPLAN_TESTS_SERVER_SERVER_PROCESS_H_
#define COVPLAN_TESTS_SERVER_SERVER_PROCESS_H_

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <httplib.h>
#include <nlohmann/json.hpp>

namespace covplan::testing {

struct ServerProcess {
  pid_t pid = -1;
  int http_port = 0;
  int grpc_port = 0;
  std::string log_path;

  std::string Log() const {
    std::ifstream in(log_path);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  }
  // Sends `signal` and reaps the process; its wait status (-1 when there is none).
  int Kill(int signal) {
    if (pid <= 0) return -1;
    ::kill(pid, signal);
    int status = 0;
    if (::waitpid(pid, &status, 0) != pid) status = -1;
    pid = -1;
    return status;
  }
};

// Starts COVPLAN_SERVER_PATH on the data directory `dir` with `args` (ports chosen by the kernel)
// and waits up to 60 s for "covplan-server ready"; http_port is 0 when it never said so.
// `descriptors` > 0: the child's RLIMIT_NOFILE, soft and hard (ulimit -n).
inline ServerProcess SpawnServer(const std::string& dir, std::vector<std::string> args,
                                 const std::string& log_name = "server.log", int descriptors = 0) {
  ServerProcess p;
  p.log_path = dir + "/" + log_name;
  std::filesystem::create_directories(dir);
  p.pid = ::fork();
  if (p.pid == 0) {
    const int fd = ::open(p.log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, STDOUT_FILENO);
    ::dup2(fd, STDERR_FILENO);
    ::setenv("COVPLAN_DATA_DIR", dir.c_str(), 1);
    ::setenv("COVPLAN_GRPC_PORT", "0", 1);
    ::setenv("COVPLAN_HTTP_PORT", "0", 1);
    if (descriptors > 0) {
      const rlimit limit = {static_cast<rlim_t>(descriptors), static_cast<rlim_t>(descriptors)};
      ::setrlimit(RLIMIT_NOFILE, &limit);
    }
    std::vector<char*> argv = {const_cast<char*>(COVPLAN_SERVER_PATH)};
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(COVPLAN_SERVER_PATH, argv.data());
    ::_exit(127);
  }
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < give_up) {
    const std::string log = p.Log();
    const size_t ready = log.find("covplan-server ready");
    if (ready != std::string::npos) {
      const std::string marker = "http://127.0.0.1:";
      const size_t at = log.find(marker, ready);
      if (at != std::string::npos) p.http_port = std::atoi(log.c_str() + at + marker.size());
      const std::string grpc = "gRPC on 127.0.0.1:";
      const size_t g = log.find(grpc, ready);
      if (g != std::string::npos) p.grpc_port = std::atoi(log.c_str() + g + grpc.size());
      break;
    }
    int status = 0;
    if (::waitpid(p.pid, &status, WNOHANG) == p.pid) {  // it exited before serving
      p.pid = -1;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return p;
}

// GET `path` as JSON; null unless the answer is 200.
inline nlohmann::json GetJson(httplib::Client& http, const std::string& path) {
  httplib::Result r = http.Get(path.c_str());
  if (!r || r->status != 200) return nlohmann::json();
  return nlohmann::json::parse(r->body, nullptr, false);
}

// Waits up to `seconds` for /readyz to answer 200 (the stored sessions are restored).
inline bool WaitReady(httplib::Client& http, double seconds = 60) {
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < give_up) {
    httplib::Result r = http.Get("/readyz");
    if (r && r->status == 200) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

}  // namespace covplan::testing

#endif  // COVPLAN_TESTS_SERVER_SERVER_PROCESS_H_
