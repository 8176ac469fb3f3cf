#include "mapfuse/io/point_cloud_io.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <sstream>
#include <vector>

#include <pcl/PCLPointCloud2.h>
#include <pcl/common/io.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "pcd_reader.hpp"

namespace mapfuse::io {
namespace {

namespace fs = std::filesystem;

template <class PointT>
pcl::PointCloud<PointT> toPcl(const PointCloudRGB& in) {
  pcl::PointCloud<PointT> out;
  out.resize(in.size());
  const bool colored = in.colors.size() == in.size();
  for (std::size_t i = 0; i < in.size(); ++i) {
    PointT& p = out[i];
    p.x = in.points[i].x();
    p.y = in.points[i].y();
    p.z = in.points[i].z();
    if (colored) {
      p.r = in.colors[i][0];
      p.g = in.colors[i][1];
      p.b = in.colors[i][2];
    } else {
      p.r = p.g = p.b = 255;
    }
    p.a = 255;
    if constexpr (std::is_same_v<PointT, pcl::PointXYZRGBNormal>) {
      p.normal_x = in.normals[i].x();
      p.normal_y = in.normals[i].y();
      p.normal_z = in.normals[i].z();
    }
  }
  out.width = static_cast<std::uint32_t>(in.size());
  out.height = 1;
  out.is_dense = true;
  return out;
}

void checkWritable(const PointCloudRGB& cloud, const std::string& path) {
  if (cloud.empty()) throw InputError("cannot write '" + path + "': the point cloud is empty");
  if (!cloud.colors.empty() && cloud.colors.size() != cloud.size())
    throw InputError("cannot write '" + path + "': " + std::to_string(cloud.size()) +
                     " points but " + std::to_string(cloud.colors.size()) + " colours");
  if (!cloud.normals.empty() && cloud.normals.size() != cloud.size())
    throw InputError("cannot write '" + path + "': " + std::to_string(cloud.size()) +
                     " points but " + std::to_string(cloud.normals.size()) + " normals");
}

/// Runs `save(temp_path, cloud)` for the right point type, reads the file back with `read`, and
/// renames on success.
template <class Save, class Read>
void saveAtomically(const PointCloudRGB& cloud, const std::string& path, const char* format,
                    Save&& save, Read&& read) {
  checkWritable(cloud, path);
  AtomicFile file(path);
  int rc = 0;
  try {
    rc = cloud.normals.empty() ? save(file.tempPath(), toPcl<pcl::PointXYZRGB>(cloud))
                               : save(file.tempPath(), toPcl<pcl::PointXYZRGBNormal>(cloud));
  } catch (const std::exception& e) {  // pcl::IOException and friends
    throw IoError("cannot write " + std::string(format) + " '" + path + "': " + e.what());
  }
  if (rc != 0)
    throw IoError("cannot write " + std::string(format) + " '" + path + "': pcl::io error " +
                  std::to_string(rc));
  // pcl::io does not check its writes: on a full disk it leaves a truncated file and returns 0.
  // Reading the file back is what tells a complete file from a cut one.
  std::size_t points = 0;
  try {
    points = read(file.tempPath()).size();
  } catch (const IoError&) {
  }
  if (points != cloud.size())
    throw IoError("cannot write " + std::string(format) + " '" + path + "': only " +
                  std::to_string(points) + " of " + std::to_string(cloud.size()) +
                  " points reached the file (disk full?)");
  file.commit();
}

void checkReadable(const std::string& path, const char* format) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw IoError(std::string("cannot read ") + format + " '" + path + "': file does not exist");
  if (fs::file_size(path, ec) == 0)
    throw IoError(std::string("cannot read ") + format + " '" + path +
                  "': file is empty (0 bytes)");
}

PointCloudRGB fromBlob(const pcl::PCLPointCloud2& blob, const std::string& path,
                       const char* format) {
  for (const char* f : {"x", "y", "z"})
    if (pcl::getFieldIndex(blob, f) < 0)
      throw IoError(std::string(format) + " '" + path + "' has no '" + f + "' field");
  const bool has_rgb =
      pcl::getFieldIndex(blob, "rgb") >= 0 || pcl::getFieldIndex(blob, "rgba") >= 0;
  const bool has_normals = pcl::getFieldIndex(blob, "normal_x") >= 0;
  PointCloudRGB out;
  // pcl::fromPCLPointCloud2 takes &cloud[0] of the converted cloud, undefined when it is empty.
  if (static_cast<std::uint64_t>(blob.width) * blob.height == 0) return out;
  // ... and copies every field of every point without bounds checks: a garbled header (repeated
  // FIELDS lines) left fields past the point or points past the data (fuzz finding
  // point_cloud/pcd-fields-past-data, ASan heap-buffer-overflow).
  const std::uint64_t row = std::uint64_t{blob.width} * blob.point_step;
  bool consistent = blob.row_step >= row && blob.data.size() / blob.height >= blob.row_step;
  for (const auto& f : blob.fields)
    consistent = consistent && f.count > 0 &&
                 f.offset + static_cast<std::uint64_t>(pcl::getFieldSize(f.datatype)) * f.count <=
                     blob.point_step;
  if (!consistent)
    throw IoError(std::string(format) + " '" + path + "': fields, point size (" +
                  std::to_string(blob.point_step) + " bytes) and data (" +
                  std::to_string(blob.data.size()) + " bytes) disagree");
  if (has_normals) {
    pcl::PointCloud<pcl::PointXYZRGBNormal> c;
    pcl::fromPCLPointCloud2(blob, c);
    out.reserve(c.size());
    out.normals.reserve(c.size());
    for (const auto& p : c) {
      out.points.emplace_back(p.x, p.y, p.z);
      out.colors.push_back(has_rgb ? std::array<std::uint8_t, 3>{p.r, p.g, p.b}
                                   : std::array<std::uint8_t, 3>{255, 255, 255});
      out.normals.emplace_back(p.normal_x, p.normal_y, p.normal_z);
    }
  } else {
    pcl::PointCloud<pcl::PointXYZRGB> c;
    pcl::fromPCLPointCloud2(blob, c);
    out.reserve(c.size());
    for (const auto& p : c) {
      out.points.emplace_back(p.x, p.y, p.z);
      out.colors.push_back(has_rgb ? std::array<std::uint8_t, 3>{p.r, p.g, p.b}
                                   : std::array<std::uint8_t, 3>{255, 255, 255});
    }
  }
  return out;
}

/// pcl::PLYReader skips header lines it does not understand and then parses the data against
/// what is left: a header whose "property uchar red" line was garbled made it write a colour
/// out of range and abort on an assertion (fuzz finding point_cloud/ply-garbled-header).
/// Refuse such headers: every line up to end_header must be ASCII and a PLY keyword line.
void checkPlyHeader(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  const auto refuse = [&](int number, const std::string& why) {
    throw IoError("cannot read PLY '" + path + "': header line " + std::to_string(number) + ": " +
                  why);
  };
  static const std::set<std::string> kTypes = {
      "char", "uchar", "short", "ushort", "int",   "uint",   "float",   "double",
      "int8", "uint8", "int16", "uint16", "int32", "uint32", "float32", "float64"};
  bool in_element = false;
  // PCL sizes the cloud by "obj_info num_cols / num_rows" when they are given, and then writes
  // every vertex into it (fuzz finding point_cloud/ply-organized-size-mismatch).
  std::map<std::string, std::string> organized;
  std::string vertices;
  const auto checkOrganized = [&](int number) {
    if (organized.empty()) return;
    const std::string cols = organized["num_cols"], rows = organized["num_rows"];
    const auto number_of = [](const std::string& t) {
      return !t.empty() && t.size() < 10 && t.find_first_not_of("0123456789") == std::string::npos
                 ? std::stoull(t)
                 : ~0ull;
    };
    const auto c = number_of(cols), r = number_of(rows), v = number_of(vertices);
    if (c == ~0ull || r == ~0ull || v == ~0ull || c * r != v)
      refuse(number, "obj_info num_cols '" + cols + "' x num_rows '" + rows +
                         "' does not match the " + vertices + " vertices");
  };
  for (int number = 1; number <= 10000 && std::getline(in, line); ++number) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    for (const char c : line)
      if ((static_cast<unsigned char>(c) < 0x20 && c != '\t') ||
          static_cast<unsigned char>(c) > 0x7e)
        refuse(number, "not ASCII text");
    // PCL's parser finds a keyword past leading white space, but its obj_info callback splits
    // the raw line and asserts on the first word (fuzz finding point_cloud/ply-indented-obj-info).
    if (!line.empty() && (line[0] == ' ' || line[0] == '\t'))
      refuse(number, "starts with white space");
    std::istringstream words(line);
    std::vector<std::string> w{std::istream_iterator<std::string>(words),
                               std::istream_iterator<std::string>()};
    if (number == 1) {
      if (w.size() != 1 || w[0] != "ply") refuse(number, "expected 'ply'");
      continue;
    }
    if (w.empty()) refuse(number, "empty line");
    const std::string& key = w[0];
    if (key == "end_header") {
      checkOrganized(number);
      return;
    }
    if (key == "obj_info" && w.size() >= 2 && (w[1] == "num_cols" || w[1] == "num_rows"))
      organized[w[1]] = w.size() == 3 ? w[2] : "";
    if (key == "comment" || key == "obj_info" || key == "format") continue;
    if (key == "element") {
      if (w.size() != 3 || w[2].find_first_not_of("0123456789") != std::string::npos)
        refuse(number, "expected 'element <name> <count>'");
      if (w[1] == "vertex") vertices = w[2];
      in_element = true;
    } else if (key == "property") {
      const bool scalar = w.size() == 3 && kTypes.count(w[1]);
      const bool list = w.size() == 5 && w[1] == "list" && kTypes.count(w[2]) && kTypes.count(w[3]);
      if (!scalar && !list) refuse(number, "expected 'property <type> <name>' or a list property");
      if (!in_element) refuse(number, "property before any element");
    } else {
      refuse(number, "unknown keyword '" + key + "'");
    }
  }
  throw IoError("cannot read PLY '" + path + "': no end_header line");
}

