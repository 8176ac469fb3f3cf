#include "tls_check.hpp"

#include <fcntl.h>
#include <netdb.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <ctime>
#include <map>
#include <mutex>
#include <utility>
#include <vector>

#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/ssl.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>
#include <openssl/x509v3.h>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"

namespace mapfuse::net {
namespace {

using Clock = std::chrono::steady_clock;
using X509Ptr = std::unique_ptr<X509, decltype(&X509_free)>;
using KeyPtr = std::unique_ptr<EVP_PKEY, decltype(&EVP_PKEY_free)>;
using BioPtr = std::unique_ptr<BIO, decltype(&BIO_free)>;

BioPtr memoryBio(const std::string& text) {
  return BioPtr(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())), BIO_free);
}

/// Every certificate in a PEM text, in order.
std::vector<X509Ptr> readCertificates(const std::string& pem) {
  std::vector<X509Ptr> out;
  BioPtr bio = memoryBio(pem);
  while (X509* c = PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr))
    out.emplace_back(c, X509_free);
  ERR_clear_error();  // the end of the text is reported as an error
  return out;
}

/// "2026-01-02 03:04:05 UTC".
std::string timeText(const ASN1_TIME* t) {
  std::tm tm{};
  if (t == nullptr || ASN1_TIME_to_tm(t, &tm) != 1) return "?";
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%d %H:%M:%S UTC", &tm);
  return buf;
}

std::string commonName(X509* cert) {
  char cn[256] = {0};
  if (cert == nullptr ||
      X509_NAME_get_text_by_NID(X509_get_subject_name(cert), NID_commonName, cn, sizeof(cn)) <= 0)
    return "?";
  return cn;
}

/// "CN robot-1, serial 5F3A9C1D..." (the first 16 hex digits): whom a log line is about.
std::string describeCertificate(X509* cert) {
  std::string who = "CN " + commonName(cert);
  if (BIGNUM* bn = ASN1_INTEGER_to_BN(X509_get_serialNumber(cert), nullptr)) {
    if (char* hex = BN_bn2hex(bn)) {
      const std::string s(hex);
      who += ", serial " + (s.size() > 16 ? s.substr(0, 16) + "..." : s);
      OPENSSL_free(hex);
    }
    BN_free(bn);
  }
  return who;
}

bool untrusted(int error) {
  switch (error) {
    case X509_V_ERR_UNABLE_TO_GET_ISSUER_CERT:
    case X509_V_ERR_UNABLE_TO_GET_ISSUER_CERT_LOCALLY:
    case X509_V_ERR_UNABLE_TO_VERIFY_LEAF_SIGNATURE:
    case X509_V_ERR_DEPTH_ZERO_SELF_SIGNED_CERT:
    case X509_V_ERR_SELF_SIGNED_CERT_IN_CHAIN:
    case X509_V_ERR_CERT_SIGNATURE_FAILURE:
      return true;
    default:
      return false;
  }
}

struct Verification {
  int error = X509_V_OK;
  X509Ptr failing{nullptr, X509_free};  ///< the certificate the error is about
};

/// X509_verify_cert of `leaf` (with `chain` as untrusted intermediates) against `trusted`, now.
Verification verify(const std::vector<X509Ptr>& trusted, X509* leaf,
                    const std::vector<X509Ptr>& chain, int purpose) {
  Verification v;
  std::unique_ptr<X509_STORE, decltype(&X509_STORE_free)> store(X509_STORE_new(), X509_STORE_free);
  for (const auto& c : trusted) X509_STORE_add_cert(store.get(), c.get());
  std::unique_ptr<STACK_OF(X509), void (*)(STACK_OF(X509)*)> untrusted_certs(
      sk_X509_new_null(), [](STACK_OF(X509) * s) { sk_X509_free(s); });
  for (std::size_t i = 1; i < chain.size(); ++i)
    sk_X509_push(untrusted_certs.get(), chain[i].get());
  std::unique_ptr<X509_STORE_CTX, decltype(&X509_STORE_CTX_free)> ctx(X509_STORE_CTX_new(),
                                                                      X509_STORE_CTX_free);
  if (!store || !ctx ||
      X509_STORE_CTX_init(ctx.get(), store.get(), leaf, untrusted_certs.get()) != 1) {
    v.error = X509_V_ERR_UNSPECIFIED;
    return v;
  }
  if (purpose != 0) X509_STORE_CTX_set_purpose(ctx.get(), purpose);
  if (X509_verify_cert(ctx.get()) != 1) {
    v.error = X509_STORE_CTX_get_error(ctx.get());
    if (X509* c = X509_STORE_CTX_get_current_cert(ctx.get())) {
      X509_up_ref(c);
      v.failing.reset(c);
    }
  }
  ERR_clear_error();
  return v;
}

}  // namespace

