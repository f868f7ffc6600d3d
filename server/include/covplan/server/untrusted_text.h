// Text that came from a client (ids, header values, paths, messages quoting them), checked at the
// boundary and made safe to log: a log line holds exactly one line whatever a client sends.
//
//   if (!IsValidUtf8(id)) return absl::InvalidArgumentError("id: not valid UTF-8");
//   spdlog::info("GET {}", LogSafe(path));
#ifndef COVPLAN_SERVER_UNTRUSTED_TEXT_H_
#define COVPLAN_SERVER_UNTRUSTED_TEXT_H_

#include <string>
#include <string_view>

namespace covplan {

// Well-formed UTF-8 (no overlong forms, no surrogates, nothing past U+10FFFF).
bool IsValidUtf8(std::string_view text);

// `text` with control characters, backslashes and bytes that are not valid UTF-8 written as
// \n, \r, \t, \\ or \xNN, cut to max_bytes (then "...").
std::string LogSafe(std::string_view text, size_t max_bytes = 512);

// A request id a client may choose: 1 to 64 characters of [A-Za-z0-9._:-].
bool IsValidRequestId(std::string_view id);

}  // namespace covplan

#endif  // COVPLAN_SERVER_UNTRUSTED_TEXT_H_
