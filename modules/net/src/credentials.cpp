#include <cstdio>
#include <memory>

#include <openssl/pem.h>
#include <openssl/x509.h>

#include "credentials_grpc.hpp"
#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "tls_check.hpp"

namespace mapfuse::net {

std::string TlsOptions::validate() const {
  if (insecure) {
    if (!ca_file.empty() || !cert_file.empty() || !key_file.empty())
      return "--insecure and TLS files together: choose one";
    return "";
  }
  if (ca_file.empty() || cert_file.empty() || key_file.empty())
    return "TLS needs --tls-ca, --tls-cert and --tls-key (or --insecure, explicitly)";
  for (const auto* f : {&ca_file, &cert_file, &key_file})
    if (!std::filesystem::exists(*f)) return *f + ": no such file";
  return checkOwnCertificate(*this);
}

std::string robotName(int robot) {
  return "robot-" + std::to_string(robot);
}

int robotIdOfName(const std::string& cn) {
  if (cn == kServerName) return 0;
  if (cn.rfind("robot-", 0) != 0 || cn.size() == 6 || cn.size() > 15) return -1;
  int id = 0;
  for (std::size_t i = 6; i < cn.size(); ++i) {
    if (cn[i] < '0' || cn[i] > '9') return -1;
    id = id * 10 + (cn[i] - '0');
  }
  return id > 0 ? id : -1;
}

int robotIdOfCertificate(const std::string& cert_file) {
  const std::string pem = readFile(cert_file);
  std::unique_ptr<BIO, decltype(&BIO_free)> bio(
      BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())), BIO_free);
  std::unique_ptr<X509, decltype(&X509_free)> cert(
      PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr), X509_free);
  if (!cert) throw IoError(cert_file + ": not a PEM certificate");
  char cn[256] = {0};
  if (X509_NAME_get_text_by_NID(X509_get_subject_name(cert.get()), NID_commonName, cn,
                                sizeof(cn)) <= 0)
    throw IoError(cert_file + ": certificate has no common name");
  return robotIdOfName(cn);
}

std::shared_ptr<grpc::ServerCredentials> serverCredentials(const TlsOptions& tls) {
  if (tls.insecure) return grpc::InsecureServerCredentials();
  // The handshake proves that the client holds the key of the certificate it presents; the
  // certificate itself is checked against the CA by CallerCheck on every call, before the
  // service does anything, so that a refused caller learns why (gRPC's own check would end the
  // handshake with a closed socket, which the caller cannot tell from a server restarting) and
  // the log names it. A caller without a certificate is refused the same way.
  grpc::SslServerCredentialsOptions o(GRPC_SSL_REQUEST_CLIENT_CERTIFICATE_BUT_DONT_VERIFY);
  o.pem_root_certs = readFile(tls.ca_file);
  o.pem_key_cert_pairs.push_back({readFile(tls.key_file), readFile(tls.cert_file)});
  return grpc::SslServerCredentials(o);
}

std::shared_ptr<grpc::Channel> makeChannel(const std::string& address, const TlsOptions& tls,
                                           const std::string& expected_name) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(kMaxGrpcMessageBytes);
  args.SetMaxSendMessageSize(kMaxGrpcMessageBytes);
  // gRPC's connection backoff (doc/connection-backoff.md): an attempt may take
  // max(MIN_RECONNECT_BACKOFF, current backoff) — TCP connect *and* TLS handshake — and the next
  // one starts a backoff after the previous started. The minimum is therefore the connect
  // timeout: 20 s (gRPC's default), since a TLS handshake with a server that is busy restarting on
  // a loaded machine takes seconds (with 200 ms every attempt was cut, "tcp handshaker shutdown",
  // for minutes: issue 9). Attempts start 1 s apart, growing to 5 s (not gRPC's 2 minutes), so a
  // restarted server is found within 5 s of listening again.
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, kConnectTimeoutMs);
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 1000);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 5000);
  if (tls.insecure)
    return grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
  grpc::SslCredentialsOptions o;
  o.pem_root_certs = readFile(tls.ca_file);
  o.pem_private_key = readFile(tls.key_file);
  o.pem_cert_chain = readFile(tls.cert_file);
  // The name the far end's certificate must carry: who we mean to talk to, whatever the address.
  args.SetSslTargetNameOverride(expected_name);
  return grpc::CreateCustomChannel(address, grpc::SslCredentials(o), args);
}

CallerCheck::CallerCheck(const TlsOptions& tls) {
  if (!tls.insecure) checker_ = std::make_unique<CertificateChecker>(tls.ca_file);
}

CallerCheck::~CallerCheck() = default;

CallerCheck::Caller CallerCheck::identify(const grpc::ServerContext& context) const {
  Caller c;
  if (!checker_) return c;
  const auto auth = context.auth_context();
  const auto pem = auth ? auth->FindPropertyValues(GRPC_X509_PEM_CERT_PROPERTY_NAME)
                        : std::vector<grpc::string_ref>();
  if (pem.size() != 1) {
    c.refusal = "no certificate";
    return c;
  }
  // The handshake did not check the certificate (serverCredentials): nothing of it is trusted
  // before this check, not even its name.
  c.refusal = checker_->check(std::string(pem[0].data(), pem[0].size()));
  if (!c.refusal.empty()) return c;
  const auto names = auth->FindPropertyValues(GRPC_X509_CN_PROPERTY_NAME);
  if (names.size() == 1) c.robot = robotIdOfName(std::string(names[0].data(), names[0].size()));
  if (c.robot < 0) c.refusal = "its certificate names no robot of this deployment";
  return c;
}

std::string describeCaller(const grpc::ServerContext& context) {
  std::string who = context.peer();
  const auto auth = context.auth_context();
  if (auth && auth->IsPeerAuthenticated()) {
    const auto names = auth->FindPropertyValues(GRPC_X509_CN_PROPERTY_NAME);
    if (!names.empty()) who += " (" + std::string(names[0].data(), names[0].size()) + ")";
  } else {
    who += " (no certificate)";
  }
  return who;
}

}  // namespace mapfuse::net
