// Cascade training: Gentle AdaBoost over regression stumps on Haar-like features (Viola & Jones
// 2001; Lienhart, Kuranov & Pisarevsky 2003 for Gentle AdaBoost and the stump form OpenCV uses).
#include "mapfuse/detection/cascade_trainer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>
#include <sstream>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "integral.hpp"
#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"

namespace mapfuse::detection {

std::string CascadeTrainerParams::validate() const {
  if (window_width < 6 || window_height < 6) return "window must be at least 6x6 px";
  if (stages < 1) return "stages must be >= 1";
  if (!(min_hit_rate > 0.5 && min_hit_rate < 1.0)) return "min_hit_rate must be in (0.5, 1)";
  if (!(max_false_alarm > 0.0 && max_false_alarm < 1.0)) return "max_false_alarm must be in (0, 1)";
  if (max_weak_per_stage < 1) return "max_weak_per_stage must be >= 1";
  if (features_per_stage < 1) return "features_per_stage must be >= 1";
  if (feature_step_px < 1) return "feature_step_px must be >= 1";
  if (!(negatives_per_positive > 0.0)) return "negatives_per_positive must be > 0";
  if (max_negatives < 10) return "max_negatives must be >= 10";
  if (!(scale_factor > 1.0)) return "scale_factor must be > 1";
  if (min_window_scale_px < window_height) return "min_window_scale_px must be >= window_height";
  return "";
}

std::vector<HaarFeature> enumerateHaarFeatures(int W, int H, int step) {
  // OpenCV's BASIC set written as opencv_traincascade writes it: the whole area with weight -1
  // and the inner part(s) with the weight that makes the feature zero-mean.
  std::vector<HaarFeature> out;
  auto add = [&](std::initializer_list<HaarRect> rects) {
    HaarFeature f;
    for (const auto& r : rects) f.rects[static_cast<std::size_t>(f.count++)] = r;
    out.push_back(f);
  };
  for (int x = 0; x < W; x += step)
    for (int y = 0; y < H; y += step)
      for (int dx = 1; dx <= W; dx += step)
        for (int dy = 1; dy <= H; dy += step) {
          if (x + 2 * dx <= W && y + dy <= H)  // haar_x2
            add({{x, y, 2 * dx, dy, -1.f}, {x + dx, y, dx, dy, 2.f}});
          if (x + dx <= W && y + 2 * dy <= H)  // haar_y2
            add({{x, y, dx, 2 * dy, -1.f}, {x, y + dy, dx, dy, 2.f}});
          if (x + 3 * dx <= W && y + dy <= H)  // haar_x3
            add({{x, y, 3 * dx, dy, -1.f}, {x + dx, y, dx, dy, 3.f}});
          if (x + dx <= W && y + 3 * dy <= H)  // haar_y3
            add({{x, y, dx, 3 * dy, -1.f}, {x, y + dy, dx, dy, 3.f}});
          if (x + 2 * dx <= W && y + 2 * dy <= H)  // haar_x2_y2
            add({{x, y, 2 * dx, 2 * dy, -1.f}, {x, y, dx, dy, 2.f}, {x + dx, y + dy, dx, dy, 2.f}});
        }
  return out;
}

namespace {

constexpr int kBins = 64;

/// A training window: its integral image and OpenCV's variance normalisation factor.
struct Sample {
  IntegralWindow window;
  float y = 0.f;  ///< +1 robot, -1 background
};

bool makeSample(const cv::Mat& patch, float y, Sample& s) {
  s.window = IntegralWindow::fromPatch(patch);
  s.y = y;
  return s.window.passesVarianceCheck();
}

/// Weak learner search over binned feature values (kBins quantile bins per feature).
struct BinnedFeatures {
  std::vector<int> feature_ids;    ///< into the model's feature list
  std::vector<std::uint8_t> bins;  ///< [feature][sample]
  std::vector<float> edges;        ///< [feature][kBins - 1] thresholds between bins
  std::vector<float> values;       ///< [feature][sample] raw normalised values
  std::size_t n = 0;
};

BinnedFeatures binFeatures(const std::vector<HaarFeature>& pool, const std::vector<int>& ids,
                           const std::vector<Sample>& samples) {
  BinnedFeatures b;
  b.feature_ids = ids;
  b.n = samples.size();
  const std::size_t nf = ids.size();
  b.bins.resize(nf * b.n);
  b.values.resize(nf * b.n);
  b.edges.resize(nf * (kBins - 1));
  std::vector<float> sorted(b.n);
  for (std::size_t f = 0; f < nf; ++f) {
    const HaarFeature& feat = pool[static_cast<std::size_t>(ids[f])];
    float* vals = &b.values[f * b.n];
    for (std::size_t i = 0; i < b.n; ++i) vals[i] = samples[i].window.feature(feat);
    std::copy(vals, vals + b.n, sorted.begin());
    std::sort(sorted.begin(), sorted.end());
    float* e = &b.edges[f * (kBins - 1)];
    for (int k = 1; k < kBins; ++k) {
      const std::size_t j = std::max<std::size_t>(1, b.n * static_cast<std::size_t>(k) / kBins);
      e[k - 1] = 0.5f * (sorted[j - 1] + sorted[j]);
    }
    std::uint8_t* bin = &b.bins[f * b.n];
    for (std::size_t i = 0; i < b.n; ++i)
      bin[i] = static_cast<std::uint8_t>(std::upper_bound(e, e + kBins - 1, vals[i]) - e);
  }
  return b;
}

/// Gentle AdaBoost step: the stump minimising the weighted squared error sum w (y - f(x))^2.
Stump bestStump(const BinnedFeatures& b, const std::vector<double>& w,
                const std::vector<Sample>& samples, std::size_t& best_local) {
  double best_gain = -1.0;
  Stump best;
  best_local = 0;
  std::vector<double> wy(b.n);
  for (std::size_t i = 0; i < b.n; ++i) wy[i] = w[i] * samples[i].y;
  for (std::size_t f = 0; f < b.feature_ids.size(); ++f) {
    double sw[kBins] = {}, swy[kBins] = {};
    const std::uint8_t* bin = &b.bins[f * b.n];
    for (std::size_t i = 0; i < b.n; ++i) {
      sw[bin[i]] += w[i];
      swy[bin[i]] += wy[i];
    }
    double tw = 0, twy = 0;
    for (int k = 0; k < kBins; ++k) tw += sw[k], twy += swy[k];
    double lw = 0, lwy = 0;
    for (int k = 1; k < kBins; ++k) {
      lw += sw[k - 1];
      lwy += swy[k - 1];
      const double rw = tw - lw, rwy = twy - lwy;
      if (lw <= 1e-12 || rw <= 1e-12) continue;
      const double gain = lwy * lwy / lw + rwy * rwy / rw;
      if (gain > best_gain) {
        best_gain = gain;
        best.feature = b.feature_ids[f];
        best.threshold = b.edges[f * (kBins - 1) + static_cast<std::size_t>(k - 1)];
        best.left = static_cast<float>(lwy / lw);
        best.right = static_cast<float>(rwy / rw);
        best_local = f;
      }
    }
  }
  return best;
}

/// Trains one stage on the current positives and negatives.
CascadeStage trainStage(const std::vector<HaarFeature>& pool, const std::vector<Sample>& samples,
                        const CascadeTrainerParams& p, std::mt19937_64& rng, double& hit,
                        double& false_alarm) {
  std::vector<int> ids(pool.size());
  std::iota(ids.begin(), ids.end(), 0);
  std::shuffle(ids.begin(), ids.end(), rng);
  ids.resize(std::min<std::size_t>(ids.size(), static_cast<std::size_t>(p.features_per_stage)));
  const BinnedFeatures b = binFeatures(pool, ids, samples);

  const std::size_t n = samples.size();
  std::size_t npos = 0;
  for (const auto& s : samples) npos += s.y > 0;
  const std::size_t nneg = n - npos;
  std::vector<double> w(n);
  for (std::size_t i = 0; i < n; ++i) w[i] = samples[i].y > 0 ? 0.5 / npos : 0.5 / nneg;
  std::vector<double> score(n, 0.0);
  std::vector<double> pos_scores;
  CascadeStage stage;
  for (int round = 0; round < p.max_weak_per_stage; ++round) {
    std::size_t local = 0;
    const Stump st = bestStump(b, w, samples, local);
    stage.stumps.push_back(st);
    double total = 0;
    const float* vals = &b.values[local * n];
    for (std::size_t i = 0; i < n; ++i) {
      const double f = vals[i] < st.threshold ? st.left : st.right;
      score[i] += f;
      w[i] *= std::exp(-samples[i].y * f);
      total += w[i];
    }
    for (auto& wi : w) wi /= total;
    // Stage threshold for the target hit rate on this stage's positives.
    pos_scores.clear();
    for (std::size_t i = 0; i < n; ++i)
      if (samples[i].y > 0) pos_scores.push_back(score[i]);
    std::sort(pos_scores.begin(), pos_scores.end());
    const auto miss = static_cast<std::size_t>(std::floor((1.0 - p.min_hit_rate) * npos));
    stage.threshold = static_cast<float>(pos_scores[std::min(miss, npos - 1)]);
    std::size_t passed_pos = 0, passed_neg = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (static_cast<float>(score[i]) < stage.threshold) continue;
      (samples[i].y > 0 ? passed_pos : passed_neg)++;
    }
    hit = static_cast<double>(passed_pos) / npos;
    false_alarm = static_cast<double>(passed_neg) / nneg;
    if (false_alarm <= p.max_false_alarm && round >= 1) break;
  }
  // OpenCV subtracts 1e-5 when loading; keep a margin for float summation order as well.
  stage.threshold -= 1e-4f;
  return stage;
}

/// Collects negatives: windows of the negative images that the cascade so far accepts.
class NegativeMiner {
 public:
  NegativeMiner(const CascadeTrainingSet& set, const CascadeTrainerParams& p)
      : set_(set), p_(p), rng_(p.seed * 7919 + 17) {}

