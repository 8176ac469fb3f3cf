#pragma once
// `mapfuse eval map --seen`: the reference geometry cropped to what recorded RGB-D sequences saw,
// and the map scored against that crop. Here, not in mapping or eval, because it reads
// recordings through io's TUM grabber and scores with mapping's map quality (the pipeline module
// is the one that knows both).
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "mapfuse/io/tum.hpp"
#include "mapfuse/mapping/map_quality.hpp"

namespace mapfuse {

struct SeenCropOptions {
  /// TUM folders with depth.txt and groundtruth.txt, or folders holding such folders (a
  /// simulator output holds one per robot).
  std::vector<std::string> recordings;
  int stride = 1;             ///< every stride-th frame of each recording
  mapping::SeenOptions seen;  ///< when a sample counts as seen from one view
  bool two_sided = false;     ///< do not cull back faces of a reference mesh (rule 4 off)
};

/// What the crop kept and what it read.
struct SeenCrop {
  std::vector<Eigen::Vector3f> samples;  ///< the reference samples seen, in sampling order
  std::vector<std::string> sequences;    ///< TUM folders read, in order
  std::size_t views = 0;                 ///< frames with ground truth used
  std::size_t samples_total = 0;         ///< reference samples before the crop
  bool back_faces_culled = false;        ///< rule 4 applied (a mesh reference, not two-sided)
};

/// A reference scored on its seen part: the quality (outliers against the whole reference: what
/// lies off every surface, seen or not) and the crop.
struct SeenMapQuality {
  mapping::MapQuality quality;
  SeenCrop crop;
};

/// The TUM folders of one --seen argument: the folder itself, or its sub-folders in name order.
/// Throws ConfigError when there is none.
std::vector<std::filesystem::path> tumRecordings(const std::string& arg);

/// Grabber parameters of a recording (depth only): the camera of a simulator's scene.yaml beside
/// (or above) the folder when there is one, else Kinect v1 (the TUM default).
io::TumParams seenRecordingParams(const std::filesystem::path& folder);

/// Keeps the samples the recordings saw (mapping::SeenOptions). `normals` (one per sample, from
/// mapping::sampleSurface) enable back-face culling; empty: two-sided.
SeenCrop cropToSeen(const std::vector<Eigen::Vector3f>& samples,
                    const std::vector<Eigen::Vector3f>& normals, const SeenCropOptions& options);

/// Samples `reference` (options.reference_samples, options.seed), crops the samples to what the
/// recordings saw and scores `map` against the crop (its vertices, or options.map_samples area
/// samples of a mesh). Throws ConfigError for invalid options.
SeenMapQuality evaluateMapOnSeen(const mapping::TriangleMesh& map,
                                 const mapping::TriangleMesh& reference,
                                 const mapping::MapQualityOptions& options,
                                 const SeenCropOptions& seen);

}  // namespace mapfuse
