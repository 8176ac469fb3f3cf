// The bag grabbers (rosbag, rosbag2) on recordings written here from 7-Scenes kitchen frames: ROS 1
// bags with Debian's rosbag_storage, ROS 2 bags with SQLite and the CDR writer of the test
// helpers. A bag must give the folder's frames bit for bit and the folder's SLAM trajectory; bad
// recordings give one error naming the file and topic, exit != 0 and no outputs.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cli_runner.hpp"
#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/registry.hpp"
#include "mapfuse/io/bag.hpp"
#include "mapfuse/io/builtins.hpp"
#include "mapfuse/io/depth_registration.hpp"
#include "mapfuse/io/seven_scenes.hpp"
#include "mapfuse/test/cdr_writer.hpp"
#include "mapfuse/test/support.hpp"

#ifdef MAPFUSE_HAVE_ROSBAG
#include <rosbag/bag.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <tf2_msgs/TFMessage.h>
#endif

namespace fs = std::filesystem;
using namespace mapfuse;
using mapfuse::test::TempDir;

namespace {

constexpr int kFrames = 30;

/// The kitchen frames as the folder grabber yields them, and their files.
struct Recording {
  fs::path folder;
  std::vector<Frame> frames;
  std::vector<std::vector<std::uint8_t>> jpeg, depth_png;  ///< the files' bytes
  std::vector<cv::Mat> depth_raw;                          ///< 16-bit millimetres
};

std::vector<std::uint8_t> fileBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

std::unique_ptr<Grabber> makeGrabber(const std::string& yaml) {
  PluginRegistry registry;
  io::registerBuiltins(registry);
  const Config cfg = Config::fromString(yaml, "<test>");
  return registry.of<Grabber>().create(cfg, parseStageSpec(cfg, cfg.root(), "grabber"));
}

std::vector<Frame> grabAll(Grabber& g) {
  std::vector<Frame> out;
  for (GrabResult r = g.grab(); r.status != GrabResult::Status::kEnd; r = g.grab())
    out.push_back(std::move(r.frame));
  return out;
}

std::string folderGrabberYaml(const fs::path& kitchen, int stride = 1) {
  return "{type: seven_scenes, params: {path: '" + kitchen.string() +
         "', stride: " + std::to_string(stride) +
         ", last: " + std::to_string(kFrames * stride - 1) + ", color_fx: 525, color_fy: 525}}";
}

/// The frames the folder grabber `grabber_yaml` yields from `folder`, with their files' bytes.
Recording recordingOf(const fs::path& folder, const std::string& grabber_yaml) {
  Recording r;
  r.folder = folder;
  auto g = makeGrabber(grabber_yaml);
  r.frames = grabAll(*g);
  for (const Frame& f : r.frames) {
    char name[64];
    std::snprintf(name, sizeof(name), "frame-%06d", static_cast<int>(f.sequence));
    r.jpeg.push_back(fileBytes(folder / (std::string(name) + ".color.jpg")));
    r.depth_png.push_back(fileBytes(folder / (std::string(name) + ".depth.png")));
    r.depth_raw.push_back(
        cv::imread((folder / (std::string(name) + ".depth.png")).string(), cv::IMREAD_UNCHANGED));
  }
  return r;
}

Recording kitchen(const fs::path& folder, int stride = 1) {
  return recordingOf(folder, folderGrabberYaml(folder, stride));
}

enum class ColorAs { kRgb8, kBgr8, kJpeg, kYuv422 };
enum class DepthAs { k16UC1, k32FC1, kCompressedDepth };
struct Layout {
  Layout(ColorAs c = ColorAs::kRgb8, DepthAs d = DepthAs::k16UC1) : color(c), depth(d) {}
  ColorAs color = ColorAs::kRgb8;
  DepthAs depth = DepthAs::k16UC1;
  std::string distortion_model = "plumb_bob";
  bool big_endian = false;  ///< ROS 2 CDR byte order
  bool with_color_topic = true;
  /// Lens distortion applied to both images (each with its own K) and written to CameraInfo.
  std::vector<double> radtan;
  /// Added to every stamp written (a recorder whose clock is off).
  double stamp_offset_s = 0.0;
  /// CameraInfo K written instead of the frames' (a depth camera of its own).
  std::optional<Intrinsics> depth_info, color_info;
};

/// `image` as a lens with radtan coefficients `d` and matrix K would have seen it: each
/// distorted pixel samples the pinhole image where OpenCV's undistortPoints puts it (colour
/// bilinear, depth nearest).
struct DistortionMaps {
  cv::Mat x, y;
};

DistortionMaps distortionMaps(const Intrinsics& k, const std::vector<double>& d) {
  const cv::Mat K = (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
  std::vector<cv::Point2f> grid, src;
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u < k.width; ++u)
      grid.emplace_back(static_cast<float>(u), static_cast<float>(v));
  // Iterated to convergence: the default 5 iterations leave pixels off by several px in the
  // corners of a strong lens, which undistortion would then (rightly) not undo.
  cv::undistortPoints(grid, src, K, cv::Mat(d), cv::noArray(), K,
                      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-9));
  DistortionMaps m{cv::Mat(k.height, k.width, CV_32FC1), cv::Mat(k.height, k.width, CV_32FC1)};
  for (int i = 0; i < k.height * k.width; ++i) {
    m.x.at<float>(i / k.width, i % k.width) = src[static_cast<std::size_t>(i)].x;
    m.y.at<float>(i / k.width, i % k.width) = src[static_cast<std::size_t>(i)].y;
  }
  return m;
}

