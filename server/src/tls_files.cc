#include "covplan/server/tls_files.h"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

#include <cerrno>
#include <ctime>
#include <fstream>
#include <memory>
#include <sstream>
#include <system_error>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"

namespace covplan {
namespace {

struct BioFree {
  void operator()(BIO* b) const { BIO_free(b); }
};
struct X509Free {
  void operator()(X509* x) const { X509_free(x); }
};
struct PkeyFree {
  void operator()(EVP_PKEY* k) const { EVP_PKEY_free(k); }
};
using Bio = std::unique_ptr<BIO, BioFree>;
using Certificate = std::unique_ptr<X509, X509Free>;
using PrivateKey = std::unique_ptr<EVP_PKEY, PkeyFree>;

// One "-----BEGIN <name>-----" block of a PEM file: its label, its header lines (where a
// traditional encrypted key says so) and its decoded bytes.
struct PemBlock {
  std::string name;
  std::string header;
  std::string der;
};

absl::StatusOr<std::string> ReadFile(const char* flag, const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    return absl::InvalidArgumentError(absl::StrCat(flag, ": cannot read ", path, " (",
                                                   std::error_code(errno, std::generic_category()).message(), ")"));
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::vector<PemBlock> PemBlocks(const std::string& text) {
  std::vector<PemBlock> blocks;
  Bio bio(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())));
  if (!bio) return blocks;
  for (;;) {
    char* name = nullptr;
    char* header = nullptr;
    unsigned char* data = nullptr;
    long length = 0;
    if (PEM_read_bio(bio.get(), &name, &header, &data, &length) != 1) break;
    blocks.push_back({name, header, std::string(reinterpret_cast<char*>(data), static_cast<size_t>(length))});
    OPENSSL_free(name);
    OPENSSL_free(header);
    OPENSSL_free(data);
  }
  ERR_clear_error();  // the end of the file is reported as an error on OpenSSL's queue
  return blocks;
}

bool IsCertificate(const PemBlock& b) {
  return b.name == "CERTIFICATE" || b.name == "X509 CERTIFICATE" || b.name == "TRUSTED CERTIFICATE";
}
bool IsPrivateKey(const PemBlock& b) { return absl::EndsWith(b.name, "PRIVATE KEY"); }
bool IsEncrypted(const PemBlock& b) {
  return b.name == "ENCRYPTED PRIVATE KEY" || absl::StrContains(b.header, "ENCRYPTED");
}

std::string Subject(X509* x) {
  Bio out(BIO_new(BIO_s_mem()));
  X509_NAME_print_ex(out.get(), X509_get_subject_name(x), 0, XN_FLAG_RFC2253);
  char* data = nullptr;
  const long n = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<size_t>(n));
}

std::string TimeText(const ASN1_TIME* t) {
  std::tm tm{};
  if (ASN1_TIME_to_tm(t, &tm) != 1) return "an undecodable date";
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%d %H:%M:%S UTC", &tm);
  return text;
}

std::string TimeText(std::time_t t) {
  std::tm tm{};
  gmtime_r(&t, &tm);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%d %H:%M:%S UTC", &tm);
  return text;
}

// The certificates of a file that must hold at least one; `role` says what the file is for.
absl::StatusOr<std::vector<Certificate>> Certificates(const char* flag, const std::string& path,
                                                      const std::string& text, const char* role) {
  const std::vector<PemBlock> blocks = PemBlocks(text);
  if (blocks.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        flag, ": ", path, " is not a PEM file (no \"-----BEGIN ...-----\" block); give ", role, " in PEM"));
  }
  std::vector<Certificate> certificates;
  bool key = false;
  for (const PemBlock& b : blocks) {
    key = key || IsPrivateKey(b);
    if (!IsCertificate(b)) continue;
    const auto* p = reinterpret_cast<const unsigned char*>(b.der.data());
    Certificate x(d2i_X509(nullptr, &p, static_cast<long>(b.der.size())));
    ERR_clear_error();
    if (!x) {
      return absl::InvalidArgumentError(absl::StrCat(flag, ": certificate ", certificates.size() + 1, " in ", path,
                                                     " cannot be decoded (a damaged PEM block)"));
    }
    certificates.push_back(std::move(x));
  }
  if (certificates.empty()) {
    if (key) {
      return absl::InvalidArgumentError(absl::StrCat(flag, ": ", path, " holds a private key, not a certificate; give ",
                                                     role,
                                                     " (are the files of --tls-cert, --tls-key and "
                                                     "--tls-client-ca swapped?)"));
    }
    return absl::InvalidArgumentError(absl::StrCat(flag, ": ", path, " holds no certificate (its PEM blocks are \"",
                                                   blocks.front().name, "\"); give ", role));
  }
  return certificates;
}

