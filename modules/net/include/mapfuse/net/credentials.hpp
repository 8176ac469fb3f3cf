#pragma once
// Mutual TLS for the server and the robots' peer services (docs/distributed.md "Security").
// A deployment has one CA (`mapfuse certs`); the server holds server.pem (CN mapfuse-server),
// robot N holds robot-N.pem (CN robot-N). Every connection verifies both ends against the CA, and
// a client's robot id is read from its certificate, never from its messages.
#include <filesystem>
#include <string>
#include <vector>

namespace mapfuse::net {

struct TlsOptions {
  bool insecure = false;  ///< plaintext, no authentication: only when asked for explicitly
  std::string ca_file;    ///< the deployment's CA certificate (PEM)
  std::string cert_file;  ///< this process's certificate (PEM)
  std::string key_file;   ///< its private key (PEM)

  /// "" when usable, else what is wrong (missing files, neither TLS nor --insecure).
  std::string validate() const;
};

/// Certificate common names of a deployment.
inline constexpr const char* kServerName = "mapfuse-server";
std::string robotName(int robot);  ///< "robot-<id>"
/// Robot id of a common name "robot-<id>", 0 for kServerName, -1 otherwise.
int robotIdOfName(const std::string& common_name);
/// Robot id in a PEM certificate file (its CN); throws IoError when unreadable.
int robotIdOfCertificate(const std::string& cert_file);

/// Creates a per-deployment CA and certificates in `dir`: ca.pem/ca.key, server.pem/server.key,
/// robot-<id>.pem/.key for each robot (keys mode 0600; EC P-256, SHA-256, valid `days`). The
/// robot id is the CN and a SAN (DNS:robot-<id>, URI:mapfuse:robot:<id>); every certificate also
/// names localhost and 127.0.0.1. Reuses an existing CA in `dir` (so robots can be added later).
/// Returns the files written. Throws IoError / InputError.
std::vector<std::string> createDeploymentCertificates(const std::filesystem::path& dir,
                                                      const std::vector<int>& robots,
                                                      int days = 825);

}  // namespace mapfuse::net
