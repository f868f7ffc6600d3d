// Each TLS configuration mistake an operator makes is named (the flag, the file, the problem),
// from the files in tests/data/tls: LoadTlsFiles alone, and through CovplanServer::Start, where
// before a mismatched key or swapped files surfaced as "--grpc-port: cannot listen". A server
// with API keys on a non-loopback address without TLS warns at start that keys cross in
// plaintext.
#include "covplan/server/tls_files.h"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "covplan/server/server.h"
#include "server/test_server.h"
#include "spdlog/sinks/ostream_sink.h"
#include "spdlog/spdlog.h"

namespace covplan::testing {
namespace {

const std::string kTlsDir = std::string(COVPLAN_SOURCE_DIR) + "/tests/data/tls/";

ServerConfig Files(const std::string& cert, const std::string& key, const std::string& ca = "") {
  ServerConfig c;
  c.tls_cert = kTlsDir + cert;
  c.tls_key = kTlsDir + key;
  if (!ca.empty()) c.tls_client_ca = kTlsDir + ca;
  return c;
}

// The message of LoadTlsFiles on these files now: INVALID_ARGUMENT, or "OK".
std::string Refusal(const ServerConfig& c) {
  absl::StatusOr<TlsFiles> tls = LoadTlsFiles(c, std::chrono::system_clock::now());
  if (tls.ok()) return "OK";
  EXPECT_EQ(tls.status().code(), absl::StatusCode::kInvalidArgument) << tls.status();
  return std::string(tls.status().message());
}

#define EXPECT_NAMES(text, part) EXPECT_NE((text).find(part), std::string::npos) << (text)

TEST(TlsFilesTest, TheTestCertificatesLoad) {
  absl::StatusOr<TlsFiles> tls =
      LoadTlsFiles(Files("server.pem", "server.key", "ca.pem"), std::chrono::system_clock::now());
  ASSERT_TRUE(tls.ok()) << tls.status();
  EXPECT_NAMES(tls->cert_chain, "BEGIN CERTIFICATE");
  EXPECT_NAMES(tls->key, "PRIVATE KEY");
  EXPECT_NAMES(tls->client_ca, "BEGIN CERTIFICATE");
}

TEST(TlsFilesTest, EachMistakeIsNamed) {
  // Another certificate's key.
  std::string m = Refusal(Files("server.pem", "other.key"));
  EXPECT_NAMES(m, "--tls-key: " + kTlsDir + "other.key is not the key of the certificate \"CN=localhost\"");
  m = Refusal(Files("server.pem", "client.key"));
  EXPECT_NAMES(m, "is not the key of the certificate");
  // The files swapped.
  m = Refusal(Files("server.key", "server.pem"));
  EXPECT_NAMES(m, "--tls-cert: " + kTlsDir + "server.key holds a private key, not a certificate");
  EXPECT_NAMES(m, "swapped");
  m = Refusal(Files("server.pem", "ca.pem"));  // a CA given as the key
  EXPECT_NAMES(m, "--tls-key: " + kTlsDir + "ca.pem holds a certificate, not a private key");
  // A key given as the client CA.
  m = Refusal(Files("server.pem", "server.key", "client.key"));
  EXPECT_NAMES(m, "--tls-client-ca: " + kTlsDir + "client.key holds a private key, not a certificate");
  // A client CA that is not a CA (the server's own certificate).
  m = Refusal(Files("server.pem", "server.key", "server.pem"));
  EXPECT_NAMES(m, "--tls-client-ca: the certificate \"CN=localhost\"");
  EXPECT_NAMES(m, "is not a CA's");
  // Dates.
  m = Refusal(Files("expired.pem", "other.key"));
  EXPECT_NAMES(m, "--tls-cert: the certificate \"CN=localhost\" in " + kTlsDir +
                      "expired.pem expired on 2021-01-01 "
                      "00:00:00 UTC (it is now 20");
  m = Refusal(Files("not_yet_valid.pem", "other.key"));
  EXPECT_NAMES(m, "is not valid before 2100-01-01 00:00:00 UTC");
  EXPECT_NAMES(m, "clock");
  // An encrypted key.
  m = Refusal(Files("server.pem", "encrypted.key"));
  EXPECT_NAMES(m, "--tls-key: " + kTlsDir + "encrypted.key is encrypted with a passphrase");
  // Unreadable and non-PEM files.
  m = Refusal(Files("missing.pem", "server.key"));
  EXPECT_NAMES(m, "--tls-cert: cannot read " + kTlsDir + "missing.pem (No such file or directory)");
  m = Refusal(Files("README.md", "server.key"));
  EXPECT_NAMES(m, "--tls-cert: " + kTlsDir + "README.md is not a PEM file");
  m = Refusal(Files("server.pem", "README.md"));
  EXPECT_NAMES(m, "--tls-key: " + kTlsDir + "README.md is not a PEM file");
  m = Refusal(Files("server.pem", "missing.key"));
  EXPECT_NAMES(m, "--tls-key: cannot read");
  m = Refusal(Files("server.pem", "server.key", "missing.pem"));
  EXPECT_NAMES(m, "--tls-client-ca: cannot read");
}

TEST(TlsFilesTest, DatesAreCheckedAtTheTimeGiven) {
  // expired.pem is valid through 2020: at mid-2020 it loads, with its own key.
  const auto mid2020 = std::chrono::system_clock::from_time_t(1593561600);  // 2020-07-01
  EXPECT_TRUE(LoadTlsFiles(Files("expired.pem", "other.key"), mid2020).ok());
  EXPECT_FALSE(LoadTlsFiles(Files("not_yet_valid.pem", "other.key"), mid2020).ok());
  // A damaged certificate block.
  const std::string dir = FreshDataDir("tls_damaged");
  std::filesystem::create_directories(dir);
  std::ifstream in(kTlsDir + "server.pem");
  std::stringstream text;
  text << in.rdbuf();
  std::string pem = text.str();
  pem[pem.find('\n') + 10] = pem[pem.find('\n') + 10] == 'A' ? 'B' : 'A';
  pem.erase(pem.find('\n') + 1, 40);
  std::ofstream(dir + "/damaged.pem") << pem;
  ServerConfig c = Files("server.pem", "server.key");
  c.tls_cert = dir + "/damaged.pem";
  absl::StatusOr<TlsFiles> tls = LoadTlsFiles(c, std::chrono::system_clock::now());
  ASSERT_FALSE(tls.ok());
  EXPECT_EQ(tls.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NAMES(std::string(tls.status().message()), "--tls-cert: ");
}

TEST(TlsFilesTest, TheServerNamesTheMistakeInsteadOfAPortThatCannotListen) {
  ServerConfig c = TestConfig(FreshDataDir("tls_mismatch"));
  c.tls_cert = kTlsDir + "server.pem";
  c.tls_key = kTlsDir + "other.key";
  absl::StatusOr<std::unique_ptr<CovplanServer>> server = CovplanServer::Start(c);
  ASSERT_FALSE(server.ok());
  EXPECT_EQ(server.status().code(), absl::StatusCode::kInvalidArgument);
  const std::string m(server.status().message());
  EXPECT_NAMES(m, "--tls-key: ");
  EXPECT_EQ(m.find("cannot listen"), std::string::npos) << m;
  c.tls_cert = kTlsDir + "expired.pem";
  server = CovplanServer::Start(c);
  ASSERT_FALSE(server.ok());
  EXPECT_NAMES(std::string(server.status().message()), "expired on");
}

// The warnings spdlog's default logger writes while `f` runs.
template <typename F>
std::string LoggedWhile(F f) {
  std::ostringstream out;
  auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(out);
  auto logger = spdlog::default_logger();
  logger->sinks().push_back(sink);
  const spdlog::level::level_enum level = logger->level();
  logger->set_level(spdlog::level::warn);
  f();
  logger->flush();
  logger->sinks().pop_back();
  logger->set_level(level);
  return out.str();
}

TEST(TlsFilesTest, KeysWithoutTlsOffLoopbackAreWarnedAbout) {
  ServerConfig c = TestConfig(FreshDataDir("keys_plain"));
  std::filesystem::create_directories(c.data_dir);
  c.api_keys = c.data_dir + "/keys";
  std::ofstream(c.api_keys) << "acme operator sha256:" << Sha256Hex("k-1") << "\n";
  c.host = "0.0.0.0";
  std::string log = LoggedWhile([&] {
    absl::StatusOr<std::unique_ptr<CovplanServer>> server = CovplanServer::Start(c);
    ASSERT_TRUE(server.ok()) << server.status();
  });
  EXPECT_NAMES(log, "--api-keys without --tls-cert on 0.0.0.0: clients' bearer keys cross the network in plaintext");
  // On loopback, or with TLS, nothing is said.
  c.host = "127.0.0.1";
  log = LoggedWhile([&] { ASSERT_TRUE(CovplanServer::Start(c).ok()); });
  EXPECT_EQ(log.find("plaintext"), std::string::npos) << log;
  c.host = "0.0.0.0";
  c.tls_cert = kTlsDir + "server.pem";
  c.tls_key = kTlsDir + "server.key";
  log = LoggedWhile([&] { ASSERT_TRUE(CovplanServer::Start(c).ok()); });
  EXPECT_EQ(log.find("plaintext"), std::string::npos) << log;
}

}  // namespace
}  // namespace covplan::testing
