#pragma once
// PCD reading without pcl::PCDReader (internal to io). pcl::PCDReader applies header lines in
// file order without checking them against each other and then writes the points past its
// buffers (fuzz finding point_cloud/pcd-read-heap-corruption); this reader checks the whole
// header first and bounds every read.
#include <string>

#include "mapfuse/core/point_cloud.hpp"

namespace mapfuse::io::detail {

/// Parses the PCD file `bytes` (ascii, binary or binary_compressed with LZF), read from `path`
/// (named in errors). Fields x, y, z (any numeric type, first value of each) are required;
/// rgb/rgba (4 bytes, packed 0x00RRGGBB) and normal_x/y/z are used when present; other fields
/// and `_` padding are skipped. Throws IoError naming the file, and the line for header errors.
PointCloudRGB parsePcd(const std::string& bytes, const std::string& path);

}  // namespace mapfuse::io::detail
