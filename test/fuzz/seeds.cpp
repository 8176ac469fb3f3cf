// Writes the seed corpus of every fuzz target from the real test data (never stored in the
// repository): mapfuse_fuzz_seeds <data_dir> <pipelines_dir> <out_dir> makes <out_dir>/<target>/.
// Seeds are small (images cropped to 64x48, trajectories of a few poses) so that each fuzzing
// iteration stays fast; the formats are the ones the targets expect (see each target's header).
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "mapfuse/codec/keyframe_codec.hpp"
#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/io/image_io.hpp"
#include "mapfuse/io/point_cloud_io.hpp"
#include "mapfuse/io/seven_scenes.hpp"
#include "mapfuse/io/trajectory_io.hpp"
#include "mapfuse/test/cdr_writer.hpp"
#ifdef MAPFUSE_FUZZ_HAVE_NET
#include "mapfuse/net/chunks.hpp"
#endif

namespace fs = std::filesystem;
using namespace mapfuse;

namespace {

constexpr const char* kSep = "=====\n";

class Corpus {
 public:
  Corpus(const fs::path& root, const std::string& target) : dir_(root / target) {
    fs::create_directories(dir_);
  }
  void add(const std::string& bytes) {
    std::ofstream(dir_ / ("seed-" + std::to_string(n_++)), std::ios::binary) << bytes;
  }
  void add(char prefix, const std::string& bytes) { add(std::string(1, prefix) + bytes); }