std::string checkOwnCertificate(const TlsOptions& tls) {
  const std::string ca = tls.ca_file + " (--tls-ca)", cert = tls.cert_file + " (--tls-cert)",
                    key = tls.key_file + " (--tls-key)";
  const auto cas = readCertificates(readFile(tls.ca_file));
  if (cas.empty()) return ca + ": no PEM certificate in it";
  const auto chain = readCertificates(readFile(tls.cert_file));
  if (chain.empty()) return cert + ": no PEM certificate in it";
  const std::string key_text = readFile(tls.key_file);
  BioPtr kb = memoryBio(key_text);
  KeyPtr pkey(PEM_read_bio_PrivateKey(kb.get(), nullptr, nullptr, nullptr), EVP_PKEY_free);
  ERR_clear_error();
  if (!pkey) return key + ": not a PEM private key (encrypted keys are not supported)";
  if (X509_check_private_key(chain.front().get(), pkey.get()) != 1) {
    ERR_clear_error();
    return key + " is not the private key of " + cert;
  }
  const Verification v = verify(cas, chain.front().get(), chain, 0);
  if (v.error == X509_V_OK) return "";
  X509* failing = v.failing ? v.failing.get() : chain.front().get();
  const bool own = X509_cmp(failing, chain.front().get()) == 0;
  const std::string which = own ? cert : ca;
  if (v.error == X509_V_ERR_CERT_HAS_EXPIRED)
    return which + " expired on " + timeText(X509_get0_notAfter(failing)) +
           (own ? ": make new certificates with `mapfuse certs --out DIR --robots ...` in the "
                  "deployment's folder (it keeps the CA)"
                : ": the deployment needs a new CA and certificates (`mapfuse certs` in an empty "
                  "folder)");
  if (v.error == X509_V_ERR_CERT_NOT_YET_VALID)
    return which + " is not valid before " + timeText(X509_get0_notBefore(failing)) +
           ": check this machine's clock";
  if (untrusted(v.error))
    return cert + " (" + describeCertificate(chain.front().get()) +
           ") is not signed by the CA in " + ca +
           ": it belongs to another deployment; use the certificates `mapfuse certs` made "
           "with this CA";
  return cert + " cannot be verified against " + ca + ": " + X509_verify_cert_error_string(v.error);
}

// --- CertificateChecker -----------------------------------------------------------------------

struct CertificateChecker::Impl {
  std::vector<X509Ptr> cas;
  mutable std::mutex mutex;
  mutable std::map<std::string, std::pair<std::string, Clock::time_point>> verdicts;
};

CertificateChecker::CertificateChecker(const std::string& ca_file)
    : impl_(std::make_unique<Impl>()) {
  impl_->cas = readCertificates(readFile(ca_file));
  if (impl_->cas.empty()) throw ConfigError(ca_file + " (--tls-ca): no PEM certificate in it");
}

CertificateChecker::~CertificateChecker() = default;