/// The recording with `d` applied to every frame's images (from the folder's pinhole frames), as
/// a lens with coefficients `d` would have seen them: each distorted pixel samples the pinhole
/// image where OpenCV's undistortPoints puts it (colour bilinear, depth nearest).
Recording distorted(const Recording& r, const std::vector<double>& d) {
  Recording out = r;
  const DistortionMaps color = distortionMaps(*r.frames.front().color_intrinsics, d);
  const DistortionMaps depth = distortionMaps(r.frames.front().intrinsics, d);
  for (std::size_t i = 0; i < r.frames.size(); ++i) {
    Frame& f = out.frames[i];
    cv::Mat c(f.color.height(), f.color.width(), CV_8UC3, f.color.data());
    cv::remap(c.clone(), c, color.x, color.y, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    cv::Mat z(f.depth.height(), f.depth.width(), CV_32FC1, f.depth.data());
    cv::remap(z.clone(), z, depth.x, depth.y, cv::INTER_NEAREST, cv::BORDER_CONSTANT);
    cv::Mat raw;
    z.convertTo(raw, CV_16UC1, 1000.0);
    out.depth_raw[i] = raw;
  }
  return out;
}

/// What both bag writers are asked to write; the message structs are the writers' own.
struct RawImage {
  std::string encoding;  ///< Image encoding, or CompressedImage format when compressed
  bool compressed = false;
  std::uint32_t width = 0, height = 0, step = 0;
  std::vector<std::uint8_t> data;
};

RawImage colorMessage(const Recording& r, int i, ColorAs as) {
  RawImage m;
  if (as == ColorAs::kJpeg) {
    m.compressed = true;
    m.encoding = "rgb8; jpeg compressed bgr8";
    m.data = r.jpeg[static_cast<std::size_t>(i)];
    return m;
  }
  const ColorImage& c = r.frames[static_cast<std::size_t>(i)].color;
  m.width = static_cast<std::uint32_t>(c.width());
  m.height = static_cast<std::uint32_t>(c.height());
  m.step = m.width * 3;
  m.encoding = as == ColorAs::kBgr8 ? "bgr8" : as == ColorAs::kYuv422 ? "yuv422" : "rgb8";
  m.data.assign(c.data(), c.data() + c.pixelCount() * 3);
  if (as == ColorAs::kBgr8)
    for (std::size_t p = 0; p < c.pixelCount(); ++p) std::swap(m.data[3 * p], m.data[3 * p + 2]);
  return m;
}

RawImage depthMessage(const Recording& r, int i, DepthAs as) {
  RawImage m;
  const auto k = static_cast<std::size_t>(i);
  if (as == DepthAs::kCompressedDepth) {
    m.compressed = true;
    m.encoding = "16UC1; compressedDepth png";
    m.data.assign(12, 0);  // compressed_depth_image_transport's header: format, two floats
    m.data.insert(m.data.end(), r.depth_png[k].begin(), r.depth_png[k].end());
    return m;
  }
  const cv::Mat& raw = r.depth_raw[k];
  m.width = static_cast<std::uint32_t>(raw.cols);
  m.height = static_cast<std::uint32_t>(raw.rows);
  if (as == DepthAs::k16UC1) {
    m.encoding = "16UC1";
    m.step = m.width * 2;
    m.data.assign(raw.data, raw.data + raw.total() * 2);
  } else {
    m.encoding = "32FC1";
    m.step = m.width * 4;
    const DepthImage& d = r.frames[k].depth;
    m.data.resize(d.pixelCount() * 4);
    for (std::size_t p = 0; p < d.pixelCount(); ++p) {
      const float z = d.data()[p] > 0 ? d.data()[p] : std::nanf("");  // TUM bags: NaN = none
      std::memcpy(&m.data[4 * p], &z, 4);
    }
  }
  return m;
}

/// The ground truth as two tf edges, world -> base on /tf and base -> camera on /tf_static, so
/// the grabber must compose them.
Eigen::Isometry3d baseToCamera() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.1, -0.05, 0.2);
  return T;
}

/// Writes one recording through `sink` callbacks (one per message kind) in time order.
struct Sink {
  std::function<void(const std::string&, double, const std::string&, const RawImage&)> image;
  std::function<void(const std::string&, double, const std::string&, const Intrinsics&,
                     const Layout&)>
      info;
  std::function<void(const std::string&, double, const std::string&, const std::string&,
                     const Eigen::Isometry3d&)>
      tf;
};

void writeRecording(const Recording& r, const Layout& l, const Sink& sink) {
  const Frame& f0 = r.frames.front();
  const double t0 = l.stamp_offset_s;
  sink.info("/camera/depth/camera_info", t0, "camera", l.depth_info.value_or(f0.intrinsics), l);
  sink.info("/camera/rgb/camera_info", t0, "camera", l.color_info.value_or(*f0.color_intrinsics),
            l);
  sink.tf("/tf_static", t0, "base", "camera", baseToCamera());
  for (int i = 0; i < static_cast<int>(r.frames.size()); ++i) {
    const Frame& f = r.frames[static_cast<std::size_t>(i)];
    const double t = f.timestamp_s + l.stamp_offset_s;
    sink.tf("/tf", t, "/world", "base", *f.T_world_camera_gt * baseToCamera().inverse());
    // Colour 5 ms after depth: within max_time_diff_s, so pairing by stamp is exercised.
    sink.image("/camera/depth/image", t, "camera", depthMessage(r, i, l.depth));
    if (l.with_color_topic)
      sink.image("/camera/rgb/image_color", t + 0.005, "camera", colorMessage(r, i, l.color));
  }
}

#ifdef MAPFUSE_HAVE_ROSBAG
template <class M>
void setHeader(M& m, double t, const std::string& frame) {
  m.header.stamp = ros::Time(t);
  m.header.frame_id = frame;
}

