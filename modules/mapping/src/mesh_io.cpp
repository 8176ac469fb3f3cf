// Coloured triangle meshes to and from PLY. Writing is our own (binary little-endian, the layout
// MeshLab, CloudCompare, Open3D and pcl::io::loadPolygonFilePLY read); reading goes through PCL's
// PLY parser, which also takes point-only files.
#include <pcl/PolygonMesh.h>
#include <pcl/conversions.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/mapping/map_geometry.hpp"

namespace mapfuse::mapping {

void writeMeshPly(const TriangleMesh& mesh, const std::string& path) {
  const auto& V = mesh.vertices;
  const bool has_color = V.colors.size() == V.points.size();
  AtomicFile out(path);
  {
    std::ofstream f(out.tempPath(), std::ios::binary);
    if (!f) throw IoError("cannot write mesh '" + path + "'");
    f << "ply\nformat binary_little_endian 1.0\ncomment mapfuse tsdf mesh\n"
      << "element vertex " << V.points.size() << "\n"
      << "property float x\nproperty float y\nproperty float z\n"
      << "property uchar red\nproperty uchar green\nproperty uchar blue\n"
      << "element face " << mesh.triangles.size() << "\n"
      << "property list uchar int vertex_indices\nend_header\n";
    std::vector<char> buf;
    buf.reserve(V.points.size() * 15);
    for (std::size_t i = 0; i < V.points.size(); ++i) {
      char rec[15];
      std::memcpy(rec, V.points[i].data(), 12);
      const std::array<std::uint8_t, 3> c =
          has_color ? V.colors[i] : std::array<std::uint8_t, 3>{200, 200, 200};
      std::memcpy(rec + 12, c.data(), 3);
      buf.insert(buf.end(), rec, rec + 15);
    }
    f.write(buf.data(), static_cast<std::streamsize>(buf.size()));
    buf.clear();
    buf.reserve(mesh.triangles.size() * 13);
    for (const auto& t : mesh.triangles) {
      char rec[13];
      rec[0] = 3;
      for (int k = 0; k < 3; ++k) {
        const auto idx = static_cast<std::int32_t>(t[k]);
        std::memcpy(rec + 1 + 4 * k, &idx, 4);
      }
      buf.insert(buf.end(), rec, rec + 13);
    }
    f.write(buf.data(), static_cast<std::streamsize>(buf.size()));
    f.flush();
    if (!f) throw IoError("cannot write mesh '" + path + "' (disk full?)");
  }
  out.commit();
}

TriangleMesh readMeshPly(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw IoError("mesh '" + path + "' does not exist");
  pcl::PolygonMesh pm;
  pcl::PLYReader reader;
  if (reader.read(path, pm) < 0)
    throw IoError("cannot read PLY '" + path + "' (malformed or not a PLY file)");
  bool has_x = false, has_rgb = false;
  for (const auto& f : pm.cloud.fields) {
    has_x = has_x || f.name == "x";
    has_rgb = has_rgb || f.name == "rgb" || f.name == "rgba";
  }
  if (!has_x) throw IoError("PLY '" + path + "' has no x/y/z vertex properties");
  TriangleMesh mesh;
  const std::size_t n = static_cast<std::size_t>(pm.cloud.width) * pm.cloud.height;
  mesh.vertices.reserve(n);
  if (has_rgb) {
    pcl::PointCloud<pcl::PointXYZRGB> cloud;
    pcl::fromPCLPointCloud2(pm.cloud, cloud);
    for (const auto& p : cloud.points) {
      mesh.vertices.points.emplace_back(p.x, p.y, p.z);
      mesh.vertices.colors.push_back({p.r, p.g, p.b});
    }
  } else {
    pcl::PointCloud<pcl::PointXYZ> cloud;
    pcl::fromPCLPointCloud2(pm.cloud, cloud);
    for (const auto& p : cloud.points) {
      mesh.vertices.points.emplace_back(p.x, p.y, p.z);
      mesh.vertices.colors.push_back({255, 255, 255});
    }
  }
  const auto nv = static_cast<std::uint32_t>(mesh.vertices.points.size());
  for (const auto& poly : pm.polygons) {
    const auto& v = poly.vertices;
    for (std::size_t k = 1; k + 1 < v.size(); ++k) {  // fan-triangulate polygons
      const std::array<std::uint32_t, 3> t{static_cast<std::uint32_t>(v[0]),
                                           static_cast<std::uint32_t>(v[k]),
                                           static_cast<std::uint32_t>(v[k + 1])};
      if (t[0] >= nv || t[1] >= nv || t[2] >= nv)
        throw IoError("PLY '" + path + "': a face refers to vertex " +
                      std::to_string(std::max({t[0], t[1], t[2]})) + " of " + std::to_string(nv));
      mesh.triangles.push_back(t);
    }
  }
  return mesh;
}

}  // namespace mapfuse::mapping
