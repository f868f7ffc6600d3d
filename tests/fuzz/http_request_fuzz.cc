// libFuzzer target: raw bytes on a REST connection of a real in-process server (the HTTP parser,
// the limits, the router, the UTF-8 checks and every handler's body parsing). The client half-
// closes after the input, so an incomplete request ends at once. Every answer must be an HTTP
// response or a close, and the server must go on answering /healthz.

#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_server.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  covplan::fuzz::FuzzServer& s = covplan::fuzz::FuzzServer::Get();
  const int port = s.server().http_port();
  const std::string answer = covplan::fuzz::Exchange(port, std::string(reinterpret_cast<const char*>(data), size));
  if (!answer.empty() && answer.rfind("HTTP/1.1 ", 0) != 0) std::abort();
  static int runs = 0;
  if (++runs % 256 == 0) {
    const std::string health =
        covplan::fuzz::Exchange(port, "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
    if (health.rfind("HTTP/1.1 200", 0) != 0) std::abort();
  }
  return 0;
}
