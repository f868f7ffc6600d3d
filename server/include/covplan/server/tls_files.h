// The PEM files of --tls-cert, --tls-key and --tls-client-ca, read and checked before either port
// opens, so that a configuration mistake is named rather than found by the first client's
// handshake or reported as a port that cannot listen: an unreadable or non-PEM file, a key where
// a certificate belongs (the files swapped, a key given as the client CA), an encrypted key, a key
// that is not the certificate's, a certificate outside its validity dates, a client CA that is
// not a CA. Both transports then take the same checked texts.
//
//   absl::StatusOr<TlsFiles> tls = LoadTlsFiles(config, std::chrono::system_clock::now());
//   options.pem_key_cert_pairs.push_back({tls->key, tls->cert_chain});
#ifndef COVPLAN_SERVER_TLS_FILES_H_
#define COVPLAN_SERVER_TLS_FILES_H_

#include <chrono>
#include <string>

#include "absl/status/statusor.h"
#include "covplan/server/config.h"

namespace covplan {

struct TlsFiles {
  std::string cert_chain;  // --tls-cert's text: the server's certificate first, then its chain
  std::string key;         // --tls-key's text: the certificate's private key, unencrypted
  std::string client_ca;   // --tls-client-ca's text; empty without it
};

// The three files of `config` (tls_cert and tls_key both set), checked at `now`. Every mistake is
// INVALID_ARGUMENT naming the flag, the file and the problem (and, for dates, the certificate's
// subject, its date and `now`).
absl::StatusOr<TlsFiles> LoadTlsFiles(const ServerConfig& config, std::chrono::system_clock::time_point now);

}  // namespace covplan

#endif  // COVPLAN_SERVER_TLS_FILES_H_