 private:
  fs::path dir_;
  int n_ = 0;
};

std::string head(const std::string& text, std::size_t lines) {
  std::size_t pos = 0;
  for (std::size_t i = 0; i < lines && pos != std::string::npos; ++i) {
    pos = text.find('\n', pos);
    if (pos != std::string::npos) ++pos;
  }
  return pos == std::string::npos ? text : text.substr(0, pos);
}

template <class Img>
Img crop(const Img& in, int u0, int v0, int w, int h) {
  Img out(w, h);
  constexpr int c = Img::kChannels;
  for (int v = 0; v < h; ++v) std::copy_n(in.row(v0 + v) + u0 * c, w * c, out.row(v));
  return out;
}

std::string encodedFile(const fs::path& tmp, const std::string& name,
                        const std::function<void(const std::string&)>& write) {
  const std::string p = (tmp / name).string();
  write(p);
  return readFile(p);
}

void keyframeSeeds(Corpus& corpus, const Frame& frame) {
  Keyframe kf;
  kf.robot_id = 2;
  kf.index = 7;
  kf.frame = frame;
  // Depth codecs by their index in fuzz_keyframe_codec.cpp's kDepthCodecs.
  for (const auto& [d, depth] : {std::pair{0u, "png"}, std::pair{8u, "palette_rans8"}}) {
    for (const auto& [ci, color] :
         {std::pair{0u, "jpeg"}, std::pair{1u, "png"}, std::pair{2u, "none"}}) {
      codec::KeyframeCodecOptions o;
      o.depth_codec = depth;
      o.color_codec = color;
      const codec::EncodedKeyframe e = codec::encodeKeyframe(kf, o);
      std::string s;
      s += static_cast<char>((d & 3) | (ci << 2) | 16);  // codec index bits 2-3: in byte 8
      for (int v : {e.depth_width, e.depth_height}) {
        s += static_cast<char>(v & 0xff);
        s += static_cast<char>((v >> 8) & 0xff);
      }
      const auto n = static_cast<std::uint32_t>(e.depth.size());
      for (int b = 0; b < 3; ++b) s += static_cast<char>((n >> (8 * b)) & 0xff);
      s += static_cast<char>(((n >> 24) & 0x3f) | ((d >> 2) << 6));
      s.append(e.depth.begin(), e.depth.end());
      s.append(e.color.begin(), e.color.end());
      corpus.add(s);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: mapfuse_fuzz_seeds <data_dir> <pipelines_dir> <out_dir>\n";
    return 2;
  }
  const fs::path data = argv[1], pipelines = argv[2], out = argv[3];
  const fs::path kitchen = data / "7scenes-redkitchen";
  try {
    fs::remove_all(out);
    fs::create_directories(out);
    const fs::path tmp = out / ".tmp";
    fs::create_directories(tmp);

    // Pipeline YAML: the shipped pipelines, alone and with a --set override part.
    Corpus yaml(out, "pipeline_yaml");
    for (const auto& e : fs::directory_iterator(pipelines)) {
      if (e.path().extension() != ".yaml") continue;
      const std::string text = readFile(e.path().string());
      yaml.add(text);
      yaml.add(text + kSep + "robots.0.grabber.params.last=3\n");
    }

    // CDR: one message of each type the rosbag2 grabber decodes, in both byte orders (a small
    // rgb8 image, a compressed one, a camera info, a tf message, a pose, an odometry).
    Corpus cdr(out, "cdr");
    for (bool little : {true, false}) {
      const auto add = [&](char kind, const test::CdrWriter& w) {
        cdr.add(kind, std::string(w.data().begin(), w.data().end()));
      };
      test::CdrWriter image(little), compressed(little), info(little), tf(little), pose(little),
          odom(little);
      image.header(12.5, "camera");
      image.u32(2), image.u32(2), image.str("rgb8"), image.u8(0), image.u32(6);
      image.bytes(std::vector<std::uint8_t>(12, 7));
      add(0, image);
      compressed.header(1.0, "camera"), compressed.str("16UC1; compressedDepth png");
      compressed.bytes(std::vector<std::uint8_t>(20, 1));
      add(1, compressed);
      info.header(1.0, "camera"), info.u32(480), info.u32(640), info.str("plumb_bob");
      info.u32(5);
      for (int i = 0; i < 5 + 9 + 9 + 12; ++i) info.f64(i == 5 ? 525.0 : 0.0);
      add(2, info);
      tf.u32(1), tf.header(3.0, "world"), tf.str("kinect");
      for (double v : {1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0}) tf.f64(v);
      add(3, tf);
      pose.header(3.0, "world");
      for (double v : {1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0}) pose.f64(v);
      add(4, pose);
      odom.header(3.0, "odom"), odom.str("base_link");
      for (double v : {1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0}) odom.f64(v);
      add(5, odom);
    }

    // 7-Scenes: the camera file and a few real pose files.
    Corpus seven(out, "seven_scenes");
    const std::string intrinsics = readFile((kitchen / "camera-intrinsics.txt").string());
    for (const char* f :
         {"frame-000000.pose.txt", "frame-000500.pose.txt", "frame-000999.pose.txt"}) {
      const std::string pose = readFile((kitchen / f).string());
      seven.add(intrinsics + kSep + pose);
      seven.add(std::string() + kSep + pose);
    }

    // TUM: the kitchen's first poses as a TUM trajectory, and lists in the TUM layout.
    io::SevenScenesParams sp;
    sp.path = kitchen.string();
    sp.range.last = 11;
    sp.load_color = false;
    io::SevenScenesGrabber grabber(sp);
    Trajectory gt;
    Frame first;
    for (int i = 0; i < 12; ++i) {
      auto r = grabber.grab();
      if (r.status == GrabResult::Status::kEnd) break;
      if (r.status != GrabResult::Status::kOk || !r.frame.T_world_camera_gt) continue;
      if (gt.empty()) first = r.frame;
      gt.push_back({r.frame.timestamp_s, *r.frame.T_world_camera_gt});
    }
    const std::string tum =
        io::formatTumTrajectory(gt, "ground truth\ntimestamp tx ty tz qx qy qz qw");
    Corpus traj(out, "tum_trajectory");
    traj.add(tum);
    traj.add(head(tum, 4));
    std::ostringstream rgb, depth, assoc;
    rgb << "# color images\n";
    depth << "# depth images\n";
    for (std::size_t i = 0; i < gt.size(); ++i) {
      const double t = gt[i].timestamp_s;
      rgb << t + 0.004 << " rgb/" << t + 0.004 << ".png\n";
      depth << t << " depth/" << t << ".png\n";
      assoc << t + 0.004 << " rgb/" << i << ".png " << t << " depth/" << i << ".png\n";
    }
    Corpus lists(out, "tum_lists");
    lists.add(std::string() + kSep + rgb.str() + kSep + depth.str() + kSep + tum);
    lists.add(assoc.str() + kSep + kSep + kSep + tum);
    lists.add(std::string() + kSep + rgb.str() + kSep + depth.str());

    // Redwood / Open3D log.
    Corpus log(out, "redwood_log");
    const std::string odo = readFile((data / "rgbd-single-frames" / "odometry.log").string());
    log.add(odo);
    log.add(head(odo, 5));

    // g2o: the small benchmark graphs and one robot's file of the multi-robot set. First byte:
    // options (see fuzz_g2o.cpp).
    Corpus g2o(out, "g2o");
    const std::string tiny = readFile((data / "g2o" / "tinyGrid3D.g2o").string());
    g2o.add('\0', tiny);
    g2o.add('\4', tiny);
    g2o.add('\0', head(readFile((data / "g2o" / "smallGrid3D.g2o").string()), 120));
    const fs::path two = data / "multirobot-posegraphs" / "2robots";
    const std::string r0 = head(readFile((two / "0.g2o").string()), 60);
    const std::string r1 = head(readFile((two / "1.g2o").string()), 60);
    g2o.add('\2', r0 + kSep + r1);
    g2o.add('\6', r0);

    // Images: 64x48 crops of real frames (16-bit depth PNG, JPEG and PNG colour); first byte
    // selects colour/depth and the depth scale (see fuzz_image.cpp).
    Corpus images(out, "image");
    const DepthImage kd = io::readDepthImage((kitchen / "frame-000000.depth.png").string(), 1000.0);
    const ColorImage kc = io::readColorImage((kitchen / "frame-000000.color.jpg").string());
    const DepthImage d64 = crop(kd, 300, 200, 64, 48);
    const ColorImage c64 = crop(kc, 300, 200, 64, 48);
    const auto depth_png =
        encodedFile(tmp, "d.png", [&](const std::string& p) { io::writeDepthPng(d64, p, 1000.0); });
    images.add('\0', depth_png);
    images.add('\4', depth_png);
    images.add('\1', encodedFile(tmp, "c.jpg",
                                 [&](const std::string& p) { io::writeColorImage(c64, p); }));
    images.add('\1', encodedFile(tmp, "c.png",
                                 [&](const std::string& p) { io::writeColorImage(c64, p); }));
    const fs::path other = data / "rgbd-single-frames" / "other_formats";
    const DepthImage td = io::readDepthImage((other / "TUM_depth.png").string(), 5000.0);
    images.add('\4', encodedFile(tmp, "t.png", [&](const std::string& p) {
                 io::writeDepthPng(crop(td, 200, 200, 48, 32), p, 5000.0);
               }));

    // Keyframes: a 64x48 kitchen keyframe through every depth codec and colour codec.
    first.depth = d64;
    first.color = c64;
    first.intrinsics = {585.0, 585.0, 32.0, 24.0, 64, 48};
    first.color_intrinsics = first.intrinsics;
    Corpus codec(out, "keyframe_codec");
    keyframeSeeds(codec, first);
#ifdef MAPFUSE_FUZZ_HAVE_NET
    // Upload chunks: a two-node map of robot 1 and one keyframe, as splitUpload makes them.
    {
      fusion::RobotUpload upload;
      upload.map.robot_id = 1;
      upload.map.name = "robot1";
      PoseNode a, b;
      a.id = {1, 0};
      b.id = {1, 1};
      b.T_world_node.translation() = Eigen::Vector3d(0.1, 0, 0);
      upload.map.graph.addNode(a);
      upload.map.graph.addNode(b);
      Keyframe kf;
      kf.robot_id = 1;
      kf.frame = first;
      upload.keyframes.push_back(codec::encodeKeyframe(kf));
      Corpus chunks(out, "net_chunks");
      for (const auto& c : net::splitUpload(upload))
        chunks.add(c.kind == net::ChunkKind::kMap ? '\0' : '\1', c.payload);
    }
#endif

    // Point clouds: ~300 kitchen points as binary and ASCII PLY, and PCD in each encoding.
    PointCloudRGB cloud;
    for (int v = 0; v < 48; v += 3)
      for (int u = 0; u < 64; u += 3) {
        const float z = d64.at(u, v);
        if (!(z > 0)) continue;
        cloud.points.emplace_back((u - 32) * z / 585.0f, (v - 24) * z / 585.0f, z);
        cloud.colors.push_back({c64.at(u, v, 0), c64.at(u, v, 1), c64.at(u, v, 2)});
      }
    Corpus clouds(out, "point_cloud");
    clouds.add('\0', encodedFile(tmp, "b.ply",
                                 [&](const std::string& p) { io::writePly(cloud, p, true); }));
    clouds.add('\0', encodedFile(tmp, "a.ply",
                                 [&](const std::string& p) { io::writePly(cloud, p, false); }));
    for (auto enc :
         {io::PcdEncoding::kAscii, io::PcdEncoding::kBinary, io::PcdEncoding::kBinaryCompressed})
      clouds.add('\1', encodedFile(tmp, "c.pcd",
                                   [&](const std::string& p) { io::writePcd(cloud, p, enc); }));

    fs::remove_all(tmp);
  } catch (const std::exception& e) {
    std::cerr << "mapfuse_fuzz_seeds: " << e.what() << "\n";
    return 1;
  }
  std::cout << "mapfuse_fuzz_seeds: corpora in " << out.string() << "\n";
  return 0;
}