void writeRosbag(const Recording& r, const Layout& l, const fs::path& path) {
  rosbag::Bag bag(path.string(), rosbag::bagmode::Write);
  // Receive time 1 s after the stamp: rosbag refuses a time of 0, and the grabber must use the
  // header stamps, not the receive times.
  const auto at = [](double t) { return ros::Time(t + 1.0); };
  Sink sink;
  sink.image = [&](const std::string& topic, double t, const std::string& frame,
                   const RawImage& m) {
    if (m.compressed) {
      sensor_msgs::CompressedImage c;
      setHeader(c, t, frame);
      c.format = m.encoding;
      c.data = m.data;
      bag.write(topic, at(t), c);
      return;
    }
    sensor_msgs::Image im;
    setHeader(im, t, frame);
    im.encoding = m.encoding;
    im.width = m.width;
    im.height = m.height;
    im.step = m.step;
    im.data = m.data;
    bag.write(topic, at(t), im);
  };
  sink.info = [&](const std::string& topic, double t, const std::string& frame, const Intrinsics& k,
                  const Layout& layout) {
    sensor_msgs::CameraInfo c;
    setHeader(c, t, frame);
    c.width = static_cast<std::uint32_t>(k.width);
    c.height = static_cast<std::uint32_t>(k.height);
    c.distortion_model = layout.distortion_model;
    c.D = layout.radtan.empty() ? std::vector<double>(5, 0.0) : layout.radtan;
    c.K = {k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1};
    bag.write(topic, at(t), c);
  };
  sink.tf = [&](const std::string& topic, double t, const std::string& parent,
                const std::string& child, const Eigen::Isometry3d& T) {
    tf2_msgs::TFMessage m;
    geometry_msgs::TransformStamped ts;
    setHeader(ts, t, parent);
    ts.child_frame_id = child;
    const Eigen::Quaterniond q(T.rotation());
    ts.transform.translation.x = T.translation().x();
    ts.transform.translation.y = T.translation().y();
    ts.transform.translation.z = T.translation().z();
    ts.transform.rotation.x = q.x();
    ts.transform.rotation.y = q.y();
    ts.transform.rotation.z = q.z();
    ts.transform.rotation.w = q.w();
    m.transforms.push_back(ts);
    bag.write(topic, at(t), m);
  };
  writeRecording(r, l, sink);
  bag.close();
}
#endif

void writeRosbag2(const Recording& r, const Layout& l, const fs::path& folder) {
  test::Rosbag2Writer bag(folder);
  std::map<std::string, int> ids;
  const auto id = [&](const std::string& topic, const std::string& type) {
    auto it = ids.find(topic);
    if (it == ids.end()) it = ids.emplace(topic, bag.topic(topic, type)).first;
    return it->second;
  };
  const auto ns = [](double t) { return static_cast<std::int64_t>(std::llround((t + 1) * 1e9)); };
  Sink sink;
  sink.image = [&](const std::string& topic, double t, const std::string& frame,
                   const RawImage& m) {
    test::CdrWriter w(!l.big_endian);
    w.header(t, frame);
    if (m.compressed) {
      w.str(m.encoding);
      w.bytes(m.data);
      bag.write(id(topic, "sensor_msgs/msg/CompressedImage"), ns(t), w.data());
      return;
    }
    w.u32(m.height);
    w.u32(m.width);
    w.str(m.encoding);
    w.u8(0);
    w.u32(m.step);
    w.bytes(m.data);
    bag.write(id(topic, "sensor_msgs/msg/Image"), ns(t), w.data());
  };
  sink.info = [&](const std::string& topic, double t, const std::string& frame, const Intrinsics& k,
                  const Layout& layout) {
    test::CdrWriter w(!l.big_endian);
    w.header(t, frame);
    w.u32(static_cast<std::uint32_t>(k.height));
    w.u32(static_cast<std::uint32_t>(k.width));
    w.str(layout.distortion_model);
    const std::vector<double> d =
        layout.radtan.empty() ? std::vector<double>(5, 0.0) : layout.radtan;
    w.u32(static_cast<std::uint32_t>(d.size()));
    for (double v : d) w.f64(v);
    for (double v : {k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0}) w.f64(v);
    for (double v : {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}) w.f64(v);
    for (int i = 0; i < 12; ++i) w.f64(0);
    for (int i = 0; i < 6; ++i) w.u32(0);  // binning x/y, roi x, y, height, width
    w.u8(0);                               // roi do_rectify
    bag.write(id(topic, "sensor_msgs/msg/CameraInfo"), ns(t), w.data());
  };
  sink.tf = [&](const std::string& topic, double t, const std::string& parent,
                const std::string& child, const Eigen::Isometry3d& T) {
    test::CdrWriter w(!l.big_endian);
    w.u32(1);
    w.header(t, parent);
    w.str(child);
    const Eigen::Quaterniond q(T.rotation());
    for (double v : {T.translation().x(), T.translation().y(), T.translation().z(), q.x(), q.y(),
                     q.z(), q.w()})
      w.f64(v);
    bag.write(id(topic, "tf2_msgs/msg/TFMessage"), ns(t), w.data());
  };
  writeRecording(r, l, sink);
  bag.close();
}

struct Format {
  const char* grabber;  ///< rosbag / rosbag2
  bool ros1;
};

fs::path writeBag(const Format& f, const Recording& r, const Layout& l, const fs::path& dir) {
#ifdef MAPFUSE_HAVE_ROSBAG
  if (f.ros1) {
    const fs::path p = dir / "kitchen.bag";
    writeRosbag(r, l, p);
    return p;
  }
#endif
  const fs::path p = dir / "kitchen_ros2";
  writeRosbag2(r, l, p);
  return p;
}

std::string bagYaml(const Format& f, const fs::path& bag, const std::string& extra = "") {
  return "{type: " + std::string(f.grabber) + ", params: {path: '" + bag.string() +
         "', gt_topic: /tf" + extra + "}}";
}

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected an error";
  return "";
}

class BagGrabberTest : public ::testing::TestWithParam<Format> {
 protected:
  void SetUp() override {
    if (GetParam().ros1 && !io::rosbagAvailable())
      GTEST_SKIP() << "built without ROS 1 bag support";
    kitchen_ = mapfuse::test::dataPath("7scenes-redkitchen");
    if (kitchen_.empty()) GTEST_SKIP() << "shared data 7scenes-redkitchen not found";
    if (!recording_ || recording_->folder != kitchen_)
      recording_ = std::make_unique<Recording>(kitchen(kitchen_));
  }
  static void TearDownTestSuite() { recording_.reset(); }

