#pragma once
// Client of the server's DownloadResults (docs/distributed.md, `mapfuse download`): fetches the
// fused outputs into a folder, each file written atomically (a temporary name, renamed once its
// last piece arrived), so a cut stream or a crash never leaves a half-written output.
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "mapfuse/net/credentials.hpp"
#include "mapfuse/net/grpc_transport.hpp"

namespace mapfuse::net {

struct DownloadOptions {
  std::string server_address;  ///< HOST:PORT of `mapfuse serve`
  TlsOptions tls;              ///< any certificate of the deployment (a robot's or the server's)
  RetryPolicy retry;
  /// Wait this long for the server to finish its fusion (polling its status); 0: fail at once
  /// when it has not fused yet.
  double wait_for_fusion_s = 0.0;
};

/// An output of a fusion that could not be written, and why (the others were written).
struct FailedOutput {
  std::string name;  ///< e.g. "snapshots"
  std::string reason;
};

struct DownloadReport {
  std::vector<std::string> files;  ///< written, in the order received
  std::size_t bytes = 0;
  std::vector<FailedOutput> failed;  ///< outputs the server's fusion failed to write (partial)
};

/// Downloads every output of the server's last fusion into `out_dir` (created if needed), under
/// the names relative to the server's output folder; a partial fusion's failed outputs are in
/// the report. Throws UnavailableError when the server stays unreachable, has not fused (in
/// time) or its fusion failed (at once, with the server's reason, even while waiting),
/// ConfigError when TLS is misconfigured or the server refuses our certificate, InputError when
/// it sends a name outside `out_dir` or pieces out of order, IoError when a file cannot be
/// written.
DownloadReport downloadResults(const DownloadOptions& options,
                               const std::filesystem::path& out_dir);

}  // namespace mapfuse::net