std::string CertificateChecker::check(const std::string& cert_pem) const {
  const auto now = Clock::now();
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    const auto it = impl_->verdicts.find(cert_pem);
    if (it != impl_->verdicts.end() && now - it->second.second < std::chrono::minutes(1))
      return it->second.first;
  }
  std::string verdict;
  const auto chain = readCertificates(cert_pem);
  if (chain.empty()) {
    verdict = "not a PEM certificate";
  } else {
    X509* leaf = chain.front().get();
    const Verification v = verify(impl_->cas, leaf, chain, X509_PURPOSE_SSL_CLIENT);
    const std::string who = "certificate " + describeCertificate(leaf);
    X509* failing = v.failing ? v.failing.get() : leaf;
    if (v.error == X509_V_OK)
      verdict = "";
    else if (v.error == X509_V_ERR_CERT_HAS_EXPIRED)
      verdict = who + ": expired on " + timeText(X509_get0_notAfter(failing));
    else if (v.error == X509_V_ERR_CERT_NOT_YET_VALID)
      verdict = who + ": not valid before " + timeText(X509_get0_notBefore(failing));
    else if (untrusted(v.error))
      verdict = who + ": not signed by the deployment CA (" +
                X509_verify_cert_error_string(v.error) + ")";
    else if (v.error == X509_V_ERR_INVALID_PURPOSE)
      verdict = who + ": not a TLS client certificate";
    else
      verdict = who + ": " + X509_verify_cert_error_string(v.error);
  }
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (impl_->verdicts.size() > 256) impl_->verdicts.clear();  // bounded: a few per deployment
  impl_->verdicts[cert_pem] = {verdict, now};
  return verdict;
}

// --- probeTls ---------------------------------------------------------------------------------

