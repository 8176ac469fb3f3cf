// `mapfuse certs`: a per-deployment CA and per-robot certificates, with the OpenSSL C API.
#include <sys/stat.h>

#include <memory>
#include <string>
#include <vector>

#include <openssl/bn.h>
#include <openssl/ec.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/net/credentials.hpp"

namespace mapfuse::net {
namespace {

using Key = std::unique_ptr<EVP_PKEY, decltype(&EVP_PKEY_free)>;
using Cert = std::unique_ptr<X509, decltype(&X509_free)>;

[[noreturn]] void fail(const std::string& what) {
  throw IoError("certificates: " + what);
}

Key newKey() {
  Key key(EVP_EC_gen("P-256"), EVP_PKEY_free);
  if (!key) fail("cannot generate an EC P-256 key");
  return key;
}

void addExtension(X509* cert, X509* issuer, int nid, const std::string& value) {
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, issuer, cert, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, nid, value.c_str());
  if (ext == nullptr) fail("bad extension '" + value + "'");
  X509_add_ext(cert, ext, -1);
  X509_EXTENSION_free(ext);
}

/// A certificate for `key` named `cn`, signed by (issuer, issuer_key), or self-signed when
/// issuer is null.
Cert makeCertificate(EVP_PKEY* key, const std::string& cn, X509* issuer, EVP_PKEY* issuer_key,
                     bool ca, const std::string& san, int days) {
  Cert cert(X509_new(), X509_free);
  X509_set_version(cert.get(), 2);
  std::unique_ptr<BIGNUM, decltype(&BN_free)> serial(BN_new(), BN_free);
  BN_rand(serial.get(), 127, BN_RAND_TOP_ANY, BN_RAND_BOTTOM_ANY);
  BN_to_ASN1_INTEGER(serial.get(), X509_get_serialNumber(cert.get()));
  X509_gmtime_adj(X509_getm_notBefore(cert.get()), -3600);
  X509_gmtime_adj(X509_getm_notAfter(cert.get()), static_cast<long>(days) * 86400);
  X509_set_pubkey(cert.get(), key);
  X509_NAME* name = X509_get_subject_name(cert.get());
  X509_NAME_add_entry_by_txt(name, "O", MBSTRING_ASC,
                             reinterpret_cast<const unsigned char*>("mapfuse deployment"), -1, -1,
                             0);
  X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_ASC,
                             reinterpret_cast<const unsigned char*>(cn.c_str()), -1, -1, 0);
  X509* signer = issuer ? issuer : cert.get();
  X509_set_issuer_name(cert.get(), X509_get_subject_name(signer));
  addExtension(cert.get(), signer, NID_subject_key_identifier, "hash");
  addExtension(cert.get(), signer, NID_authority_key_identifier, "keyid:always");
  if (ca) {
    addExtension(cert.get(), signer, NID_basic_constraints, "critical,CA:TRUE,pathlen:0");
    addExtension(cert.get(), signer, NID_key_usage, "critical,keyCertSign,cRLSign");
  } else {
    addExtension(cert.get(), signer, NID_basic_constraints, "critical,CA:FALSE");
    addExtension(cert.get(), signer, NID_key_usage, "critical,digitalSignature,keyAgreement");
    // Robots are clients of the server and servers of their peers.
    addExtension(cert.get(), signer, NID_ext_key_usage, "serverAuth,clientAuth");
    addExtension(cert.get(), signer, NID_subject_alt_name, san);
  }
  if (X509_sign(cert.get(), issuer_key ? issuer_key : key, EVP_sha256()) == 0)
    fail("cannot sign the certificate of " + cn);
  return cert;
}

std::string pem(X509* cert) {
  std::unique_ptr<BIO, decltype(&BIO_free)> bio(BIO_new(BIO_s_mem()), BIO_free);
  PEM_write_bio_X509(bio.get(), cert);
  char* data = nullptr;
  const long n = BIO_get_mem_data(bio.get(), &data);
  return std::string(data, static_cast<std::size_t>(n));
}

std::string pem(EVP_PKEY* key) {
  std::unique_ptr<BIO, decltype(&BIO_free)> bio(BIO_new(BIO_s_mem()), BIO_free);
  PEM_write_bio_PrivateKey(bio.get(), key, nullptr, nullptr, 0, nullptr, nullptr);
  char* data = nullptr;
  const long n = BIO_get_mem_data(bio.get(), &data);
  return std::string(data, static_cast<std::size_t>(n));
}

void writeKey(const std::filesystem::path& path, EVP_PKEY* key) {
  writeFileAtomically(path.string(), pem(key));
  ::chmod(path.c_str(), 0600);
}

}  // namespace

std::vector<std::string> createDeploymentCertificates(const std::filesystem::path& dir,
                                                      const std::vector<int>& robots, int days) {
  if (days < 1) throw InputError("certificates: validity must be at least one day");
  for (const int r : robots)
    if (r < 1) throw InputError("certificates: robot ids are positive, got " + std::to_string(r));
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) fail(dir.string() + ": " + ec.message());
  std::vector<std::string> written;

  const auto ca_cert_file = dir / "ca.pem", ca_key_file = dir / "ca.key";
  Key ca_key(nullptr, EVP_PKEY_free);
  Cert ca(nullptr, X509_free);
  if (std::filesystem::exists(ca_cert_file) && std::filesystem::exists(ca_key_file)) {
    const std::string cert_text = readFile(ca_cert_file.string());
    const std::string key_text = readFile(ca_key_file.string());
    std::unique_ptr<BIO, decltype(&BIO_free)> cb(
        BIO_new_mem_buf(cert_text.data(), static_cast<int>(cert_text.size())), BIO_free);
    std::unique_ptr<BIO, decltype(&BIO_free)> kb(
        BIO_new_mem_buf(key_text.data(), static_cast<int>(key_text.size())), BIO_free);
    ca.reset(PEM_read_bio_X509(cb.get(), nullptr, nullptr, nullptr));
    ca_key.reset(PEM_read_bio_PrivateKey(kb.get(), nullptr, nullptr, nullptr));
    if (!ca || !ca_key) fail(dir.string() + ": unreadable ca.pem / ca.key");
  } else {
    ca_key = newKey();
    ca = makeCertificate(ca_key.get(), "mapfuse deployment CA", nullptr, nullptr, true, "", days);
    writeKey(ca_key_file, ca_key.get());
    writeFileAtomically(ca_cert_file.string(), pem(ca.get()));
    written.push_back(ca_cert_file.string());
    written.push_back(ca_key_file.string());
  }

  auto issue = [&](const std::string& cn, const std::string& san) {
    Key key = newKey();
    Cert cert = makeCertificate(key.get(), cn, ca.get(), ca_key.get(), false, san, days);
    writeKey(dir / (cn == kServerName ? "server.key" : cn + ".key"), key.get());
    const auto cert_file = dir / (cn == kServerName ? "server.pem" : cn + ".pem");
    writeFileAtomically(cert_file.string(), pem(cert.get()));
    written.push_back(cert_file.string());
  };
  issue(kServerName, std::string("DNS:") + kServerName + ",DNS:localhost,IP:127.0.0.1");
  for (const int r : robots)
    issue(robotName(r), "DNS:" + robotName(r) + ",URI:mapfuse:robot:" + std::to_string(r) +
                            ",DNS:localhost,IP:127.0.0.1");
  return written;
}

}  // namespace mapfuse::net
