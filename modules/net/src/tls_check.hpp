#pragma once
// What is wrong with a TLS set-up, in words (docs/distributed.md "Certificates and TLS"). gRPC
// reports every TLS failure of a connection as UNAVAILABLE ("Socket closed", "failed to connect to
// all addresses") without its cause, so a refused certificate looked like a server that is
// restarting and was retried for minutes. The causes are found with OpenSSL instead:
// - this process's own files are checked before any connection (checkOwnCertificate);
// - a server checks each caller's certificate itself (CertificateChecker) and refuses a call
//   with the reason, which reaches the caller in the call's status;
// - a client whose call finds the far end unreachable makes one TLS handshake of its own with it
//   (probeTls): a server certificate that --tls-ca did not sign, that has expired or that names
//   someone else, or an alert the far end sent about this process's certificate, is a
//   configuration error, reported at once instead of retried.
#include <memory>
#include <string>

#include "mapfuse/net/credentials.hpp"

namespace mapfuse::net {

/// "" when `tls`'s files (CA, certificate, key) are usable together, else what is wrong, naming
/// the file and its flag: unreadable, the key not the certificate's, expired (with the date), not
/// valid yet, not signed by the CA in --tls-ca.
std::string checkOwnCertificate(const TlsOptions& tls);

/// Checks a caller's certificate (PEM, from the call's auth context) against the deployment CA
/// for client use, now. Thread-safe; verdicts are kept for a minute per certificate.
class CertificateChecker {
 public:
  /// Reads the CA file; throws ConfigError when it holds no certificate.
  explicit CertificateChecker(const std::string& ca_file);
  ~CertificateChecker();
  CertificateChecker(const CertificateChecker&) = delete;
  CertificateChecker& operator=(const CertificateChecker&) = delete;

  /// "" when `cert_pem` is signed by the CA and valid now; else which rule refused it and whose it
  /// is ("certificate CN robot-1 (issuer ...): not signed by the deployment CA", "... expired on
  /// 2026-01-02 03:04:05 UTC").
  std::string check(const std::string& cert_pem) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One TLS handshake of our own with `address` (HOST:PORT) with `tls`'s files, expecting a
/// certificate that names `expected_name`, within `timeout_s`. Returns why a connection can
/// never succeed with these files: the far end's certificate is not signed by --tls-ca, has
/// expired, is not yet valid, or names another party; the far end sent an alert refusing this
/// process's certificate; the far end does not speak TLS. Returns "" when the handshake shows
/// nothing wrong or could not be made (nothing listens, too slow): then the far end is only
/// unreachable and is retried as before.
std::string probeTls(const std::string& address, const TlsOptions& tls,
                     const std::string& expected_name, double timeout_s = 5.0);

}  // namespace mapfuse::net