  /// The bag's frames equal the folder's: pixels bit for bit, intrinsics, stamps and ground
  /// truth within 1e-9 (stamps and quaternions are re-encoded).
  void expectFolderFrames(const Layout& l) {
    TempDir dir;
    const fs::path bag = writeBag(GetParam(), *recording_, l, dir.path());
    auto g = makeGrabber(bagYaml(GetParam(), bag));
    ASSERT_EQ(g->size(), std::optional<std::size_t>(kFrames)) << g->describe();
    const auto frames = grabAll(*g);
    ASSERT_EQ(frames.size(), static_cast<std::size_t>(kFrames));
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const Frame& a = frames[i];
      const Frame& b = recording_->frames[i];
      SCOPED_TRACE("frame " + std::to_string(i));
      EXPECT_NEAR(a.timestamp_s, b.timestamp_s, 1e-9);
      EXPECT_EQ(a.intrinsics.fx, b.intrinsics.fx);
      EXPECT_EQ(a.intrinsics.cx, b.intrinsics.cx);
      ASSERT_TRUE(a.color_intrinsics && b.color_intrinsics);
      EXPECT_EQ(a.color_intrinsics->fx, b.color_intrinsics->fx);
      ASSERT_EQ(a.depth.pixelCount(), b.depth.pixelCount());
      EXPECT_EQ(std::memcmp(a.depth.data(), b.depth.data(), a.depth.pixelCount() * 4), 0);
      ASSERT_EQ(a.color.pixelCount(), b.color.pixelCount());
      EXPECT_EQ(std::memcmp(a.color.data(), b.color.data(), a.color.pixelCount() * 3), 0);
      ASSERT_TRUE(a.T_world_camera_gt.has_value());
      EXPECT_LT((a.T_world_camera_gt->matrix() - b.T_world_camera_gt->matrix()).norm(), 1e-9);
    }
  }

  static std::unique_ptr<Recording> recording_;
  fs::path kitchen_;
};
std::unique_ptr<Recording> BagGrabberTest::recording_;

TEST_P(BagGrabberTest, RawImagesGiveTheFoldersFrames) {
  expectFolderFrames({ColorAs::kRgb8, DepthAs::k16UC1});
}

TEST_P(BagGrabberTest, Bgr8AndFloatMetresGiveTheFoldersFrames) {
  expectFolderFrames({ColorAs::kBgr8, DepthAs::k32FC1});
}

TEST_P(BagGrabberTest, CompressedImagesGiveTheFoldersFrames) {
  expectFolderFrames({ColorAs::kJpeg, DepthAs::kCompressedDepth});
}

TEST_P(BagGrabberTest, BigEndianCdrGivesTheFoldersFrames) {
  if (GetParam().ros1) GTEST_SKIP() << "ROS 1 messages are little-endian only";
  Layout l;
  l.big_endian = true;
  expectFolderFrames(l);
}

/// Robots recorded on separate clocks: the offset moves the stamps robots exchange data by, and
/// the ground truth stays the recording's (looked up at the recording's own stamps).
TEST_P(BagGrabberTest, ClockOffsetShiftsStampsNotGroundTruth) {
  TempDir dir;
  const fs::path bag = writeBag(GetParam(), *recording_, {}, dir.path());
  auto g = makeGrabber(bagYaml(GetParam(), bag, ", clock_offset_s: 100.25, last: 4"));
  const auto frames = grabAll(*g);
  ASSERT_EQ(frames.size(), 5u);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const Frame& b = recording_->frames[i];
    EXPECT_NEAR(frames[i].timestamp_s, b.timestamp_s + 100.25, 1e-9);
    ASSERT_TRUE(frames[i].T_world_camera_gt.has_value());
    EXPECT_LT((frames[i].T_world_camera_gt->matrix() - b.T_world_camera_gt->matrix()).norm(), 1e-9);
  }
}

TEST_P(BagGrabberTest, MissingTopicIsNamedWithTheRecordingsTopics) {
  TempDir dir;
  Layout l;
  l.with_color_topic = false;
  const fs::path bag = writeBag(GetParam(), *recording_, l, dir.path());
  const std::string e = errorOf([&] { makeGrabber(bagYaml(GetParam(), bag)); });
  EXPECT_NE(e.find("no colour topic '/camera/rgb/image_color'"), std::string::npos) << e;
  EXPECT_NE(e.find("/camera/depth/image (sensor_msgs/Image)"), std::string::npos) << e;
  // Depth only works on the same recording.
  auto g = makeGrabber(bagYaml(GetParam(), bag, ", load_color: false"));
  EXPECT_EQ(g->size(), std::optional<std::size_t>(kFrames));
}

TEST_P(BagGrabberTest, UnknownEncodingNamesTopicAndEncoding) {
  TempDir dir;
  const fs::path bag = writeBag(GetParam(), *recording_, {ColorAs::kYuv422}, dir.path());
  auto g = makeGrabber(bagYaml(GetParam(), bag));
  const std::string e = errorOf([&] { g->grab(); });
  EXPECT_NE(e.find("topic /camera/rgb/image_color, message 0: colour encoding 'yuv422'"),
            std::string::npos)
      << e;
}

TEST_P(BagGrabberTest, UnknownDistortionModelNamesTheCameraInfoTopic) {
  TempDir dir;
  Layout l;
  l.distortion_model = "kannala_brandt_v9";
  const fs::path bag = writeBag(GetParam(), *recording_, l, dir.path());
  const std::string e = errorOf([&] { makeGrabber(bagYaml(GetParam(), bag)); });
  EXPECT_NE(e.find("topic '/camera/depth/camera_info': distortion model 'kannala_brandt_v9' is "
                   "unknown"),
            std::string::npos)
      << e;
}