absl::Status CheckDates(const char* flag, const std::string& path, X509* x, std::time_t now) {
  if (X509_cmp_time(X509_get0_notAfter(x), &now) < 0) {
    return absl::InvalidArgumentError(absl::StrCat(flag, ": the certificate \"", Subject(x), "\" in ", path,
                                                   " expired on ", TimeText(X509_get0_notAfter(x)), " (it is now ",
                                                   TimeText(now), "); renew it"));
  }
  if (X509_cmp_time(X509_get0_notBefore(x), &now) > 0) {
    return absl::InvalidArgumentError(absl::StrCat(flag, ": the certificate \"", Subject(x), "\" in ", path,
                                                   " is not valid before ", TimeText(X509_get0_notBefore(x)),
                                                   " (it is now ", TimeText(now), "; is this machine's clock right?)"));
  }
  return absl::OkStatus();
}

// A passphrase callback that supplies none: an encrypted key fails to load instead of prompting.
int NoPassphrase(char*, int, int, void*) { return -1; }

absl::StatusOr<PrivateKey> Key(const char* flag, const std::string& path, const std::string& text) {
  const std::vector<PemBlock> blocks = PemBlocks(text);
  if (blocks.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(flag, ": ", path,
                                                   " is not a PEM file (no \"-----BEGIN ...-----\" block); give the "
                                                   "certificate's private key in PEM"));
  }
  int keys = 0;
  bool certificate = false;
  for (const PemBlock& b : blocks) {
    certificate = certificate || IsCertificate(b);
    if (!IsPrivateKey(b)) continue;
    ++keys;
    if (IsEncrypted(b)) {
      return absl::InvalidArgumentError(
          absl::StrCat(flag, ": ", path,
                       " is encrypted with a passphrase, which a server cannot type; give it unencrypted (openssl "
                       "pkey -in ",
                       path, " -out KEY, readable by the server's user only)"));
    }
  }
  if (keys == 0) {
    if (certificate) {
      return absl::InvalidArgumentError(absl::StrCat(flag, ": ", path,
                                                     " holds a certificate, not a private key (are --tls-cert and "
                                                     "--tls-key swapped?)"));
    }
    return absl::InvalidArgumentError(
        absl::StrCat(flag, ": ", path, " holds no private key (its PEM blocks are \"", blocks.front().name, "\")"));
  }
  if (keys > 1) {
    return absl::InvalidArgumentError(
        absl::StrCat(flag, ": ", path, " holds ", keys, " private keys; give the certificate's key only"));
  }
  Bio bio(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())));
  PrivateKey key(PEM_read_bio_PrivateKey(bio.get(), nullptr, NoPassphrase, nullptr));
  ERR_clear_error();
  if (!key) {
    return absl::InvalidArgumentError(
        absl::StrCat(flag, ": the private key in ", path, " cannot be decoded (a damaged or unsupported key)"));
  }
  return key;
}

}  // namespace

absl::StatusOr<TlsFiles> LoadTlsFiles(const ServerConfig& c, std::chrono::system_clock::time_point now) {
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  TlsFiles files;
  absl::StatusOr<std::string> cert_text = ReadFile("--tls-cert", c.tls_cert);
  if (!cert_text.ok()) return cert_text.status();
  absl::StatusOr<std::vector<Certificate>> chain =
      Certificates("--tls-cert", c.tls_cert, *cert_text, "the server's certificate (and its chain)");
  if (!chain.ok()) return chain.status();
  for (const Certificate& x : *chain) {
    if (absl::Status s = CheckDates("--tls-cert", c.tls_cert, x.get(), t); !s.ok()) return s;
  }
  absl::StatusOr<std::string> key_text = ReadFile("--tls-key", c.tls_key);
  if (!key_text.ok()) return key_text.status();
  absl::StatusOr<PrivateKey> key = Key("--tls-key", c.tls_key, *key_text);
  if (!key.ok()) return key.status();
  X509* leaf = chain->front().get();
  if (X509_check_private_key(leaf, key->get()) != 1) {
    ERR_clear_error();
    return absl::InvalidArgumentError(absl::StrCat("--tls-key: ", c.tls_key, " is not the key of the certificate \"",
                                                   Subject(leaf), "\" in ", c.tls_cert,
                                                   "; give the key that certificate was issued for"));
  }
  files.cert_chain = std::move(*cert_text);
  files.key = std::move(*key_text);
  if (!c.tls_client_ca.empty()) {
    absl::StatusOr<std::string> ca_text = ReadFile("--tls-client-ca", c.tls_client_ca);
    if (!ca_text.ok()) return ca_text.status();
    absl::StatusOr<std::vector<Certificate>> cas =
        Certificates("--tls-client-ca", c.tls_client_ca, *ca_text, "the CA certificate that signs the clients'");
    if (!cas.ok()) return cas.status();
    for (const Certificate& x : *cas) {
      if (absl::Status s = CheckDates("--tls-client-ca", c.tls_client_ca, x.get(), t); !s.ok()) return s;
      if (X509_check_ca(x.get()) == 0) {
        return absl::InvalidArgumentError(absl::StrCat(
            "--tls-client-ca: the certificate \"", Subject(x.get()), "\" in ", c.tls_client_ca,
            " is not a CA's (no basicConstraints CA:TRUE), so it can sign no client's certificate; give the CA's"));
      }
    }
    files.client_ca = std::move(*ca_text);
  }
  return files;
}

}  // namespace covplan
