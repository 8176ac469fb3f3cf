#pragma once
// Map quality against ground-truth geometry (issue 10), in the terms of the multi-view stereo
// benchmarks (Seitz et al. 2006; Knapitsch et al., Tanks and Temples, 2017):
//   accuracy      distance from each map point to the reference surface (how right the map is):
//                 mean, median and 90th percentile. The surface near a map point is the plane
//                 fitted to its nearest reference samples where they are planar, else the
//                 nearest sample itself (see SurfaceDistanceOptions);
//   completeness  fraction of reference samples within `threshold` of the map (how much of the
//                 reference the map covers);
//   precision     fraction of map points within `threshold` of the reference; F-score the
//                 harmonic mean of precision and completeness;
//   outliers      map points farther than `outlier_distance` (10 cm) from the reference: what
//                 is not part of the reference at all, such as moving robots in a map of a
//                 static scene (accuracy and precision hardly see them: they are few).
// A reference mesh is sampled uniformly by area (seeded), so the figures do not depend on its
// triangulation. Nearest neighbours come from a kd-tree (PCL, inside src/).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "mapfuse/core/image.hpp"
#include "mapfuse/core/intrinsics.hpp"
#include "mapfuse/mapping/map_geometry.hpp"

namespace mapfuse::mapping {

/// How a map point's distance to the reference is measured. Reference samples are points ON
/// the surface, spaced a few mm apart (1M samples over a 6 m room: ~6 mm median gap), so the
/// distance to the nearest sample overstates the distance to the surface by up to that gap: a
/// perfect map scores a median of ~6 mm on the simulated room. Where the `neighbours` nearest
/// samples lie on one plane (RMS residual <= max_rms_m) the distance is that to the plane,
/// plus how far the point's foot lies beyond the samples' extent; elsewhere (edges, corners,
/// scattered references) the nearest-sample distance, and never more than that.
struct SurfaceDistanceOptions {
  int neighbours = 10;       ///< samples per local plane; 0: nearest-sample distance only
  double max_rms_m = 0.001;  ///< planarity: RMS distance of the samples from their plane
};

/// Map points farther than this from the reference count as outliers (MapQuality::outliers).
inline constexpr double kDefaultOutlierDistanceM = 0.10;

struct MapQualityOptions {
  double threshold_m = 0.02;                             ///< completeness / precision distance
  double outlier_distance_m = kDefaultOutlierDistanceM;  ///< farther map points are outliers
  std::size_t reference_samples = 1000000;               ///< samples drawn from a reference mesh
  std::size_t map_samples = 0;  ///< samples from a map mesh; 0 = use its vertices
  std::uint64_t seed = 1;
  SurfaceDistanceOptions surface;