TEST_P(BagGrabberTest, GroundTruthFramesMustBeInTheTfTree) {
  TempDir dir;
  const fs::path bag = writeBag(GetParam(), *recording_, {}, dir.path());
  const std::string e =
      errorOf([&] { makeGrabber(bagYaml(GetParam(), bag, ", gt_parent_frame: map")); });
  EXPECT_NE(e.find("frame 'map' is not in its tf tree (frames: base, camera, world)"),
            std::string::npos)
      << e;
}

/// A bag cut in the middle (a recording that was interrupted, a partial copy).
TEST_P(BagGrabberTest, TruncatedRecordingIsOneErrorNamingTheFile) {
  TempDir dir;
  const fs::path bag = writeBag(GetParam(), *recording_, {}, dir.path());
  const fs::path file = GetParam().ros1 ? bag : bag / "kitchen_ros2_0.db3";
  fs::resize_file(file, fs::file_size(file) / 2);
  const std::string e = errorOf([&] {
    auto g = makeGrabber(bagYaml(GetParam(), bag));
    grabAll(*g);
  });
  EXPECT_NE(e.find(file.string()), std::string::npos) << e;
}

INSTANTIATE_TEST_SUITE_P(Formats, BagGrabberTest,
                         ::testing::Values(Format{"rosbag", true}, Format{"rosbag2", false}),
                         [](const auto& info) { return std::string(info.param.grabber); });

}  // namespace

namespace {

/// pipelines/slam_7scenes.yaml with its grabber replaced by `grabber` (one YAML flow map).
fs::path slamPipeline(const fs::path& dir, const std::string& name, const std::string& grabber) {
  std::ifstream in(mapfuse::test::sourceDir() / "pipelines" / "slam_7scenes.yaml");
  std::stringstream text;
  text << in.rdbuf();
  std::string s = text.str();
  const auto from = s.find("    grabber:");
  const auto to = s.find("poses:");
  s = s.substr(0, from) + "    grabber: " + grabber + "\n" + s.substr(to);
  const fs::path p = dir / (name + ".yaml");
  std::ofstream(p) << s;
  return p;
}

struct Pose {
  double t;
  double v[7];
};

std::vector<Pose> readTrajectory(const fs::path& p) {
  std::vector<Pose> out;
  std::ifstream in(p);
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    Pose pose;
    s >> pose.t;
    for (double& x : pose.v) s >> x;
    out.push_back(pose);
  }
  return out;
}

using mapfuse::test::runMapfuse;

class BagSlamTest : public ::testing::TestWithParam<Format> {};

/// SLAM on the bag gives the folder's trajectory (paper §III.A stack of slam_7scenes.yaml).
TEST_P(BagSlamTest, SlamOnTheBagGivesTheFoldersTrajectory) {
  if (GetParam().ros1 && !io::rosbagAvailable()) GTEST_SKIP() << "no ROS 1 bag support";
  MAPFUSE_REQUIRE_DATA(folder, "7scenes-redkitchen");
  TempDir dir;
  const Recording r = kitchen(folder);
  const fs::path bag = writeBag(GetParam(), r, {ColorAs::kJpeg, DepthAs::k16UC1}, dir.path());
  const auto run = [&](const std::string& name, const std::string& grabber) {
    const auto res = runMapfuse("run " + slamPipeline(dir.path(), name, grabber).string() +
                                " --set outputs.snapshots=[] --out " + (dir / name).string());
    EXPECT_EQ(res.exit_code, 0) << res.output;
    return readTrajectory(dir / name / "trajectory_robot1.txt");
  };
  const auto a = run("folder", folderGrabberYaml(folder));
  const auto b = run("bag", bagYaml(GetParam(), bag));
  ASSERT_GT(a.size(), 5u);
  ASSERT_EQ(a.size(), b.size());
  double worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_NEAR(a[i].t, b[i].t, 1e-9) << i;
    for (int k = 0; k < 7; ++k) worst = std::max(worst, std::abs(a[i].v[k] - b[i].v[k]));
  }
  EXPECT_LE(worst, 1e-9) << "largest pose difference " << worst;
}

/// The CLI on a truncated bag: exit != 0, one error naming the file, nothing written.
TEST_P(BagSlamTest, TruncatedBagStopsTheRunWithoutOutputs) {
  if (GetParam().ros1 && !io::rosbagAvailable()) GTEST_SKIP() << "no ROS 1 bag support";
  MAPFUSE_REQUIRE_DATA(folder, "7scenes-redkitchen");
  TempDir dir;
  const Recording r = kitchen(folder);
  const fs::path bag = writeBag(GetParam(), r, {}, dir.path());
  const fs::path file = GetParam().ros1 ? bag : bag / "kitchen_ros2_0.db3";
  fs::resize_file(file, fs::file_size(file) * 2 / 3);
  const fs::path out = dir / "out";
  const auto res =
      runMapfuse("run " + slamPipeline(dir.path(), "cut", bagYaml(GetParam(), bag)).string() +
                 " --set outputs.snapshots=[] --out " + out.string());
  EXPECT_NE(res.exit_code, 0) << res.output;
  EXPECT_NE(res.output.find(file.string()), std::string::npos) << res.output;
  EXPECT_TRUE(!fs::exists(out) || fs::is_empty(out)) << res.output;
}

INSTANTIATE_TEST_SUITE_P(Formats, BagSlamTest,
                         ::testing::Values(Format{"rosbag", true}, Format{"rosbag2", false}),
                         [](const auto& info) { return std::string(info.param.grabber); });

}  // namespace