  /// Up to `count` accepted windows; `acceptance` is accepted / evaluated.
  std::vector<Sample> mine(const CascadeModel& model, std::size_t count, double& acceptance) {
    std::vector<Sample> out;
    std::size_t evaluated = 0;
    const std::size_t per_visit = std::max<std::size_t>(4, count / 60);
    // Enough evaluations to find `count` windows at the min_acceptance rate, at most.
    const double budget = std::max(2e6, 4.0 * static_cast<double>(count) / p_.min_acceptance);
    std::uniform_int_distribution<std::size_t> pick_image(0, set_.negatives.size() - 1);
    while (out.size() < count && static_cast<double>(evaluated) < budget) {
      const NegativeImage& neg = set_.negatives[pick_image(rng_)];
      const cv::Mat full(neg.image.height(), neg.image.width(), CV_8UC1,
                         const_cast<std::uint8_t*>(neg.image.data()));
      // One random pyramid level: window height in the image between min_window_scale_px and
      // the image height.
      const double max_scale = static_cast<double>(full.rows) / p_.window_height;
      const double min_scale = static_cast<double>(p_.min_window_scale_px) / p_.window_height;
      if (max_scale < min_scale) continue;
      const int levels =
          1 + static_cast<int>(std::log(max_scale / min_scale) / std::log(p_.scale_factor));
      const int level = std::uniform_int_distribution<int>(0, std::max(0, levels - 1))(rng_);
      const double scale = min_scale * std::pow(p_.scale_factor, level);
      cv::Mat img;
      cv::resize(full, img,
                 cv::Size(std::max(p_.window_width + 1, static_cast<int>(full.cols / scale)),
                          std::max(p_.window_height + 1, static_cast<int>(full.rows / scale))),
                 0, 0, cv::INTER_LINEAR);
      const IntegralImage ii(img);
      const int step = model.stages.empty() ? 7 : 2;
      const int ox = std::uniform_int_distribution<int>(0, step - 1)(rng_);
      const int oy = std::uniform_int_distribution<int>(0, step - 1)(rng_);
      std::vector<cv::Point> accepted;
      for (int y = oy; y + p_.window_height < img.rows; y += step)
        for (int x = ox; x + p_.window_width < img.cols; x += step) {
          if (forbidden(neg, x * scale, y * scale, p_.window_width * scale,
                        p_.window_height * scale))
            continue;
          const IntegralWindow win = ii.window(x, y, p_.window_width, p_.window_height);
          if (!win.passesVarianceCheck()) continue;
          ++evaluated;
          if (win.passes(model)) accepted.emplace_back(x, y);
        }
      std::shuffle(accepted.begin(), accepted.end(), rng_);
      for (std::size_t i = 0; i < accepted.size() && i < per_visit && out.size() < count; ++i) {
        Sample s;
        const cv::Rect r(accepted[i].x, accepted[i].y, p_.window_width, p_.window_height);
        if (makeSample(img(r).clone(), -1.f, s)) out.push_back(std::move(s));
      }
    }
    acceptance = evaluated ? static_cast<double>(out.size()) / static_cast<double>(evaluated) : 0;
    return out;
  }