template <class Load>
PointCloudRGB load(const std::string& path, const char* format, Load&& loader) {
  checkReadable(path, format);
  pcl::PCLPointCloud2 blob;
  int rc = -1;
  try {
    rc = loader(path, blob);
  } catch (const IoError&) {
    throw;  // our own header checks, which name the file already
  } catch (const std::exception& e) {
    throw IoError(std::string("cannot read ") + format + " '" + path + "': " + e.what());
  }
  if (rc < 0)
    throw IoError(std::string("cannot read ") + format + " '" + path +
                  "': malformed or truncated file");
  return fromBlob(blob, path, format);
}

}  // namespace

void writePly(const PointCloudRGB& cloud, const std::string& path, bool binary) {
  // pcl picks the format by the function called, so the temporary name needs no .ply suffix.
  saveAtomically(
      cloud, path, "PLY",
      [binary](const std::string& tmp, const auto& c) {
        pcl::PLYWriter w;
        return w.write(tmp, c, binary, /*use_camera=*/false);
      },
      readPly);
}

void writePcd(const PointCloudRGB& cloud, const std::string& path, PcdEncoding encoding) {
  saveAtomically(
      cloud, path, "PCD",
      [encoding](const std::string& tmp, const auto& c) {
        switch (encoding) {
          case PcdEncoding::kAscii:
            return pcl::io::savePCDFileASCII(tmp, c);
          case PcdEncoding::kBinary:
            return pcl::io::savePCDFileBinary(tmp, c);
          case PcdEncoding::kBinaryCompressed:
            return pcl::io::savePCDFileBinaryCompressed(tmp, c);
        }
        return -1;
      },
      readPcd);
}