namespace {

/// pipelines/slam_tum_bag.yaml (the TUM benchmark's bag layout) on a bag of that layout.
TEST(BagPipelines, ShippedBagPipelineRunsARecordingOfTheTumLayout) {
  if (!io::rosbagAvailable()) GTEST_SKIP() << "no ROS 1 bag support";
  MAPFUSE_REQUIRE_DATA(folder, "7scenes-redkitchen");
  TempDir dir;
  const Recording r = kitchen(folder);
  const fs::path bag = writeBag({"rosbag", true}, r, {ColorAs::kRgb8, DepthAs::k32FC1}, dir.path());
  const std::string pipeline =
      (mapfuse::test::sourceDir() / "pipelines" / "slam_tum_bag.yaml").string();
  const auto v =
      runMapfuse("validate " + pipeline + " --set robots.0.grabber.params.path=" + bag.string());
  EXPECT_EQ(v.exit_code, 0) << v.output;
  const auto res =
      runMapfuse("run " + pipeline + " --set robots.0.grabber.params.path=" + bag.string() +
                 " --set robots.0.grabber.params.last=9" + " --set outputs.snapshots=[] --out " +
                 (dir / "out").string());
  EXPECT_EQ(res.exit_code, 0) << res.output;
  std::ifstream report(dir / "out" / "report.json");
  ASSERT_TRUE(report.good()) << res.output;
  EXPECT_EQ(nlohmann::json::parse(report)["frames_read"], 10);
}

}  // namespace

namespace {

/// pipelines/fuse_two_robots_bag.yaml (the two-robot template of docs/own-robots.md) on two
/// recordings: it validates and runs (the kitchen's first 30 frames as two robots, robot2 on a
/// clock 100 s ahead).
TEST(BagPipelines, TwoRobotTemplateRunsTwoRecordings) {
  if (!io::rosbagAvailable()) GTEST_SKIP() << "no ROS 1 bag support";
  MAPFUSE_REQUIRE_DATA(folder, "7scenes-redkitchen");
  TempDir dir;
  const Recording r = kitchen(folder);
  fs::create_directories(dir / "a");
  fs::create_directories(dir / "b");
  const fs::path a = writeBag({"rosbag", true}, r, {}, dir / "a");
  const fs::path b = writeBag({"rosbag", true}, r, {}, dir / "b");
  const std::string pipeline =
      (mapfuse::test::sourceDir() / "pipelines" / "fuse_two_robots_bag.yaml").string();
  const std::string sets = " --set robots.0.grabber.params.path=" + a.string() +
                           " --set robots.1.grabber.params.path=" + b.string() +
                           " --set robots.1.grabber.params.clock_offset_s=100";
  const auto v = runMapfuse("validate " + pipeline + sets);
  EXPECT_EQ(v.exit_code, 0) << v.output;
  const auto res = runMapfuse("run " + pipeline + sets + " --set outputs.snapshots=[] --out " +
                              (dir / "out").string());
  EXPECT_EQ(res.exit_code, 0) << res.output;
  EXPECT_TRUE(fs::exists(dir / "out" / "map.ply")) << res.output;
}

}  // namespace
namespace {

double slamAte(const fs::path& dir, const std::string& name, const std::string& grabber) {
  const auto res = runMapfuse("run " + slamPipeline(dir, name, grabber).string() +
                              " --set outputs.snapshots=[] --out " + (dir / name).string());
  EXPECT_EQ(res.exit_code, 0) << res.output;
  std::ifstream report(dir / name / "report.json");
  const auto j = nlohmann::json::parse(report);
  return j["robots"][0]["ate"]["translation_m"]["rmse"].get<double>();
}

/// A lens with strong barrel distortion (k1 = -0.25, as a wide-angle RGB-D camera): SLAM on the
/// undistorted frames is as good as on the pinhole originals, and clearly worse without.
TEST(BagCameraModel, UndistortionRecoversThePinholeTrajectory) {
  MAPFUSE_REQUIRE_DATA(folder, "7scenes-redkitchen");
  TempDir dir;
  constexpr int kStride = 5;  // 5 s of the kitchen: enough motion for the lens to matter
  const Recording r = kitchen(folder, kStride);
  Layout l(ColorAs::kRgb8, DepthAs::k16UC1);
  l.radtan = {-0.25, 0.08, 0.001, -0.001, 0.0};
  const fs::path bag = writeBag({"rosbag2", false}, distorted(r, l.radtan), l, dir.path());
  const double pinhole = slamAte(dir.path(), "pinhole", folderGrabberYaml(folder, kStride));
  const double undistorted = slamAte(dir.path(), "undistorted", bagYaml({"rosbag2", false}, bag));
  const double raw =
      slamAte(dir.path(), "raw", bagYaml({"rosbag2", false}, bag, ", undistort: false"));
  std::printf("ATE pinhole %.4f m, distorted+undistorted %.4f m, distorted as pinhole %.4f m\n",
              pinhole, undistorted, raw);
  EXPECT_LE(undistorted, 1.2 * pinhole);
  EXPECT_GT(raw, 1.5 * pinhole);
}

}  // namespace