  /// "" when usable, otherwise what is wrong.
  std::string validate() const;
};

struct MapQuality {
  double accuracy_mean_m = 0, accuracy_median_m = 0, accuracy_p90_m = 0;
  /// The same statistics of the distance to the nearest reference sample (the figures before
  /// the distance to the surface was used; an upper bound of the accuracy above).
  double sample_accuracy_mean_m = 0, sample_accuracy_median_m = 0, sample_accuracy_p90_m = 0;
  double completeness = 0;  ///< fraction in [0, 1]
  double precision = 0;     ///< fraction in [0, 1]
  double fscore = 0;
  double threshold_m = 0;
  std::size_t map_points = 0, reference_points = 0;
  /// Map points farther than outlier_distance_m from the reference, and their share of all.
  double outlier_distance_m = 0;
  std::size_t outliers = 0;
  double outlier_fraction = 0;
  /// Distance of each map point (in the order of `map_points` used) to the reference: for
  /// colouring the map by error.
  std::vector<float> map_errors_m;
  std::vector<Eigen::Vector3f> map_samples;  ///< the map points that were scored
};

/// `count` points spread uniformly by area over the mesh's triangles (seeded); the vertices
/// themselves when the mesh has no triangles. With `normals`, also each sample's unit face
/// normal by the triangle's winding (counter-clockwise seen from the side it faces); the samples
/// are the same with or without.
std::vector<Eigen::Vector3f> sampleSurface(const TriangleMesh& mesh, std::size_t count,
                                           std::uint64_t seed,
                                           std::vector<Eigen::Vector3f>* normals = nullptr);

/// Scores map points against reference points (samples of the reference surface). Throws
/// InputError when either set is empty.
MapQuality evaluateMapPoints(const std::vector<Eigen::Vector3f>& map,
                             const std::vector<Eigen::Vector3f>& reference, double threshold_m,
                             const SurfaceDistanceOptions& surface = {},
                             double outlier_distance_m = kDefaultOutlierDistanceM);

/// How many (finite) map points lie farther than `distance_m` from the reference surface (the
/// distance of `surface`, as evaluateMapPoints measures it). For a reference that was cropped
/// before scoring: the outliers against the whole reference. Throws InputError when the
/// reference is empty.
std::size_t countOutliers(const std::vector<Eigen::Vector3f>& map,
                          const std::vector<Eigen::Vector3f>& reference, double distance_m,
                          const SurfaceDistanceOptions& surface = {});

/// Scores a map (a mesh or points) against a reference (a mesh, sampled, or points).
MapQuality evaluateMap(const TriangleMesh& map, const TriangleMesh& reference,
                       const MapQualityOptions& options);

/// When a reference sample counts as seen from one depth view (crop the reference to "the
/// surfaces the robots saw"). With the view's pose T_world_camera (ground truth) the sample p goes
/// into the camera, q = T_world_camera⁻¹ p, and it is seen when all of these hold:
///   1. q.z > 0 and q projects inside the image: the nearest pixel (round(u), round(v)) exists;
///   2. the recorded depth d at that pixel is a measurement (finite, > 0) and, when set, within
///      [min_depth_m, max_depth_m];
///   3. |d − q.z| ≤ tolerance_m + tolerance_per_m2 · q.z²: the sensor measured this surface there,
///      neither something in front of it (occluded: d < q.z − tol) nor something behind it;
///   4. with the samples' face normals (an oriented reference mesh): the face looks at the camera,
///      n · (c − p) > 0. The band of rule 3 (3.2 cm at 3 m) is wider than a thin board, so without
///      this the hidden back face of a board counts as seen whenever its front face is.
/// A sample is kept when at least `min_views` views saw it.
struct SeenOptions {
  double tolerance_m = 0.01;
  /// Grows with depth like the Kinect v1's noise: 2.5e-3 z² is ~1.5σ of its axial noise plus
  /// disparity quantisation (1.4e-3 z² and 0.9e-3 z²) in one view. A surface measured from many
  /// views gets a reading that close in some of them; a wider band would also count what lies
  /// hidden just behind a foreground edge (a wall a few cm behind a box at 3 m).
  double tolerance_per_m2 = 2.5e-3;
  double min_depth_m = 0.0;  ///< 0: any measured depth
  double max_depth_m = 0.0;  ///< 0: any measured depth (the sensor's range)
  int min_views = 1;

  std::string validate() const;
};

/// Counts, for each sample, the views that saw it (rule of SeenOptions); `seen_count` must have
/// samples.size() entries (saturates at 65535). `normals` (optional, one per sample) enables
/// rule 4. Returns how many samples this view saw.
std::size_t accumulateSeen(const std::vector<Eigen::Vector3f>& samples, const DepthImage& depth,
                           const Intrinsics& intrinsics, const Eigen::Isometry3d& T_world_camera,
                           const SeenOptions& options, std::vector<std::uint16_t>& seen_count,
                           const std::vector<Eigen::Vector3f>* normals = nullptr);

/// The samples with seen_count >= options.min_views, in order.
std::vector<Eigen::Vector3f> keepSeen(const std::vector<Eigen::Vector3f>& samples,
                                      const std::vector<std::uint16_t>& seen_count,
                                      const SeenOptions& options);

/// Distance to colour: blue (0) through green and yellow to red (>= max_m), for error maps.
std::array<std::uint8_t, 3> errorColor(float distance_m, float max_m);

}  // namespace mapfuse::mapping
