// Reading a session's Server-Sent Events in tests: the frames out of what a stream sent so far.
//
//   buffer.append(data, length);
//   TakeSseFrames(buffer, [&](nlohmann::json frame) { frames.push_back(frame); });
#ifndef COVPLAN_TESTS_SERVER_SSE_FRAMES_H_
#define COVPLAN_TESTS_SERVER_SSE_FRAMES_H_

#include <string>

#include <nlohmann/json.hpp>

namespace covplan::testing {

// Takes the complete Server-Sent Events off the front of `buffer` (what a stream sent so far) and
// hands each frame event's JSON to `frame`.
template <typename F>
void TakeSseFrames(std::string& buffer, F frame) {
  for (size_t end; (end = buffer.find("\n\n")) != std::string::npos;) {
    const std::string event = buffer.substr(0, end);
    buffer.erase(0, end + 2);
    const size_t at = event.find("data: ");
    if (event.find("event: frame") != std::string::npos && at != std::string::npos) {
      frame(nlohmann::json::parse(event.substr(at + 6)));
    }
  }
}

}  // namespace covplan::testing

#endif  // COVPLAN_TESTS_SERVER_SSE_FRAMES_H_