namespace {

struct Agreement {
  double depth_close = 0;  ///< share of the pinhole frame's depths matched within 5 cm
  double colour_mad = 0;   ///< mean absolute green difference inside the central region
};

Agreement agreement(const Frame& a, const Frame& b) {
  long valid = 0, close = 0, n = 0;
  double mad = 0;
  for (int v = 0; v < b.depth.height(); ++v)
    for (int u = 0; u < b.depth.width(); ++u) {
      const float za = a.depth.at(u, v), zb = b.depth.at(u, v);
      if (zb > 0) ++valid, close += za > 0 && std::abs(za - zb) < 0.05f;
      if (u > 100 && u < 540 && v > 80 && v < 400)
        mad += std::abs(int(a.color.at(u, v, 1)) - int(b.color.at(u, v, 1))), ++n;
    }
  return {static_cast<double>(close) / static_cast<double>(valid), mad / static_cast<double>(n)};
}

/// The frames themselves: undistorting the lens's images gives back the pinhole originals (depth
/// by nearest neighbour, so the same measured depths), and without it they differ.
TEST(BagCameraModel, UndistortedFramesMatchThePinholeOriginals) {
  MAPFUSE_REQUIRE_DATA(folder, "7scenes-redkitchen");
  TempDir dir;
  Recording r = kitchen(folder);
  r.frames.resize(2);
  Layout l(ColorAs::kRgb8, DepthAs::k16UC1);
  l.radtan = {-0.25, 0.08, 0.001, -0.001, 0.0};
  const fs::path bag = writeBag({"rosbag2", false}, distorted(r, l.radtan), l, dir.path());
  const auto on = grabAll(*makeGrabber(bagYaml({"rosbag2", false}, bag)));
  const auto off = grabAll(*makeGrabber(bagYaml({"rosbag2", false}, bag, ", undistort: false")));
  ASSERT_EQ(on.size(), 2u);
  for (std::size_t i = 0; i < on.size(); ++i) {
    const Agreement good = agreement(on[i], r.frames[i]), bad = agreement(off[i], r.frames[i]);
    std::printf(
        "frame %zu: depth within 5 cm %.3f / %.3f, colour MAD %.2f / %.2f (undistorted / "
        "not)\n",
        i, good.depth_close, bad.depth_close, good.colour_mad, bad.colour_mad);
    EXPECT_GT(good.depth_close, 0.98);
    EXPECT_LT(bad.depth_close, 0.8);
    EXPECT_LT(good.colour_mad, 3.0);
    EXPECT_GT(bad.colour_mad, 6.0);
  }
}

}  // namespace

namespace {

/// A sensor whose depth camera sits beside the colour camera (Kinect-like, 5 cm baseline, a
/// slight rotation, its own K): the kitchen's depth frames, taken as what the colour camera
/// would measure, are moved into that depth camera (z-buffered reprojection) and written as the
/// recording's depth; the grabber's registration must give the original depth back.
TEST(BagRegistration, UnregisteredDepthIsRegisteredBackToTheColourCamera) {
  MAPFUSE_REQUIRE_DATA(folder, "7scenes-redkitchen");
  TempDir dir;
  Recording r = kitchen(folder, 10);
  r.frames.resize(4);
  const Intrinsics kc = r.frames.front().intrinsics;  // the originals' grid: the colour camera
  const Intrinsics kd{570.0, 570.0, 316.0, 243.0, 640, 480};
  Eigen::Isometry3d T_color_depth = Eigen::Isometry3d::Identity();
  T_color_depth.linear() = (Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(-0.01, Eigen::Vector3d::UnitX()))
                               .toRotationMatrix();
  T_color_depth.translation() = Eigen::Vector3d(-0.05, 0.002, 0.004);
  Recording unregistered = r;
  const io::DepthRegistration to_depth(kc, kd, T_color_depth.inverse());
  for (std::size_t i = 0; i < r.frames.size(); ++i) {
    const DepthImage d = to_depth.apply(r.frames[i].depth, "test");
    cv::Mat raw(d.height(), d.width(), CV_16UC1);
    for (int v = 0; v < d.height(); ++v)
      for (int u = 0; u < d.width(); ++u)
        raw.at<std::uint16_t>(v, u) = static_cast<std::uint16_t>(std::lround(d.at(u, v) * 1000));
    unregistered.depth_raw[i] = raw;
  }
  Layout l(ColorAs::kJpeg, DepthAs::k16UC1);
  l.depth_info = kd;
  l.color_info = kc;  // the colour images keep their size; only K matters here
  const fs::path bag = writeBag({"rosbag2", false}, unregistered, l, dir.path());
  const Eigen::Quaterniond q(T_color_depth.rotation());
  char reg[256];
  std::snprintf(reg, sizeof reg,
                ", registration: {enabled: true, T_color_depth: [%.9f, %.9f, %.9f, %.12f, "
                "%.12f, %.12f, %.12f]}",
                T_color_depth.translation().x(), T_color_depth.translation().y(),
                T_color_depth.translation().z(), q.x(), q.y(), q.z(), q.w());
  const auto on = grabAll(*makeGrabber(bagYaml({"rosbag2", false}, bag, reg)));
  const auto off = grabAll(*makeGrabber(bagYaml({"rosbag2", false}, bag)));
  ASSERT_EQ(on.size(), r.frames.size());
  for (std::size_t i = 0; i < on.size(); ++i) {
    const DepthImage& a = on[i].depth;
    const DepthImage& b = r.frames[i].depth;
    EXPECT_EQ(on[i].intrinsics.fx, kc.fx);
    EXPECT_FALSE(on[i].color_intrinsics.has_value());
    ASSERT_EQ(a.width(), b.width());
    std::size_t valid = 0, recovered = 0, far = 0, off_close = 0;
    std::vector<double> err;
    for (int v = 0; v < b.height(); ++v)
      for (int u = 0; u < b.width(); ++u) {
        const float zb = b.at(u, v);
        if (!(zb > 0)) continue;
        ++valid;
        const float za = a.at(u, v), zo = off[i].depth.at(u, v);
        if (zo > 0 && std::abs(zo - zb) < 0.01f) ++off_close;
        if (!(za > 0)) continue;
        ++recovered;
        err.push_back(std::abs(za - zb));
        if (std::abs(za - zb) > 0.05) ++far;
      }
    std::sort(err.begin(), err.end());
    const double median = err[err.size() / 2], p95 = err[err.size() * 95 / 100];
    std::printf(
        "frame %zu: %zu of %zu depths recovered (%.4f), median error %.2g m, p95 %.2g m, "
        "beyond 5 cm %.4f; unregistered within 1 cm %.3f\n",
        i, recovered, valid, 1.0 * recovered / valid, median, p95, 1.0 * far / recovered,
        1.0 * off_close / valid);
    // Measured: 0.969-0.972 recovered (the rest: the strips each reprojection disoccludes, and
    // the border), median 0.25 mm and p95 0.48 mm (millimetre rounding of the recording),
    // 0.02 % beyond 5 cm; without registration 0.20 within 1 cm.
    EXPECT_GE(1.0 * recovered / valid, 0.95);
    EXPECT_LT(median, 1e-3);
    EXPECT_LT(p95, 2e-3);
    EXPECT_LT(1.0 * far / recovered, 0.005);
    EXPECT_LT(1.0 * off_close / valid, 0.4);  // without registration: another camera's depth
  }
}

}  // namespace

