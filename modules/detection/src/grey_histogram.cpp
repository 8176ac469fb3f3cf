#include "mapfuse/detection/grey_histogram.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>

#include <yaml-cpp/yaml.h>
#include <opencv2/imgproc.hpp>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"

namespace mapfuse::detection {

const char* histogramMethodName(HistogramMethod m) {
  switch (m) {
    case HistogramMethod::kCorrel:
      return "correl";
    case HistogramMethod::kChiSqr:
      return "chisqr";
    case HistogramMethod::kIntersect:
      return "intersect";
    case HistogramMethod::kBhattacharyya:
      return "bhattacharyya";
  }
  return "?";
}

GreyHistogram greyHistogram(const GrayImage& image, int x, int y, int width, int height, int bins,
                            double f) {
  GreyHistogram h;
  h.values.assign(static_cast<std::size_t>(bins), 0.f);
  const int x0 = std::max(0, static_cast<int>(std::lround(x + width * (1 - f) / 2)));
  const int y0 = std::max(0, static_cast<int>(std::lround(y + height * (1 - f) / 2)));
  const int x1 = std::min(image.width(), static_cast<int>(std::lround(x + width * (1 + f) / 2)));
  const int y1 = std::min(image.height(), static_cast<int>(std::lround(y + height * (1 + f) / 2)));
  std::size_t n = 0;
  for (int v = y0; v < y1; ++v) {
    const std::uint8_t* r = image.row(v);
    for (int u = x0; u < x1; ++u) {
      h.values[static_cast<std::size_t>(r[u] * bins / 256)] += 1.f;
      ++n;
    }
  }
  if (n > 0)
    for (auto& b : h.values) b /= static_cast<float>(n);
  return h;
}

double histogramSimilarity(const GreyHistogram& a, const GreyHistogram& b, HistogramMethod m) {
  if (a.values.size() != b.values.size() || a.values.empty()) return 0.0;
  const cv::Mat ha(static_cast<int>(a.values.size()), 1, CV_32F,
                   const_cast<float*>(a.values.data()));
  const cv::Mat hb(static_cast<int>(b.values.size()), 1, CV_32F,
                   const_cast<float*>(b.values.data()));
  switch (m) {
    case HistogramMethod::kCorrel:
      return cv::compareHist(hb, ha, cv::HISTCMP_CORREL);
    case HistogramMethod::kChiSqr:
      return 1.0 / (1.0 + cv::compareHist(hb, ha, cv::HISTCMP_CHISQR));
    case HistogramMethod::kIntersect:
      return cv::compareHist(hb, ha, cv::HISTCMP_INTERSECT);
    case HistogramMethod::kBhattacharyya:
      return 1.0 - cv::compareHist(hb, ha, cv::HISTCMP_BHATTACHARYYA);
  }
  return 0.0;
}

double HistogramTemplate::similarity(const GreyHistogram& h, HistogramMethod m) const {
  double best = -1e300;
  for (const auto& t : templates) best = std::max(best, histogramSimilarity(t, h, m));
  return templates.empty() ? 0.0 : best;
}

HistogramTemplate buildHistogramTemplate(const std::vector<GrayImage>& crops,
                                         const std::vector<int>& labels, int bins,
                                         double central_fraction, double hit_rate) {
  if (crops.empty() || crops.size() != labels.size())
    throw InputError("histogram template: need one label per crop and at least one crop");
  HistogramTemplate t;
  t.bins = bins;
  t.central_fraction = central_fraction;
  t.calibration_hit_rate = hit_rate;
  std::vector<GreyHistogram> hists;
  std::map<int, std::pair<std::vector<double>, int>> sums;
  for (std::size_t i = 0; i < crops.size(); ++i) {
    hists.push_back(
        greyHistogram(crops[i], 0, 0, crops[i].width(), crops[i].height(), bins, central_fraction));
    auto& [s, n] = sums[labels[i]];
    s.resize(static_cast<std::size_t>(bins), 0.0);
    for (int b = 0; b < bins; ++b)
      s[static_cast<std::size_t>(b)] += hists.back().values[static_cast<std::size_t>(b)];
    ++n;
  }
  for (const auto& [label, sn] : sums) {
    GreyHistogram g;
    for (double v : sn.first) g.values.push_back(static_cast<float>(v / sn.second));
    t.templates.push_back(std::move(g));
  }
  for (HistogramMethod m : {HistogramMethod::kCorrel, HistogramMethod::kChiSqr,
                            HistogramMethod::kIntersect, HistogramMethod::kBhattacharyya}) {
    std::vector<double> s;
    for (const auto& h : hists) s.push_back(t.similarity(h, m));
    std::sort(s.begin(), s.end());
    t.suggested_threshold[histogramMethodName(m)] =
        s[static_cast<std::size_t>((1.0 - hit_rate) * static_cast<double>(s.size() - 1))];
  }
  return t;
}

void saveHistogramTemplate(const HistogramTemplate& t, const std::string& path) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Comment("grey-histogram template of the robot detector (paper III.B)");
  out << YAML::Key << "bins" << YAML::Value << t.bins;
  out << YAML::Key << "central_fraction" << YAML::Value << t.central_fraction;
  out << YAML::Key << "calibration_hit_rate" << YAML::Value << t.calibration_hit_rate;
  out << YAML::Key << "suggested_threshold" << YAML::Value << YAML::BeginMap;
  for (const auto& [k, v] : t.suggested_threshold) out << YAML::Key << k << YAML::Value << v;
  out << YAML::EndMap;
  out << YAML::Key << "templates" << YAML::Value << YAML::BeginSeq;
  for (const auto& h : t.templates) out << YAML::Flow << h.values;
  out << YAML::EndSeq << YAML::EndMap;
  writeFileAtomically(path, std::string(out.c_str()) + "\n");
}

HistogramTemplate loadHistogramTemplate(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw IoError(path + ": cannot open the histogram template");
  } catch (const YAML::Exception& e) {
    throw IoError(path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  HistogramTemplate t;
  try {
    t.bins = root["bins"].as<int>();
    t.central_fraction = root["central_fraction"].as<double>();
    if (root["calibration_hit_rate"])
      t.calibration_hit_rate = root["calibration_hit_rate"].as<double>();
    if (root["suggested_threshold"])
      for (const auto& kv : root["suggested_threshold"])
        t.suggested_threshold[kv.first.as<std::string>()] = kv.second.as<double>();
    for (const auto& h : root["templates"]) {
      GreyHistogram g;
      g.values = h.as<std::vector<float>>();
      if (static_cast<int>(g.values.size()) != t.bins)
        throw IoError(path + ":" + std::to_string(h.Mark().line + 1) + ": template has " +
                      std::to_string(g.values.size()) + " bins, expected " +
                      std::to_string(t.bins));
      t.templates.push_back(std::move(g));
    }
  } catch (const YAML::Exception& e) {
    throw IoError(path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  if (t.templates.empty()) throw IoError(path + ": no templates");
  if (t.bins < 2 || !(t.central_fraction > 0 && t.central_fraction <= 1))
    throw IoError(path + ": bins must be >= 2 and central_fraction in (0, 1]");
  return t;
}

}  // namespace mapfuse::detection
