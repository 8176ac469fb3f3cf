// `mapfuse bench codec --sequence DIR`: bytes per keyframe and encode/decode time of every depth
// codec of the keyframe codec (DESIGN §6: "the codec is chosen for size and speed") and of the
// JPEG/PNG colour options, on a 7-Scenes folder, next to the dataset's own PNG + JPEG files.
// Times are CPU time of the process (the machine is shared; wall time is printed too); the check
// that depth came back exact is not timed, nor the colour's PSNR against the input. The last rows
// are whole keyframes (default codecs) on one thread and with depth and colour on two threads.
// `--kinds frame` (or depth, colour) measures only those rows, e.g. to profile one of them.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/io/image_io.hpp"
#include "mapfuse/io/keyframe_codec.hpp"

namespace mapfuse::cli {
namespace {

struct CodecBenchArgs {
  std::string sequence;
  int frames = 40;
  int stride = 25;
  double units_per_metre = 5000.0;  ///< what the pipeline uses (KeyframeCodecOptions default)
  std::vector<int> jpeg_qualities{90, 85, 80};
  JsonOption json;                                             ///< --json [FILE] (docs/cli.md)
  std::vector<std::string> kinds{"depth", "colour", "frame"};  ///< which rows to measure
  bool wants(const char* kind) const {
    return std::find(kinds.begin(), kinds.end(), kind) != kinds.end();
  }
};

struct Row {
  std::string kind, codec;
  double bytes = 0, max_bytes = 0, encode_ms = 0, decode_ms = 0, encode_wall_ms = 0,
         decode_wall_ms = 0;
  double psnr_db = 0;  ///< colour: mean PSNR of the decoded image against the input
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

void run(const CodecBenchArgs& a) {
  namespace fs = std::filesystem;
  std::vector<DepthImage> depths;
  std::vector<ColorImage> colors;
  double dataset_bytes = 0;
  for (int k = 0; k < a.frames; ++k) {
    char name[64];
    std::snprintf(name, sizeof(name), "frame-%06d", k * a.stride);
    const fs::path depth_file = fs::path(a.sequence) / (std::string(name) + ".depth.png");
    const fs::path color_file = fs::path(a.sequence) / (std::string(name) + ".color.jpg");
    if (!fs::exists(depth_file)) break;
    depths.push_back(io::readDepthImage(depth_file.string(), io::kMillimetreDepthUnitsPerMetre));
    colors.push_back(io::readColorImage(color_file.string()));
    dataset_bytes += static_cast<double>(fs::file_size(depth_file) + fs::file_size(color_file));
  }
  if (depths.empty())
    throw IoError(a.sequence + ": no frame-000000.depth.png (a 7-Scenes folder?)");
  const int n = static_cast<int>(depths.size());
  dataset_bytes /= n;

  auto sameDepth = [&](int i, const DepthImage& d) {
    if (d.pixelCount() != depths[i].pixelCount()) return false;
    for (std::size_t p = 0; p < d.pixelCount(); ++p)
      if (std::lround(d.data()[p] * a.units_per_metre) !=
          std::lround(depths[i].data()[p] * a.units_per_metre))
        return false;
    return true;
  };
  auto byteCount = [](const std::vector<std::uint8_t>& b) { return b.size(); };
  std::vector<Row> rows;
  for (const auto& codec : io::depthCodecs()) {
    if (!a.wants("depth")) break;
    Row row{"depth", codec};
    measure(
        row, n, [&](int i) { return io::encodeDepth(depths[i], codec, a.units_per_metre); },
        [&](int i, const std::vector<std::uint8_t>& b) {
          return io::decodeDepth(b.data(), b.size(), codec, depths[i].width(), depths[i].height(),
                                 a.units_per_metre);
        },
        sameDepth, byteCount);
    rows.push_back(row);
  }
  // Colour through the keyframe codec itself (encodeKeyframe without depth).
  std::vector<io::KeyframeCodecOptions> colour_options;
  for (const int q : a.jpeg_qualities) {
    io::KeyframeCodecOptions o;
    o.jpeg_quality = q;
    colour_options.push_back(o);
  }
  io::KeyframeCodecOptions png;
  png.color_codec = "png";
  colour_options.push_back(png);
  std::vector<Keyframe> colour_keyframes(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    colour_keyframes[i].frame.color = colors[i];
    colour_keyframes[i].frame.intrinsics =
        Intrinsics{585, 585, 320, 240, colors[i].width(), colors[i].height()};
  }
  for (const auto& o : colour_options) {
    if (!a.wants("colour")) break;
    Row row{"colour", o.color_codec == "jpeg" ? "jpeg q" + std::to_string(o.jpeg_quality) : "png"};
    row.lossless = o.color_codec == "png";
    double psnr_sum = 0;
    measure(
        row, n, [&](int i) { return io::encodeKeyframe(colour_keyframes[i], o).color; },
        [&](int i, const std::vector<std::uint8_t>& b) {
          io::EncodedKeyframe e;
          e.intrinsics = Intrinsics{585, 585, 320, 240, colors[i].width(), colors[i].height()};
          e.color_codec = o.color_codec;
          e.color = b;
          return io::decodeKeyframe(e);
        },
        [&](int i, const Keyframe& k) {
          if (k.frame.color.pixelCount() != colors[i].pixelCount()) return false;
          double squared = 0;
          const std::size_t values = 3 * colors[i].pixelCount();
          for (std::size_t p = 0; p < values; ++p) {
            const double d = double(k.frame.color.data()[p]) - double(colors[i].data()[p]);
            squared += d * d;
          }
          psnr_sum +=
              squared == 0 ? 99.0 : 10.0 * std::log10(255.0 * 255.0 * double(values) / squared);
          return true;
        },
        byteCount);
    row.psnr_db = psnr_sum / n;
    rows.push_back(row);
  }
  // Whole keyframes: the earlier defaults (palette_rans + JPEG q90) and the later ones
  // (palette_rans4 + JPEG q80) for a comparison in the same run, then the default codecs on one
  // thread, then depth and colour on two. The keyframes are
  // built before timing (copying the images is not the codec's work).
  std::vector<Keyframe> keyframes(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    keyframes[i].frame.depth = depths[i];
    keyframes[i].frame.color = colors[i];
    keyframes[i].frame.intrinsics =
        Intrinsics{585, 585, 320, 240, depths[i].width(), depths[i].height()};
  }
  struct FrameVariant {
    std::string name;
    std::string depth_codec;
    int jpeg_quality;
    int threads;
  };
  const io::KeyframeCodecOptions defaults_for_rows;
  const std::vector<FrameVariant> variants{
      {"s3: rans q90", "palette_rans", 90, 1},
      {"s5: rans4 q80", "palette_rans4", 80, 1},
      {"1 thread", defaults_for_rows.depth_codec, defaults_for_rows.jpeg_quality, 1},
      {"2 threads", defaults_for_rows.depth_codec, defaults_for_rows.jpeg_quality, 2}};
  for (const auto& variant : variants) {
    if (!a.wants("frame")) break;
    io::KeyframeCodecOptions o;
    o.depth_codec = variant.depth_codec;
    o.jpeg_quality = variant.jpeg_quality;
    o.threads = variant.threads;
    const int threads = variant.threads;
    Row row{"frame", variant.name};
    measure(
        row, n, [&](int i) { return io::encodeKeyframe(keyframes[i], o); },
        [&](int, const io::EncodedKeyframe& e) { return io::decodeKeyframe(e, threads); },
        [&](int i, const Keyframe& k) { return sameDepth(i, k.frame.depth); },
        [](const io::EncodedKeyframe& e) { return e.bytes(); });
    rows.push_back(row);
  }

  const io::KeyframeCodecOptions defaults;
  const Row* default_depth = nullptr;
  const Row* default_colour = nullptr;
  for (const auto& r : rows) {
    if (r.kind == "depth" && r.codec == defaults.depth_codec) default_depth = &r;
    if (r.kind == "colour" && r.codec == "jpeg q" + std::to_string(defaults.jpeg_quality))
      default_colour = &r;
  }
  if (!a.json.target().empty()) {
    nlohmann::json j;
    j["frames"] = n;
    j["dataset_bytes_per_frame"] = dataset_bytes;
    for (const auto& r : rows)
      j["rows"].push_back({{"kind", r.kind},
                           {"codec", r.codec},
                           {"bytes", r.bytes},
                           {"max_bytes", r.max_bytes},
                           {"psnr_db", r.psnr_db},
                           {"encode_ms", r.encode_ms},
                           {"decode_ms", r.decode_ms},
                           {"encode_wall_ms", r.encode_wall_ms},
                           {"decode_wall_ms", r.decode_wall_ms},
                           {"lossless", r.lossless}});
    writeOutput(a.json.target(), j.dump(2) + "\n");
    if (a.json.toStdout()) return;
  }
  std::printf("%d frames of %s (every %d-th); CPU ms (wall ms)\n", n, a.sequence.c_str(), a.stride);
  std::printf("%-7s %-13s %10s %10s %8s %16s %16s %s\n", "kind", "codec", "bytes", "max", "vs png",
              "encode ms", "decode ms", "lossless / PSNR");
  const double png_depth = rows.empty() ? 0.0 : rows.front().bytes;
  for (const auto& r : rows) {
    char quality[32];
    if (r.kind == "colour" && !r.lossless)
      std::snprintf(quality, sizeof(quality), "%.2f dB", r.psnr_db);
    else
      std::snprintf(quality, sizeof(quality), "%s", r.lossless ? "yes" : "no");
    std::printf("%-7s %-13s %10.0f %10.0f %8.2f %7.2f (%6.2f) %7.2f (%6.2f) %s\n", r.kind.c_str(),
                r.codec.c_str(), r.bytes, r.max_bytes,
                r.kind == "depth" ? r.bytes / png_depth : 0.0, r.encode_ms, r.encode_wall_ms,
                r.decode_ms, r.decode_wall_ms, quality);
  }
  std::printf("dataset's own PNG + JPEG: %.0f bytes per frame\n", dataset_bytes);
  if (default_depth && default_colour && a.wants("frame"))
    std::printf("default codecs (%s + %s): %.0f bytes per keyframe with its header\n",
                default_depth->codec.c_str(), default_colour->codec.c_str(), rows.back().bytes);
}

}  // namespace

void add_bench_codec(CLI::App& bench, Context& /*ctx*/) {
  auto o = std::make_shared<CodecBenchArgs>();
  auto* cmd =
      bench.add_subcommand("codec", "Keyframe codecs: bytes and encode/decode ms per frame");
  cmd->add_option("--sequence", o->sequence, "7-Scenes folder (frame-XXXXXX.{depth.png,color.jpg})")
      ->required();
  cmd->add_option("--frames", o->frames, "Frames to measure");
  cmd->add_option("--stride", o->stride, "Every K-th frame of the folder");
  cmd->add_option("--units-per-metre", o->units_per_metre, "Depth quantisation of the codec");
  cmd->add_option("--jpeg-quality", o->jpeg_qualities, "JPEG qualities to compare");
  o->json.add(*cmd);
  cmd->add_option("--kinds", o->kinds, "Rows to measure: depth, colour, frame (default all)");
  cmd->callback([o] { run(*o); });
}

}  // namespace mapfuse::cli
