// HTTP over raw sockets, for the tests that must send what no HTTP library sends (malformed
// requests, bodies the server should never read, trickles) and read what the server answers,
// byte for byte.
//
//   const std::string answer = Raw(port, "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
//   EXPECT_EQ(StatusOf(answer), 200);
#ifndef COVPLAN_TESTS_TESTING_RAW_HTTP_H_
#define COVPLAN_TESTS_TESTING_RAW_HTTP_H_

#include <string>

namespace covplan::testing {

// A TCP connection to 127.0.0.1:port (-1 on failure).
int Connect(int port);
// Sends every byte; false once the peer stopped taking them.
bool SendAll(int fd, const std::string& bytes);
// Reads until the peer closes or `seconds` pass; what arrived.
std::string ReadUntilClose(int fd, double seconds);
// Sends `bytes` on a fresh connection and returns the whole answer (the server closes after an
// error it answers itself; a keep-alive answer is cut at `seconds`).
std::string Raw(int port, const std::string& bytes, double seconds = 5);

// The status line's code (-1 when `response` is not an HTTP/1.1 response), the body, a header's
// value ("" when absent; the name is matched case-insensitively).
int StatusOf(const std::string& response);
std::string BodyOf(const std::string& response);
std::string HeaderOf(const std::string& response, const std::string& name);

}  // namespace covplan::testing

#endif  // COVPLAN_TESTS_TESTING_RAW_HTTP_H_
