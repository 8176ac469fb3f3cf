#pragma once
// The mutual-TLS options of `serve`, `agent` and `download` (docs/distributed.md).
#include <string>

#include <CLI/CLI.hpp>

#include "mapfuse/core/error.hpp"
#include "mapfuse/net/credentials.hpp"

namespace mapfuse::cli {

/// --tls-ca/--tls-cert/--tls-key or --insecure.
inline void addTlsOptions(CLI::App* cmd, net::TlsOptions& tls) {
  cmd->add_option("--tls-ca", tls.ca_file, "Deployment CA certificate (mapfuse certs)");
  cmd->add_option("--tls-cert", tls.cert_file, "This process's certificate");
  cmd->add_option("--tls-key", tls.key_file, "Its private key");
  cmd->add_flag("--insecure", tls.insecure,
                "No TLS and no authentication (trusted networks and tests only)");
}

/// Refuses a combination TlsOptions::validate rejects (ConfigError naming it).
inline void checkTls(const net::TlsOptions& tls) {
  if (const std::string why = tls.validate(); !why.empty()) throw ConfigError(why);
}

}  // namespace mapfuse::cli