 private:
  static bool forbidden(const NegativeImage& neg, double x, double y, double w, double h) {
    for (const auto& b : neg.forbidden) {
      const double ix = std::min(x + w, static_cast<double>(b[0] + b[2])) - std::max(x, 1.0 * b[0]);
      const double iy = std::min(y + h, static_cast<double>(b[1] + b[3])) - std::max(y, 1.0 * b[1]);
      if (ix > 0 && iy > 0 && ix * iy > 0.1 * w * h) return true;
    }
    return false;
  }

  const CascadeTrainingSet& set_;
  const CascadeTrainerParams& p_;
  std::mt19937_64 rng_;
};

std::string fmt(const char* f, double a, double b, double c, double d) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c, d);
  return buf;
}

}  // namespace

CascadeModel trainCascade(const CascadeTrainingSet& set, const CascadeTrainerParams& p,
                          const TrainerLog& log) {
  if (const std::string why = p.validate(); !why.empty())
    throw InputError("cascade trainer: " + why);
  if (set.positives.empty()) throw InputError("cascade trainer: no positive samples");
  if (set.negatives.empty()) throw InputError("cascade trainer: no negative images");
  auto say = [&](const std::string& s) {
    if (log) log(s);
  };
  CascadeModel model;
  model.window_width = p.window_width;
  model.window_height = p.window_height;
  const std::vector<HaarFeature> pool =
      enumerateHaarFeatures(p.window_width, p.window_height, p.feature_step_px);
  model.features = pool;  // compacted to the used ones at the end

  std::vector<Sample> positives;
  for (const auto& g : set.positives) {
    if (g.width() != p.window_width || g.height() != p.window_height)
      throw InputError("cascade trainer: positive sample of " + std::to_string(g.width()) + "x" +
                       std::to_string(g.height()) + " px, expected " +
                       std::to_string(p.window_width) + "x" + std::to_string(p.window_height));
    const cv::Mat m(g.height(), g.width(), CV_8UC1, const_cast<std::uint8_t*>(g.data()));
    Sample s;
    if (makeSample(m, 1.f, s)) positives.push_back(std::move(s));
  }
  if (positives.empty()) throw InputError("cascade trainer: every positive is flat (sigma <= 10)");
  say("cascade: " + std::to_string(positives.size()) + " positives, " +
      std::to_string(set.negatives.size()) + " negative images, " + std::to_string(pool.size()) +
      " features in the pool");

  std::mt19937_64 rng(p.seed);
  NegativeMiner miner(set, p);
  for (int s = 0; s < p.stages; ++s) {
    // Positives the cascade so far still accepts (the rest are lost for good, as in
    // opencv_traincascade when it runs out of fresh positives).
    std::vector<Sample> samples;
    for (const auto& ps : positives)
      if (ps.window.passes(model)) samples.push_back(ps);
    const std::size_t npos = samples.size();
    const auto want = std::min<std::size_t>(
        static_cast<std::size_t>(p.max_negatives),
        static_cast<std::size_t>(p.negatives_per_positive * static_cast<double>(npos)));
    double acceptance = 0;
    std::vector<Sample> negs = miner.mine(model, want, acceptance);
    if (negs.size() < std::max<std::size_t>(10, want / 10) ||
        (s > 0 && acceptance < p.min_acceptance)) {
      say(fmt("cascade: stop before stage %.0f: %.0f negatives found, acceptance %.2g", s,
              static_cast<double>(negs.size()), acceptance, 0));
      break;
    }
    samples.insert(samples.end(), negs.begin(), negs.end());
    double hit = 0, fa = 0;
    CascadeStage stage = trainStage(pool, samples, p, rng, hit, fa);
    say(fmt("cascade: stage %.0f: %.0f stumps, hit %.4f, false alarm %.3f", s,
            static_cast<double>(stage.stumps.size()), hit, fa) +
        fmt(" (%.0f pos, %.0f neg, mined acceptance %.3g)", static_cast<double>(npos),
            static_cast<double>(negs.size()), acceptance, 0));
    model.stages.push_back(std::move(stage));
  }
  if (model.stages.empty()) throw InputError("cascade trainer: no stage could be trained");

  // Keep only the features the stumps use, renumbered.
  std::vector<int> remap(pool.size(), -1);
  std::vector<HaarFeature> used;
  for (auto& st : model.stages)
    for (auto& stump : st.stumps) {
      auto& r = remap[static_cast<std::size_t>(stump.feature)];
      if (r < 0) {
        r = static_cast<int>(used.size());
        used.push_back(pool[static_cast<std::size_t>(stump.feature)]);
      }
      stump.feature = r;
    }
  model.features = std::move(used);
  return model;
}