namespace {

/// The kitchen frames first..last as the folder grabber yields them (bags for two robots).
Recording kitchenRange(const fs::path& folder, int first, int last) {
  return recordingOf(folder, "{type: seven_scenes, params: {path: '" + folder.string() +
                                 "', first: " + std::to_string(first) + ", last: " +
                                 std::to_string(last) + ", color_fx: 525, color_fy: 525}}");
}

/// What robots exchanged by time: per robot the link attempts (time, peer, keyframes, outcome)
/// and the counts of keyframes and summaries received.
std::string exchangeOf(const fs::path& out) {
  std::ifstream in(out / "report.json");
  const auto j = nlohmann::json::parse(in);
  nlohmann::json e = nlohmann::json::array();
  for (const auto& r : j.at("robots")) {
    nlohmann::json attempts = nlohmann::json::array();
    for (const auto& a : r.at("links").at("attempts"))
      // Times to the microsecond: the offset's round trip (+1000 s in the bag, -1000 s in the
      // grabber) moves the last digits of a double, not the time.
      attempts.push_back({std::llround(a.at("t_s").get<double>() * 1e6), a.at("peer"),
                          a.at("own_keyframe"), a.at("peer_keyframe"), a.at("accepted"),
                          a.at("inliers")});
    e.push_back({{"id", r.at("id")},
                 {"keyframes_received", r.at("links").at("keyframes_received")},
                 {"summaries_received", r.at("links").at("summaries_received")},
                 {"links_found", r.at("links").at("links_found")},
                 {"attempts", attempts}});
  }
  return e.dump(1);
}

/// Robots recorded on separate clocks (docs/own-robots.md, "Clocks"): robot2's recorder ran
/// 1000 s ahead. With the compensating clock_offset_s the two-robot template exchanges the same
/// keyframes at the same times and gives the same links and trajectories as the recordings on one
/// clock; without it, robot1 asks robot2 for keyframes "up to now" and gets none of them.
TEST(BagClocks, CompensatedClockOffsetGivesTheSameExchangeLinksAndTrajectories) {
  MAPFUSE_REQUIRE_DATA(folder, "7scenes-redkitchen");
  TempDir dir;
  // The kitchen's frames 0-44 and 20-64: the robots share frames 20-44, so appearance links
  // exist, and each robot's keyframes reach the other only once it has got that far in time.
  const Recording r1 = kitchenRange(folder, 0, 44), r2 = kitchenRange(folder, 20, 64);
  for (const char* d : {"r1", "r2", "r2_ahead"}) fs::create_directories(dir / d);
  const fs::path b1 = writeBag({"rosbag2", false}, r1, {}, dir / "r1");
  const fs::path b2 = writeBag({"rosbag2", false}, r2, {}, dir / "r2");
  Layout ahead;
  ahead.stamp_offset_s = 1000.0;
  const fs::path b2_ahead = writeBag({"rosbag2", false}, r2, ahead, dir / "r2_ahead");
  const std::string pipeline =
      (mapfuse::test::sourceDir() / "pipelines" / "fuse_two_robots_bag.yaml").string();
  const auto run = [&](const std::string& name, const fs::path& second, double offset_s) {
    const std::string sets =
        " --no-progress --set outputs.snapshots=[] --set mapper.params.leaf_size_m=0.05"
        " --set robots.0.grabber.type=rosbag2 --set robots.1.grabber.type=rosbag2"
        " --set robots.0.grabber.params.gt_topic=/tf --set robots.1.grabber.params.gt_topic=/tf"
        " --set robots.0.grabber.params.path=" +
        b1.string() + " --set robots.1.grabber.params.path=" + second.string() +
        " --set robots.1.grabber.params.clock_offset_s=" + std::to_string(offset_s);
    const auto res = runMapfuse("run " + pipeline + sets + " --out " + (dir / name).string());
    EXPECT_EQ(res.exit_code, 0) << res.output;
    return dir / name;
  };
  const fs::path same = run("one_clock", b2, 0.0);
  const fs::path compensated = run("compensated", b2_ahead, -1000.0);
  const fs::path ignored = run("ignored", b2_ahead, 0.0);
  const std::string e_same = exchangeOf(same), e_comp = exchangeOf(compensated);
  std::printf("one clock: %s\nuncompensated: %s\n", e_same.c_str(), exchangeOf(ignored).c_str());
  int links = 0;
  for (const auto& r : nlohmann::json::parse(e_same)) links += r.at("links_found").get<int>();
  ASSERT_GT(links, 0) << "no link to compare";
  EXPECT_EQ(e_same, e_comp);
  for (const char* t : {"trajectory_robot1.txt", "trajectory_robot2.txt"}) {
    const auto a = readTrajectory(same / t), b = readTrajectory(compensated / t);
    ASSERT_GT(a.size(), 10u) << t;
    ASSERT_EQ(a.size(), b.size()) << t;
    double worst = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_NEAR(a[i].t, b[i].t, 1e-9) << t << " " << i;
      for (int k = 0; k < 7; ++k) worst = std::max(worst, std::abs(a[i].v[k] - b[i].v[k]));
    }
    // The fused trajectories go through the server's incremental fusion and optimizer: with
    // stamps that differ in their last bits (the offset's round trip) they agreed within 6e-8
    // (1e-9 before the fusion became incremental); 1 um is far below anything a clock error
    // would do (the uncompensated run has other links altogether).
    EXPECT_LE(worst, 1e-6) << t << ": largest pose difference " << worst;
  }
  // The control: the same recordings with robot2's clock left 1000 s ahead exchange otherwise.
  EXPECT_NE(e_same, exchangeOf(ignored));
}

}  // namespace