namespace {

/// A non-blocking TCP connection to HOST:PORT within the deadline; -1 when none.
int connectTo(const std::string& address, Clock::time_point deadline) {
  std::string a = address;
  for (const char* prefix : {"dns:///", "ipv4:", "ipv6:"})
    if (a.rfind(prefix, 0) == 0) a = a.substr(std::strlen(prefix));
  const auto colon = a.rfind(':');
  if (colon == std::string::npos || colon == 0) return -1;
  std::string host = a.substr(0, colon);
  const std::string port = a.substr(colon + 1);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  addrinfo hints{};
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  if (::getaddrinfo(host.c_str(), port.c_str(), &hints, &res) != 0 || res == nullptr) return -1;
  const int fd = ::socket(res->ai_family, SOCK_STREAM, 0);
  int rc = -1;
  if (fd >= 0) {
    ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
    rc = ::connect(fd, res->ai_addr, res->ai_addrlen);
  }
  ::freeaddrinfo(res);
  if (fd < 0) return -1;
  if (rc != 0 && errno == EINPROGRESS) {
    pollfd p{fd, POLLOUT, 0};
    const auto left_ms =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    int err = 0;
    socklen_t len = sizeof(err);
    if (left_ms.count() > 0 && ::poll(&p, 1, static_cast<int>(left_ms.count())) == 1 &&
        ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) == 0 && err == 0)
      rc = 0;
  }
  if (rc != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

/// Waits for what OpenSSL asked for (`ssl_error` WANT_READ / WANT_WRITE); false on timeout.
bool waitFor(int fd, int ssl_error, Clock::time_point deadline) {
  pollfd p{fd, static_cast<short>(ssl_error == SSL_ERROR_WANT_WRITE ? POLLOUT : POLLIN), 0};
  const auto left_ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
  return left_ms.count() > 0 && ::poll(&p, 1, static_cast<int>(left_ms.count())) == 1;
}

/// What the OpenSSL error queue says about the far end: the TLS alert it sent (-1: none) and
/// whether its answer was not TLS at all.
struct FarEndError {
  int alert = -1;
  bool not_tls = false;
};

FarEndError drainErrors() {
  FarEndError f;
  while (const unsigned long e = ERR_get_error()) {
    if (ERR_GET_LIB(e) != ERR_LIB_SSL) continue;
    const int reason = ERR_GET_REASON(e);
    if (reason >= SSL_AD_REASON_OFFSET && reason < SSL_AD_REASON_OFFSET + 256)
      f.alert = reason - SSL_AD_REASON_OFFSET;
    if (reason == SSL_R_WRONG_VERSION_NUMBER || reason == SSL_R_PACKET_LENGTH_TOO_LONG ||
        reason == SSL_R_UNKNOWN_PROTOCOL)
      f.not_tls = true;
  }
  return f;
}

/// The message for an alert the far end sent, "" for alerts that say nothing about our
/// configuration (internal error, user cancelled).
std::string alertMessage(int alert, const std::string& far_end, const TlsOptions& tls) {
  if (alert < 0 || alert == SSL_AD_INTERNAL_ERROR || alert == SSL_AD_USER_CANCELLED ||
      alert == SSL_AD_CLOSE_NOTIFY)
    return "";
  const std::string desc = SSL_alert_desc_string_long(alert);
  std::string hint;
  switch (alert) {
    case SSL_AD_UNKNOWN_CA:
      hint = ": it is not signed by the CA " + far_end + " trusts (another deployment's?)";
      break;
    case SSL_AD_CERTIFICATE_EXPIRED:
      hint = ": " + far_end + " says it has expired (`mapfuse certs` makes new ones)";
      break;
    case SSL_AD_BAD_CERTIFICATE:
    case SSL_AD_UNSUPPORTED_CERTIFICATE:
    case SSL_AD_CERTIFICATE_UNKNOWN:
    case SSL_AD_ACCESS_DENIED:
      hint = ": " + far_end + " does not accept it";
      break;
    default:
      break;
  }
  return far_end + " refused the TLS handshake with this process's certificate " + tls.cert_file +
         " (TLS alert '" + desc + "')" + hint;
}

/// Why the far end's certificate fails verification, "" when it passes.
std::string serverCertificateProblem(long result, X509* peer, const std::string& far_end,
                                     const std::string& expected_name, const TlsOptions& tls) {
  if (result == X509_V_OK) return "";
  const std::string whose =
      "the certificate of " + far_end + " (" + describeCertificate(peer) + ")";
  if (result == X509_V_ERR_HOSTNAME_MISMATCH)
    return "the certificate at this address is that of " + commonName(peer) + ", not of " +
           expected_name +
           (expected_name == kServerName
                ? ": is the address that of the server (`mapfuse serve`)?"
                : ": is the address in --peers that of " + expected_name + "?");
  if (result == X509_V_ERR_CERT_HAS_EXPIRED)
    return whose + " expired on " + timeText(X509_get0_notAfter(peer)) +
           ": it needs new certificates (`mapfuse certs`)";
  if (result == X509_V_ERR_CERT_NOT_YET_VALID)
    return whose + " is not valid before " + timeText(X509_get0_notBefore(peer)) +
           ": check the clocks of both machines";
  if (untrusted(static_cast<int>(result)))
    return whose + " is not signed by the CA in " + tls.ca_file +
           " (--tls-ca): it and this process use different deployments' certificates; give both "
           "the files of one `mapfuse certs` folder";
  return whose + " fails verification against " + tls.ca_file +
         " (--tls-ca): " + X509_verify_cert_error_string(result);
}

}  // namespace

namespace {

struct ProbeResult {
  std::string verdict;
  /// The handshake completed and the far end closed the connection at once without a word:
  /// what a gRPC server whose TLS layer refused our certificate does (it sends no alert).
  bool closed_after_handshake = false;
};

/// OpenSSL writes to the probe's socket with write(): a far end that closed it (a link cut, a
/// proxy refusing connections) would raise SIGPIPE, whose default action ends the process. The
/// signal is blocked on this thread for the probe, and one raised meanwhile is taken, not
/// delivered.
class SigpipeBlocked {
 public:
  SigpipeBlocked() {
    sigemptyset(&pipe_);
    sigaddset(&pipe_, SIGPIPE);
    pthread_sigmask(SIG_BLOCK, &pipe_, &old_);
  }
  ~SigpipeBlocked() {
    const timespec zero{0, 0};
    while (sigtimedwait(&pipe_, nullptr, &zero) > 0) {
    }
    pthread_sigmask(SIG_SETMASK, &old_, nullptr);
  }
  SigpipeBlocked(const SigpipeBlocked&) = delete;
  SigpipeBlocked& operator=(const SigpipeBlocked&) = delete;

