#pragma once
// Exporter: writes the fused map (DESIGN §1.10). Types `ply` and `pcd` (io/builtins.hpp).
#include <string>

#include "mapfuse/core/point_cloud.hpp"
#include "mapfuse/io/point_cloud_io.hpp"

namespace mapfuse {

class Exporter {
 public:
  static constexpr const char* kInterfaceName = "exporter";
  virtual ~Exporter() = default;

  /// Writes `cloud` to `path` atomically; throws IoError naming the path on failure.
  void write(const PointCloudRGB& cloud, const std::string& path) const;
  /// The file extension this exporter writes, with the dot (".ply").
  std::string extension() const { return doExtension(); }

 protected:
  virtual void doWrite(const PointCloudRGB& cloud, const std::string& path) const = 0;
  virtual std::string doExtension() const = 0;
};

}  // namespace mapfuse

namespace mapfuse::io {

struct PlyExporterParams {
  bool binary = true;
  template <class V>
  void visit(V& v) {
    v.param("binary", binary, "", "Binary little-endian PLY (false: ASCII).");
  }
  std::string validate() const { return ""; }
};

class PlyExporter final : public Exporter {
 public:
  using Params = PlyExporterParams;
  explicit PlyExporter(Params p) : p_(p) {}

 protected:
  void doWrite(const PointCloudRGB& cloud, const std::string& path) const override {
    writePly(cloud, path, p_.binary);
  }
  std::string doExtension() const override { return ".ply"; }

 private:
  Params p_;
};

struct PcdExporterParams {
  bool binary = true;
  bool compressed = false;
  template <class V>
  void visit(V& v) {
    v.param("binary", binary, "", "Binary PCD (false: ASCII).");
    v.param("compressed", compressed, "", "LZF-compressed binary PCD (needs binary: true).");
  }
  std::string validate() const {
    return compressed && !binary ? "compressed: true needs binary: true" : "";
  }
};

class PcdExporter final : public Exporter {
 public:
  using Params = PcdExporterParams;
  explicit PcdExporter(Params p) : p_(p) {}

 protected:
  void doWrite(const PointCloudRGB& cloud, const std::string& path) const override {
    writePcd(cloud, path,
             !p_.binary ? PcdEncoding::kAscii
                        : (p_.compressed ? PcdEncoding::kBinaryCompressed : PcdEncoding::kBinary));
  }
  std::string doExtension() const override { return ".pcd"; }

 private:
  Params p_;
};

}  // namespace mapfuse::io
