// libFuzzer target: the body of a REST report request (POST /v1/sessions/{id}/reports, what a
// fleet without gRPC sends) for a live session of a real in-process server: its JSON parsing, the
// reports' checks and the limits (1 MiB a body, 16 reports a message for a session of 2 agents).
// Every answer must be 200 with one result a report, or a 4xx naming the problem (413 past the
// body's limit), never a 5xx, a crash or a hang.
#include <cstddef>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "fuzz_server.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  covplan::fuzz::FuzzServer& s = covplan::fuzz::FuzzServer::Get();
  const std::string body(reinterpret_cast<const char*>(data), size);
  const std::string answer = covplan::fuzz::Exchange(
      s.server().http_port(), "POST /v1/sessions/" + s.session_id() +
                                  "/reports HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                                  "Connection: close\r\nContent-Length: " +
                                  std::to_string(body.size()) + "\r\n\r\n" + body);
  if (answer.rfind("HTTP/1.1 ", 0) != 0) std::abort();  // every request is answered
  const int status = std::atoi(answer.c_str() + 9);
  if (status >= 500 || status < 200) std::abort();
  const size_t split = answer.find("\r\n\r\n");
  const nlohmann::json reply =
      nlohmann::json::parse(answer.substr(split == std::string::npos ? 0 : split + 4), nullptr, false);
  if (!reply.is_object()) std::abort();  // a JSON body, an answer's or an error's
  if (status == 200) {
    // One result a report the body held.
    const nlohmann::json sent = nlohmann::json::parse(body, nullptr, false);
    if (sent.is_object() && sent.contains("reports") && sent["reports"].is_array() &&
        reply.value("results", nlohmann::json::array()).size() != sent["reports"].size()) {
      std::abort();
    }
  } else if (!reply.contains("error")) {
    std::abort();
  }
  return 0;
}