 private:
  sigset_t pipe_, old_;
};

ProbeResult probeOnce(const std::string& address, const TlsOptions& tls,
                      const std::string& expected_name, double timeout_s) {
  const SigpipeBlocked no_sigpipe;
  const auto deadline =
      Clock::now() + std::chrono::milliseconds(static_cast<long long>(timeout_s * 1e3));
  const std::string far_end =
      (expected_name == kServerName ? std::string("the server") : expected_name) + " at " + address;
  ERR_clear_error();
  std::unique_ptr<SSL_CTX, decltype(&SSL_CTX_free)> ctx(SSL_CTX_new(TLS_client_method()),
                                                        SSL_CTX_free);
  if (!ctx) return {};
  SSL_CTX_set_min_proto_version(ctx.get(), TLS1_2_VERSION);
  for (const auto& c : readCertificates(readFile(tls.ca_file)))
    X509_STORE_add_cert(SSL_CTX_get_cert_store(ctx.get()), c.get());
  if (SSL_CTX_use_certificate_chain_file(ctx.get(), tls.cert_file.c_str()) != 1 ||
      SSL_CTX_use_PrivateKey_file(ctx.get(), tls.key_file.c_str(), SSL_FILETYPE_PEM) != 1) {
    ERR_clear_error();
    return {};  // checkOwnCertificate reports what is wrong with our own files
  }
  // Verification is recorded, not enforced, so that the handshake completes and the result can
  // be read; nothing is sent over this connection.
  SSL_CTX_set_verify(ctx.get(), SSL_VERIFY_NONE, nullptr);
  static const unsigned char kAlpn[] = {2, 'h', '2'};
  SSL_CTX_set_alpn_protos(ctx.get(), kAlpn, sizeof(kAlpn));

  const int fd = connectTo(address, deadline);
  if (fd < 0) return {};  // nothing listens (yet): unreachable, not misconfigured
  std::unique_ptr<SSL, decltype(&SSL_free)> ssl(SSL_new(ctx.get()), SSL_free);
  ProbeResult result;
  std::string& verdict = result.verdict;
  if (ssl) {
    SSL_set_fd(ssl.get(), fd);
    SSL_set_tlsext_host_name(ssl.get(), expected_name.c_str());
    SSL_set1_host(ssl.get(), expected_name.c_str());
    bool connected = false;
    for (;;) {
      const int r = SSL_connect(ssl.get());
      if (r == 1) {
        connected = true;
        break;
      }
      const int e = SSL_get_error(ssl.get(), r);
      if ((e == SSL_ERROR_WANT_READ || e == SSL_ERROR_WANT_WRITE) && waitFor(fd, e, deadline))
        continue;
      const FarEndError f = drainErrors();
      if (f.not_tls)
        verdict = far_end + " does not speak TLS (was it started with --insecure?)";
      else
        verdict = alertMessage(f.alert, far_end, tls);
      break;
    }
    if (connected) {
      std::unique_ptr<X509, decltype(&X509_free)> peer(SSL_get1_peer_certificate(ssl.get()),
                                                       X509_free);
      verdict = serverCertificateProblem(SSL_get_verify_result(ssl.get()), peer.get(), far_end,
                                         expected_name, tls);
      if (verdict.empty()) {
        // With TLS 1.3 a far end that refuses our certificate says so after its own Finished:
        // read what comes next (a server's first HTTP/2 frame, or that alert) for up to 1 s.
        const auto read_until = std::min(deadline, Clock::now() + std::chrono::seconds(1));
        char byte = 0;
        for (;;) {
          const int r = SSL_read(ssl.get(), &byte, 1);
          if (r > 0) break;
          const int e = SSL_get_error(ssl.get(), r);
          if (e == SSL_ERROR_WANT_READ || e == SSL_ERROR_WANT_WRITE) {
            if (waitFor(fd, e, read_until)) continue;
            break;  // silence: a server waiting for our first HTTP/2 frame
          }
          verdict = alertMessage(drainErrors().alert, far_end, tls);
          result.closed_after_handshake = verdict.empty();
          break;
        }
      }
    }
  }
  ERR_clear_error();
  ::close(fd);
  return result;
}

}  // namespace

std::string probeTls(const std::string& address, const TlsOptions& tls,
                     const std::string& expected_name, double timeout_s) {
  if (tls.insecure) return "";
  const ProbeResult first = probeOnce(address, tls, expected_name, timeout_s);
  if (!first.verdict.empty() || !first.closed_after_handshake) return first.verdict;
  // Once could be a server going down at that moment; twice in a row is its answer.
  if (!probeOnce(address, tls, expected_name, timeout_s).closed_after_handshake) return "";
  const std::string far_end =
      (expected_name == kServerName ? std::string("the server") : expected_name) + " at " + address;
  return far_end +
         " completed the TLS handshake and then closed the connection at once, twice: "
         "it refuses this process's certificate " +
         tls.cert_file +
         " without saying why (is it signed by the CA the far end trusts, and not expired? the "
         "far end's log says which)";
}

}  // namespace mapfuse::net
