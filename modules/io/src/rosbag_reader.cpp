// Grabber `rosbag`: ROS 1 bags read with Debian's rosbag_storage (librosbag-storage-dev) and the
// generated message headers (libsensor-msgs-dev, ...). Optional: without them the grabber throws
// UnavailableError naming the packages.
#include <filesystem>

#include "bag_reader.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/io/bag.hpp"

#ifdef MAPFUSE_HAVE_ROSBAG
#include <geometry_msgs/PoseStamped.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/Header.h>
#include <tf2_msgs/TFMessage.h>

namespace mapfuse::io::detail {
/// The std_msgs/Header every image message starts with, deserialised alone: indexing a bag reads
/// its stamps without copying the pixels. MD5 "*" makes rosbag accept it for any type.
struct HeaderPeek {
  std_msgs::Header header;
};
}  // namespace mapfuse::io::detail

namespace ros::message_traits {
template <>
struct MD5Sum<mapfuse::io::detail::HeaderPeek> {
  static const char* value() { return "*"; }
  static const char* value(const mapfuse::io::detail::HeaderPeek&) { return "*"; }
};
template <>
struct DataType<mapfuse::io::detail::HeaderPeek> {
  static const char* value() { return "*"; }
  static const char* value(const mapfuse::io::detail::HeaderPeek&) { return "*"; }
};
template <>
struct Definition<mapfuse::io::detail::HeaderPeek> {
  static const char* value() { return ""; }
  static const char* value(const mapfuse::io::detail::HeaderPeek&) { return ""; }
};
}  // namespace ros::message_traits

namespace ros::serialization {
template <>
struct Serializer<mapfuse::io::detail::HeaderPeek> {
  template <typename Stream, typename T>
  inline static void allInOne(Stream& stream, T m) {
    stream.next(m.header);
  }
  ROS_DECLARE_ALLINONE_SERIALIZER
};
}  // namespace ros::serialization
#endif

namespace mapfuse::io {

#ifdef MAPFUSE_HAVE_ROSBAG

bool rosbagAvailable() {
  return true;
}

namespace detail {
namespace {

Eigen::Isometry3d isometry(double tx, double ty, double tz, const Eigen::Quaterniond& q) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = Eigen::Vector3d(tx, ty, tz);
  return T;
}

class Rosbag1Reader final : public BagReader {
 public:
  explicit Rosbag1Reader(std::string path) : path_(std::move(path)) {
    std::error_code ec;
    if (path_.empty()) throw IoError("ROS 1 bag is not set (parameter 'path')");
    if (!std::filesystem::is_regular_file(path_, ec))
      throw IoError("ROS 1 bag '" + path_ + "' does not exist or is not a file");
    guard("opening it", [&] {
      bag_.open(path_, rosbag::bagmode::Read);
      rosbag::View all(bag_);
      for (const rosbag::ConnectionInfo* c : all.getConnections())
        topics_.emplace(c->topic, c->datatype);
    });
  }

  const std::string& path() const override { return path_; }
  const std::map<std::string, std::string>& topics() const override { return topics_; }

  std::vector<BagImageRef> imageRefs(const std::string& topic) override {
    std::vector<BagImageRef> out;
    auto& messages = messages_[topic];
    guard("reading topic '" + topic + "'", [&] {
      rosbag::View view(bag_, rosbag::TopicQuery(topic));
      for (const rosbag::MessageInstance& m : view) {
        const auto peek = m.instantiate<HeaderPeek>();
        out.push_back({peek->header.stamp.toSec(), messages.size()});
        messages.push_back(m);
      }
    });
    return out;
  }

  BagImage readImage(const std::string& topic, const BagImageRef& ref) override {
    BagImage out;
    guard("reading topic '" + topic + "' message " + std::to_string(ref.id), [&] {
      const rosbag::MessageInstance& m = messages_.at(topic).at(ref.id);
      if (const auto c = m.instantiate<sensor_msgs::CompressedImage>()) {
        out.compressed = true;
        out.stamp_s = c->header.stamp.toSec();
        out.frame_id = c->header.frame_id;
        out.encoding = c->format;
        out.data = std::move(c->data);
      } else if (const auto i = m.instantiate<sensor_msgs::Image>()) {
        out.stamp_s = i->header.stamp.toSec();
        out.frame_id = i->header.frame_id;
        out.encoding = i->encoding;
        out.width = i->width;
        out.height = i->height;
        out.step = i->step;
        out.big_endian = i->is_bigendian != 0;
        out.data = std::move(i->data);
      } else {
        throw IoError("recording '" + path_ + "' topic '" + topic + "' holds " + m.getDataType() +
                      ", not an image");
      }
    });
    return out;
  }

