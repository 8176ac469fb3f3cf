#pragma once
// Coloured point clouds to and from PLY and PCD files through pcl::io (PCL stays in src/).
// Points are metres in the map frame; colours 8-bit RGB. Writes are atomic.
#include <string>

#include "mapfuse/core/point_cloud.hpp"

namespace mapfuse::io {

enum class PcdEncoding { kAscii, kBinary, kBinaryCompressed };

/// Writes x y z red green blue (and nx ny nz when the cloud has normals) as PLY.
void writePly(const PointCloudRGB& cloud, const std::string& path, bool binary = true);
/// Writes a PointXYZRGB (PointXYZRGBNormal with normals) PCD file.
void writePcd(const PointCloudRGB& cloud, const std::string& path,
              PcdEncoding encoding = PcdEncoding::kBinary);

/// Reads a PLY or PCD file (by extension, case-insensitive). Points without colour get white.
/// Throws IoError naming the file when it is missing, empty, malformed or has no x/y/z.
PointCloudRGB readPointCloud(const std::string& path);
PointCloudRGB readPly(const std::string& path);
PointCloudRGB readPcd(const std::string& path);

}  // namespace mapfuse::io
