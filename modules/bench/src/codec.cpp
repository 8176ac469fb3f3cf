#include "mapfuse/bench/codec.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#ifdef MAPFUSE_HAVE_ZSTD
#include <zstd.h>
#endif

#include "mapfuse/codec/keyframe_codec.hpp"
#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/format.hpp"
#include "mapfuse/core/registry.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/io/builtins.hpp"
#include "mapfuse/io/grabber.hpp"

namespace mapfuse::bench {
namespace {

struct Row {
  std::string kind, codec;
  std::string peer;  ///< the row this one is compared with ("" for none)
  double bytes = 0, max_bytes = 0, encode_ms = 0, decode_ms = 0, encode_wall_ms = 0,
         decode_wall_ms = 0;
  double psnr_db = 0;       ///< colour: mean PSNR of the decoded image against the input
  double colour_bytes = 0;  ///< frame: of which colour
  bool lossless = true;
};

/// encode(i) → encoded; decode(i, encoded) → decoded; check(i, decoded) → exact? (not timed);
/// size(encoded) → bytes.
template <class Encode, class Decode, class Check, class Size>
void measure(Row& row, int n, Encode&& encode, Decode&& decode, Check&& check, Size&& size) {
  for (int i = 0; i < n; ++i) {
    const auto w0 = std::chrono::steady_clock::now();
    const double c0 = processCpuMs();
    const auto encoded = encode(i);
    const double c1 = processCpuMs();
    const auto w1 = std::chrono::steady_clock::now();
    const auto decoded = decode(i, encoded);
    const double c2 = processCpuMs();
    const auto w2 = std::chrono::steady_clock::now();
    row.lossless = check(i, decoded) && row.lossless;
    row.bytes += static_cast<double>(size(encoded)) / n;
    row.max_bytes = std::max(row.max_bytes, static_cast<double>(size(encoded)));
    row.encode_ms += (c1 - c0) / n;
    row.decode_ms += (c2 - c1) / n;
    row.encode_wall_ms += std::chrono::duration<double, std::milli>(w1 - w0).count() / n;
    row.decode_wall_ms += std::chrono::duration<double, std::milli>(w2 - w1).count() / n;
  }
}

/// Frames of a 7-Scenes or TUM-layout folder through the io grabbers.
std::vector<Frame> readFrames(const CodecBenchOptions& a) {
  namespace fs = std::filesystem;
  const bool tum = fs::exists(fs::path(a.sequence) / "rgb.txt");
  if (!tum && !fs::exists(fs::path(a.sequence) / "frame-000000.depth.png"))
    throw IoError(
        a.sequence +
        ": neither a 7-Scenes folder (frame-000000.depth.png) nor a TUM folder (rgb.txt)");
  PluginRegistry registry;
  io::registerBuiltins(registry);
  YAML::Node params;
  params["path"] = a.sequence;
  params["stride"] = a.stride;
  const Config cfg = Config::fromString("{}", "<bench codec>");
  auto grabber =
      registry.of<Grabber>().create(cfg, StageSpec{tum ? "tum" : "seven_scenes", params, {}});
  std::vector<Frame> frames;
  while (static_cast<int>(frames.size()) < a.frames) {
    GrabResult g = grabber->grab();
    if (g.status == GrabResult::Status::kEnd) break;
    if (g.status == GrabResult::Status::kOk) frames.push_back(std::move(g.frame));
  }
  if (frames.empty()) throw IoError(a.sequence + ": no frames");
  return frames;
}

double psnr(const ColorImage& a, const ColorImage& b) {
  if (a.pixelCount() != b.pixelCount()) return 0.0;
  double squared = 0;
  const std::size_t values = 3 * a.pixelCount();
  for (std::size_t p = 0; p < values; ++p) {
    const double d = double(a.data()[p]) - double(b.data()[p]);
    squared += d * d;
  }
  return squared == 0 ? 99.0 : 10.0 * std::log10(255.0 * 255.0 * double(values) / squared);
}

cv::Mat bgrOf(const ColorImage& c) {
  cv::Mat bgr;
  cv::cvtColor(cv::Mat(c.height(), c.width(), CV_8UC3, const_cast<std::uint8_t*>(c.data())), bgr,
               cv::COLOR_RGB2BGR);
  return bgr;
}

ColorImage rgbOf(const cv::Mat& bgr) {
  ColorImage out(bgr.cols, bgr.rows);
  cv::Mat dst(bgr.rows, bgr.cols, CV_8UC3, out.data());
  cv::cvtColor(bgr, dst, cv::COLOR_BGR2RGB);
  return out;
}

/// The rows of one run.
class CodecBench {
 public:
  CodecBench(const CodecBenchOptions& a, std::vector<Frame> frames)
      : a_(a), frames_(std::move(frames)), n_(static_cast<int>(frames_.size())) {}