  std::optional<BagCameraInfo> firstCameraInfo(const std::string& topic) override {
    std::optional<BagCameraInfo> out;
    guard("reading topic '" + topic + "'", [&] {
      rosbag::View view(bag_, rosbag::TopicQuery(topic));
      for (const rosbag::MessageInstance& m : view) {
        const auto c = m.instantiate<sensor_msgs::CameraInfo>();
        if (!c) continue;
        BagCameraInfo info;
        info.width = c->width;
        info.height = c->height;
        info.distortion_model = c->distortion_model;
        info.d = c->D;
        for (int i = 0; i < 9; ++i) info.k[i] = c->K[static_cast<std::size_t>(i)];
        out = std::move(info);
        return;
      }
    });
    return out;
  }

  std::vector<BagTransform> transforms(const std::string& topic) override {
    std::vector<BagTransform> out;
    const std::string where = "recording '" + path_ + "' topic '" + topic + "'";
    guard("reading topic '" + topic + "'", [&] {
      rosbag::View view(bag_, rosbag::TopicQuery(topic));
      for (const rosbag::MessageInstance& m : view) {
        if (const auto tf = m.instantiate<tf2_msgs::TFMessage>()) {
          for (const auto& t : tf->transforms) {
            const auto& r = t.transform.rotation;
            const auto& p = t.transform.translation;
            out.push_back({t.header.stamp.toSec(), t.header.frame_id, t.child_frame_id,
                           isometry(p.x, p.y, p.z, rosQuaternion(r.x, r.y, r.z, r.w, where))});
          }
        } else if (const auto ps = m.instantiate<geometry_msgs::PoseStamped>()) {
          out.push_back({ps->header.stamp.toSec(), ps->header.frame_id, "", pose(ps->pose, where)});
        } else if (const auto od = m.instantiate<nav_msgs::Odometry>()) {
          out.push_back({od->header.stamp.toSec(), od->header.frame_id, od->child_frame_id,
                         pose(od->pose.pose, where)});
        }
      }
    });
    return out;
  }

 private:
  static Eigen::Isometry3d pose(const geometry_msgs::Pose& p, const std::string& where) {
    const auto& q = p.orientation;
    return isometry(p.position.x, p.position.y, p.position.z,
                    rosQuaternion(q.x, q.y, q.z, q.w, where));
  }

  /// Runs `f`, turning the library's exceptions (rosbag::BagException for a truncated or corrupt
  /// file, ros::Exception for a message shorter than its type) into one IoError naming the bag.
  template <class F>
  void guard(const std::string& what, F&& f) {
    try {
      f();
    } catch (const mapfuse::Error&) {
      throw;
    } catch (const std::exception& e) {
      throw IoError("cannot read ROS 1 bag '" + path_ + "' (" + what + "): " + e.what() +
                    " -- is the file truncated or not a ROS 1 bag?");
    }
  }

  std::string path_;
  rosbag::Bag bag_;
  std::map<std::string, std::string> topics_;
  std::map<std::string, std::vector<rosbag::MessageInstance>> messages_;
};

}  // namespace
}  // namespace detail

RosbagGrabber::RosbagGrabber(Params params)
    : BagGrabber(params, std::make_unique<detail::Rosbag1Reader>(params.path), "ROS 1 bag") {}

#else

bool rosbagAvailable() {
  return false;
}

namespace {
BagParams unavailable(const BagParams&) {
  throw UnavailableError(
      "grabber rosbag: this mapfuse was built without ROS 1 bag support (Debian packages "
      "librosbag-storage-dev libsensor-msgs-dev libgeometry-msgs-dev libnav-msgs-dev "
      "libtf2-msgs-dev; install them and re-run cmake), or convert the recording to ROS 2 "
      "(grabber rosbag2)");
}
}  // namespace

RosbagGrabber::RosbagGrabber(Params params) : BagGrabber(unavailable(params), nullptr, "") {}

#endif

}  // namespace mapfuse::io
