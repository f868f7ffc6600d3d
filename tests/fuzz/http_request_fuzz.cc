// libFuzzer target: raw bytes on a REST connection of a real in-process server (the HTTP parser,
// the limits, the router, the UTF-8 checks and every handler's body parsing). The client half-
// closes after the input, so an incomplete request ends at once. Every answer must be an HTTP
// response or a close, and the server must go on answering /healthz.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_server.h"

namespace {

std::string Exchange(int port, const std::string& bytes) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) std::abort();
  size_t sent = 0;
  while (sent < bytes.size()) {
    const ssize_t n = ::send(fd, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;
    sent += static_cast<size_t>(n);
  }
  ::shutdown(fd, SHUT_WR);
  std::string out;
  char buffer[16384];
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    // A hang: the server neither answered nor closed in 2 minutes. Not less: a request may be real
    // work (a plan of 2 agents on the 1,000-vertex yard took 10.5 s under ASan), and the server
    // bounds no request's time yet.
    if (::poll(&p, 1, 120000) <= 0) std::abort();
    const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    if (n <= 0) break;
    out.append(buffer, static_cast<size_t>(n));
  }
  ::close(fd);
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  covplan::fuzz::FuzzServer& s = covplan::fuzz::FuzzServer::Get();
  const int port = s.server().http_port();
  const std::string answer = Exchange(port, std::string(reinterpret_cast<const char*>(data), size));
  if (!answer.empty() && answer.rfind("HTTP/1.1 ", 0) != 0) std::abort();
  static int runs = 0;
  if (++runs % 256 == 0) {
    const std::string health = Exchange(port, "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
    if (health.rfind("HTTP/1.1 200", 0) != 0) std::abort();
  }
  return 0;
}