  void depthRows();
  void colourRows();
  void frameRows();
  BenchReport report(double dataset_bytes) const;

 private:
  std::vector<std::uint16_t> units(int i) const {
    const DepthImage& d = frames_[i].depth;
    std::vector<std::uint16_t> u(d.pixelCount());
    for (std::size_t p = 0; p < u.size(); ++p) {
      const double z = d.data()[p];
      u[p] = z > 0 && std::isfinite(z)
                 ? static_cast<std::uint16_t>(std::lround(z * a_.units_per_metre))
                 : 0;
    }
    return u;
  }
  bool sameDepth(int i, const DepthImage& d) const {
    if (d.pixelCount() != frames_[i].depth.pixelCount()) return false;
    for (std::size_t p = 0; p < d.pixelCount(); ++p)
      if (std::lround(d.data()[p] * a_.units_per_metre) !=
          std::lround(frames_[i].depth.data()[p] * a_.units_per_metre))
        return false;
    return true;
  }

  const CodecBenchOptions& a_;
  std::vector<Frame> frames_;
  int n_;
  std::vector<Row> rows_;
};

std::size_t byteCount(const std::vector<std::uint8_t>& b) {
  return b.size();
}

void CodecBench::depthRows() {
  const auto depthUnits = [&](int i, const std::vector<std::uint16_t>& u) {
    DepthImage d(frames_[i].depth.width(), frames_[i].depth.height());
    for (std::size_t p = 0; p < u.size(); ++p)
      d.data()[p] = static_cast<float>(u[p] / a_.units_per_metre);
    return sameDepth(i, d);
  };
  // Peers first: what a user would write without mapfuse.
  {
    Row row{"depth", "opencv png", ""};
    measure(
        row, n_,
        [&](int i) {
          const std::vector<std::uint16_t> u = units(i);
          std::vector<std::uint8_t> out;
          cv::imencode(".png",
                       cv::Mat(frames_[i].depth.height(), frames_[i].depth.width(), CV_16UC1,
                               const_cast<std::uint16_t*>(u.data())),
                       out);
          return out;
        },
        [&](int, const std::vector<std::uint8_t>& b) {
          const cv::Mat m = cv::imdecode(b, cv::IMREAD_UNCHANGED);
          return std::vector<std::uint16_t>(m.ptr<std::uint16_t>(0),
                                            m.ptr<std::uint16_t>(0) + m.total());
        },
        depthUnits, byteCount);
    rows_.push_back(row);
  }
#ifdef MAPFUSE_HAVE_ZSTD
  {
    Row row{"depth", "zstd -3 raw", ""};
    measure(
        row, n_,
        [&](int i) {
          const std::vector<std::uint16_t> u = units(i);
          std::vector<std::uint8_t> out(ZSTD_compressBound(2 * u.size()));
          out.resize(ZSTD_compress(out.data(), out.size(), u.data(), 2 * u.size(), 3));
          return out;
        },
        [&](int i, const std::vector<std::uint8_t>& b) {
          std::vector<std::uint16_t> u(frames_[i].depth.pixelCount());
          ZSTD_decompress(u.data(), 2 * u.size(), b.data(), b.size());
          return u;
        },
        depthUnits, byteCount);
    rows_.push_back(row);
  }
#endif
  for (const auto& name : codec::depthCodecs()) {
    Row row{"depth", name, "opencv png"};
    const auto depth_codec = codec::makeDepthCodec(name);
    measure(
        row, n_, [&](int i) { return depth_codec->encode(frames_[i].depth, a_.units_per_metre); },
        [&](int i, const std::vector<std::uint8_t>& b) {
          return depth_codec->decode(b.data(), b.size(), frames_[i].depth.width(),
                                     frames_[i].depth.height(), a_.units_per_metre);
        },
        [&](int i, const DepthImage& d) { return sameDepth(i, d); }, byteCount);
    rows_.push_back(row);
  }
}

/// A colour row of OpenCV's encoder `ext` (".jpg", ".png") with `params`, the peer of the
/// codec's rows.
template <class Check>
Row opencvColourRow(const std::vector<Frame>& frames, const std::string& name,
                    const std::string& ext, const std::vector<int>& params, bool lossless,
                    Check&& check) {
  Row row{"colour", name, ""};
  row.lossless = lossless;
  measure(
      row, static_cast<int>(frames.size()),
      [&](int i) {
        std::vector<std::uint8_t> out;
        cv::imencode(ext, bgrOf(frames[i].color), out, params);
        return out;
      },
      [&](int, const std::vector<std::uint8_t>& b) {
        return rgbOf(cv::imdecode(b, cv::IMREAD_COLOR));
      },
      check, byteCount);
  return row;
}

/// A colour row of the keyframe codec with options `o` (its colour codec `o.color_codec`).
template <class Check>
Row codecColourRow(const std::vector<Frame>& frames, const std::vector<Keyframe>& keyframes,
                   const std::string& name, const std::string& peer,
                   const codec::KeyframeCodecOptions& o, bool lossless, Check&& check) {
  const codec::KeyframeCodec keyframe_codec(o);
  Row row{"colour", name, peer};
  row.lossless = lossless;
  measure(
      row, static_cast<int>(frames.size()),
      [&](int i) { return keyframe_codec.encode(keyframes[i]).color; },
      [&](int i, const std::vector<std::uint8_t>& b) {
        codec::EncodedKeyframe e;
        e.intrinsics = frames[i].intrinsics;
        e.color_codec = o.color_codec;
        e.color = b;
        return keyframe_codec.decode(e).frame.color;
      },
      check, byteCount);
  return row;
}

void CodecBench::colourRows() {
  std::vector<Keyframe> colour_keyframes(static_cast<std::size_t>(n_));
  for (int i = 0; i < n_; ++i) {
    colour_keyframes[i].frame.color = frames_[i].color;
    colour_keyframes[i].frame.intrinsics = frames_[i].intrinsics;
  }
  const auto colourCheck = [&](double& psnr_sum) {
    return [&](int i, const ColorImage& c) {
      psnr_sum += psnr(c, frames_[i].color);
      return c.pixelCount() == frames_[i].color.pixelCount();
    };
  };
  for (const int q : a_.jpeg_qualities) {
    const std::string peer = "opencv jpeg q" + std::to_string(q);
    double psnr_sum = 0;
    Row cv_row = opencvColourRow(frames_, peer, ".jpg", {cv::IMWRITE_JPEG_QUALITY, q}, false,
                                 colourCheck(psnr_sum));
    cv_row.psnr_db = psnr_sum / n_;
    rows_.push_back(cv_row);
    for (const bool optimize : {false, true}) {
      codec::KeyframeCodecOptions o;
      o.jpeg_quality = q;
      o.jpeg_optimize = optimize;
      o.color_codec = "jpeg";
      psnr_sum = 0;
      Row row = codecColourRow(frames_, colour_keyframes,
                               "jpeg q" + std::to_string(q) + (optimize ? " opt" : ""), peer, o,
                               false, colourCheck(psnr_sum));
      row.psnr_db = psnr_sum / n_;
      rows_.push_back(row);
    }
  }
  const auto exact = [&](int i, const ColorImage& c) { return psnr(c, frames_[i].color) == 99.0; };
  rows_.push_back(opencvColourRow(frames_, "opencv png", ".png", {}, true, exact));
  codec::KeyframeCodecOptions o;
  o.color_codec = "png";
  rows_.push_back(codecColourRow(frames_, colour_keyframes, "png", "opencv png", o, true, exact));
}

void CodecBench::frameRows() {
  // Whole keyframes of every profile, on one thread and (the default) on two. The keyframes are
  // built before timing (copying the images is not the codec's work).
  std::vector<Keyframe> keyframes(static_cast<std::size_t>(n_));
  for (int i = 0; i < n_; ++i) keyframes[i].frame = frames_[i];
  std::vector<std::pair<std::string, codec::KeyframeCodecOptions>> variants;
  for (const auto& profile : codec::codecProfiles())
    variants.emplace_back(profile, codec::profileOptions(profile));
  codec::KeyframeCodecOptions two = codec::profileOptions("default");
  two.threads = 2;
  variants.emplace_back("default, 2 threads", two);
  for (const auto& [name, o] : variants) {
    const codec::KeyframeCodec keyframe_codec(o);
    const int threads = o.threads;
    Row row{"frame", name, ""};
    double colour = 0;
    measure(
        row, n_,
        [&](int i) {
          codec::EncodedKeyframe e = keyframe_codec.encode(keyframes[i]);
          colour += static_cast<double>(e.color.size()) / n_;
          return e;
        },
        [&](int, const codec::EncodedKeyframe& e) { return keyframe_codec.decode(e, threads); },
        [&](int i, const Keyframe& k) { return sameDepth(i, k.frame.depth); },
        [](const codec::EncodedKeyframe& e) { return e.bytes(); });
    row.colour_bytes = colour;
    rows_.push_back(row);
  }
}

const Row* find(const std::vector<Row>& rows, const std::string& kind, const std::string& codec) {
  for (const auto& r : rows)
    if (r.kind == kind && r.codec == codec) return &r;
  return nullptr;
}

BenchReport CodecBench::report(double dataset_bytes) const {
  BenchReport out;
  {
    nlohmann::json& j = out.json;
    j["frames"] = n_;
    j["sequence"] = a_.sequence;
    j["dataset_bytes_per_frame"] = dataset_bytes;
    for (const auto& r : rows_) {
      nlohmann::json row{{"kind", r.kind},
                         {"codec", r.codec},
                         {"bytes", r.bytes},
                         {"max_bytes", r.max_bytes},
                         {"psnr_db", r.psnr_db},
                         {"encode_ms", r.encode_ms},
                         {"decode_ms", r.decode_ms},
                         {"encode_wall_ms", r.encode_wall_ms},
                         {"decode_wall_ms", r.decode_wall_ms},
                         {"lossless", r.lossless}};
      if (r.kind == "frame") row["colour_bytes"] = r.colour_bytes;
      if (const Row* p = find(rows_, r.kind, r.peer)) {
        row["peer"] = r.peer;
        row["bytes_vs_peer"] = r.bytes / p->bytes;
        row["encode_vs_peer"] = r.encode_ms / p->encode_ms;
        row["decode_vs_peer"] = r.decode_ms / p->decode_ms;
      }
      j["rows"].push_back(row);
    }
  }
  std::string& t = out.table;
  t += strf(
      "%d frames of %s (every %d-th); CPU ms (wall ms); ratios against the peer row "
      "(OpenCV's imencode, what a user would write)\n",
      n_, a_.sequence.c_str(), a_.stride);
  t += strf("%-7s %-19s %9s %9s %14s %14s %-18s %s\n", "kind", "codec", "bytes", "max", "encode ms",
            "decode ms", "vs peer (B/enc/dec)", "lossless / PSNR");
  for (const auto& r : rows_) {
    char quality[32], ratio[40] = "";
    if (r.kind == "colour" && !r.lossless)
      std::snprintf(quality, sizeof(quality), "%.2f dB", r.psnr_db);
    else
      std::snprintf(quality, sizeof(quality), "%s", r.lossless ? "yes" : "no");
    if (r.kind == "frame")
      std::snprintf(ratio, sizeof(ratio), "colour %.0f B", r.colour_bytes);
    else if (const Row* p = find(rows_, r.kind, r.peer))
      std::snprintf(ratio, sizeof(ratio), "%.2f / %.2f / %.2f", r.bytes / p->bytes,
                    r.encode_ms / p->encode_ms, r.decode_ms / p->decode_ms);
    t += strf("%-7s %-19s %9.0f %9.0f %6.2f (%5.2f) %6.2f (%5.2f) %-18s %s\n", r.kind.c_str(),
              r.codec.c_str(), r.bytes, r.max_bytes, r.encode_ms, r.encode_wall_ms, r.decode_ms,
              r.decode_wall_ms, ratio, quality);
  }
  if (dataset_bytes > 0) t += strf("dataset's own files: %.0f bytes per frame\n", dataset_bytes);
  return out;
}

/// The dataset's own depth + colour files per frame (7-Scenes layout only; 0 otherwise).
double datasetBytes(const CodecBenchOptions& a, int n) {
  namespace fs = std::filesystem;
  double total = 0;
  for (int k = 0; k < n; ++k) {
    char name[64];
    std::snprintf(name, sizeof(name), "frame-%06d", k * a.stride);
    const fs::path depth = fs::path(a.sequence) / (std::string(name) + ".depth.png");
    const fs::path color = fs::path(a.sequence) / (std::string(name) + ".color.jpg");
    if (!fs::exists(depth) || !fs::exists(color)) return 0.0;
    total += static_cast<double>(fs::file_size(depth) + fs::file_size(color));
  }
  return n > 0 ? total / n : 0.0;
}

}  // namespace

BenchReport runCodecBench(const CodecBenchOptions& a) {
  std::vector<Frame> frames = readFrames(a);
  const int n = static_cast<int>(frames.size());
  CodecBench bench(a, std::move(frames));
  if (a.wants("depth")) bench.depthRows();
  if (a.wants("colour")) bench.colourRows();
  if (a.wants("frame")) bench.frameRows();
  return bench.report(datasetBytes(a, n));
}

}  // namespace mapfuse::bench
