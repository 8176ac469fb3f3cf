#pragma once
// Internal helpers shared by the dataset grabbers.
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/core/frame.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/io/image_io.hpp"

namespace mapfuse::io::detail {

/// Throws IoError "<what> folder '<path>' does not exist" unless it is a directory.
void requireFolder(const std::string& path, const char* what);

/// Regular files directly in `dir`, sorted by name.
std::vector<std::string> listFiles(const std::string& dir);

/// Parses a 4x4 camera-to-world matrix from 16 numbers (whitespace separated) of `text`, checks
/// the last row and orthonormality, and re-orthonormalises the printed rotation.
/// `where` prefixes errors ("file:" or "file:line:").
Eigen::Isometry3d parseRigid4x4(const std::vector<double>& values, const std::string& where);

/// Reads every number of a text file (whitespace separated); IoError naming file:line otherwise.
std::vector<double> readNumbers(const std::string& path);

/// Decodes one colour + depth pair into `frame` (colour optional: empty path skips it), timing
/// both decodes into times["color_decode"] and times["depth_decode"].
void decodeImages(Frame& frame, const std::string& color_path, const std::string& depth_path,
                  double depth_units_per_m, ImageDecoder& decoder, StageTimes& times);

}  // namespace mapfuse::io::detail