int evaluateCascade(const CascadeModel& model, const GrayImage& window) {
  const cv::Mat m(window.height(), window.width(), CV_8UC1,
                  const_cast<std::uint8_t*>(window.data()));
  const IntegralWindow w = IntegralWindow::fromPatch(m);
  if (!w.passesVarianceCheck()) return 0;
  return w.stagesPassed(model);
}

void writeCascadeXml(const CascadeModel& model, const std::string& path,
                     const CascadeTrainerParams& p) {
  std::ostringstream o;
  char buf[128];
  auto num = [&](double v) {
    std::snprintf(buf, sizeof buf, "%.9g", v);
    return std::string(buf);
  };
  o << "<?xml version=\"1.0\"?>\n<opencv_storage>\n<cascade>\n"
    << "  <stageType>BOOST</stageType>\n  <featureType>HAAR</featureType>\n"
    << "  <height>" << model.window_height << "</height>\n  <width>" << model.window_width
    << "</width>\n  <stageParams>\n    <boostType>GAB</boostType>\n"
    << "    <minHitRate>" << num(p.min_hit_rate) << "</minHitRate>\n"
    << "    <maxFalseAlarm>" << num(p.max_false_alarm) << "</maxFalseAlarm>\n"
    << "    <weightTrimRate>1.</weightTrimRate>\n    <maxDepth>1</maxDepth>\n"
    << "    <maxWeakCount>" << p.max_weak_per_stage << "</maxWeakCount></stageParams>\n"
    << "  <featureParams>\n    <maxCatCount>0</maxCatCount>\n    <featSize>1</featSize>\n"
    << "    <mode>BASIC</mode></featureParams>\n"
    << "  <stageNum>" << model.stages.size() << "</stageNum>\n  <stages>\n";
  for (std::size_t s = 0; s < model.stages.size(); ++s) {
    const auto& st = model.stages[s];
    o << "    <!-- stage " << s << " -->\n    <_>\n      <maxWeakCount>" << st.stumps.size()
      << "</maxWeakCount>\n      <stageThreshold>" << num(st.threshold)
      << "</stageThreshold>\n      <weakClassifiers>\n";
    for (const auto& w : st.stumps)
      o << "        <_>\n          <internalNodes>\n            0 -1 " << w.feature << " "
        << num(w.threshold) << "</internalNodes>\n          <leafValues>\n            "
        << num(w.left) << " " << num(w.right) << "</leafValues></_>\n";
    o << "      </weakClassifiers></_>\n";
  }
  o << "  </stages>\n  <features>\n";
  for (const auto& f : model.features) {
    o << "    <_>\n      <rects>\n";
    for (int r = 0; r < f.count; ++r) {
      const auto& q = f.rects[static_cast<std::size_t>(r)];
      o << "        <_>\n          " << q.x << " " << q.y << " " << q.width << " " << q.height
        << " " << num(q.weight) << "</_>\n";
    }
    o << "      </rects></_>\n";
  }
  o << "  </features>\n</cascade>\n</opencv_storage>\n";
  writeFileAtomically(path, o.str());
}

}  // namespace mapfuse::detection