PointCloudRGB readPly(const std::string& path) {
  return load(path, "PLY", [](const std::string& p, pcl::PCLPointCloud2& blob) {
    checkPlyHeader(p);
    pcl::PLYReader r;
    return r.read(p, blob);
  });
}

PointCloudRGB readPcd(const std::string& path) {
  // Not through pcl::PCDReader: it applies the header lines in file order without checking them
  // against each other, and then writes points past its buffers (a second SIZE line after TYPE,
  // or FIELDS after POINTS: fuzz finding point_cloud/pcd-read-heap-corruption).
  checkReadable(path, "PCD");
  std::ifstream in(path, std::ios::binary);
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  std::string bytes(ec ? 0 : static_cast<std::size_t>(size), '\0');
  if (!in || ec || !in.read(bytes.data(), static_cast<std::streamsize>(bytes.size())))
    throw IoError("cannot read PCD '" + path + "': " + (ec ? ec.message() : "read failed"));
  return detail::parsePcd(bytes, path);
}

PointCloudRGB readPointCloud(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".ply") return readPly(path);
  if (ext == ".pcd") return readPcd(path);
  throw IoError("cannot read point cloud '" + path + "': unknown extension '" + ext +
                "' (expected .ply or .pcd)");
}

}  // namespace mapfuse::io
