#pragma once
// Outputs are written to a temporary name beside the target and renamed on success, so a crash or
// an error never leaves a half-written file (DESIGN §5).
#include <string>

namespace mapfuse {

class AtomicFile {
 public:
  /// Reserves "<dir>/.<name>.tmp-<pid>-<n>" beside `path`. The directory must exist (IoError).
  explicit AtomicFile(std::string path);
  ~AtomicFile();  ///< removes the temporary file unless commit() succeeded
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  const std::string& tempPath() const { return temp_; }
  const std::string& path() const { return path_; }
  /// fsyncs and renames the temporary file onto path; throws IoError if it does not exist.
  void commit();

 private:
  std::string path_;
  std::string temp_;
  bool committed_ = false;
};

/// Writes `content` to `path` atomically; throws IoError naming the path on failure.
void writeFileAtomically(const std::string& path, const std::string& content);
/// Reads a whole file; throws IoError naming the path.
std::string readFile(const std::string& path);

}  // namespace mapfuse
