#pragma once
// Grey-histogram verification (paper §III.B): each cascade candidate's grey histogram is compared
// with a template histogram computed from the training positives; the best similarity must
// exceed the threshold δ. The template file (YAML) sits next to the cascade.
#include <map>
#include <string>
#include <vector>

#include "mapfuse/core/image.hpp"

namespace mapfuse::detection {

/// cv::compareHist methods by name. similarity() maps each to "higher is more alike":
///   correl        Pearson correlation, in [-1, 1]
///   chisqr        1 / (1 + χ²) with χ² = Σ (a − b)² / a, in (0, 1]
///   intersect     Σ min(a, b) of the normalised histograms, in [0, 1]
///   bhattacharyya 1 − Bhattacharyya distance, in [0, 1]
enum class HistogramMethod { kCorrel, kChiSqr, kIntersect, kBhattacharyya };

const char* histogramMethodName(HistogramMethod m);

/// Normalised (sum 1) grey histogram of a region, `bins` bins over 0..255.
struct GreyHistogram {
  std::vector<float> values;
};

/// Region x, y, width, height of `image` shrunk to its central `central_fraction` (0 < f <= 1)
/// in both directions, then histogrammed.
GreyHistogram greyHistogram(const GrayImage& image, int x, int y, int width, int height, int bins,
                            double central_fraction = 1.0);

/// Similarity of two histograms, higher is more alike (see HistogramMethod).
double histogramSimilarity(const GreyHistogram& a, const GreyHistogram& b, HistogramMethod m);

/// The template(s) and, per method, a suggested δ (the similarity that `calibration_hit_rate` of
/// the training positives exceed).
struct HistogramTemplate {
  int bins = 32;
  double central_fraction = 0.6;
  /// One histogram per appearance (e.g. per robot colour); verification uses the best one.
  std::vector<GreyHistogram> templates;
  std::map<std::string, double> suggested_threshold;  ///< by method name
  double calibration_hit_rate = 0.98;

  /// Best similarity over the templates.
  double similarity(const GreyHistogram& h, HistogramMethod m) const;
};

/// Builds the template from grey crops of the positives, grouped by appearance label (e.g. the
/// robot id): one mean histogram per label, and the suggested δ per method.
HistogramTemplate buildHistogramTemplate(const std::vector<GrayImage>& crops,
                                         const std::vector<int>& labels, int bins,
                                         double central_fraction, double calibration_hit_rate);

/// YAML file. Throws IoError naming the file when it is missing or malformed.
void saveHistogramTemplate(const HistogramTemplate& t, const std::string& path);
HistogramTemplate loadHistogramTemplate(const std::string& path);

}  // namespace mapfuse::detection
