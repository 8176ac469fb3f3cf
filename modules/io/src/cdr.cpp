#include "cdr.hpp"

#include <cstring>

#include "mapfuse/core/error.hpp"

namespace mapfuse::io::detail {

CdrReader::CdrReader(const std::uint8_t* data, std::size_t size, std::string where)
    : data_(data), size_(size), where_(std::move(where)) {
  if (size < 4)
    throw IoError(where_ + ": CDR message of " + std::to_string(size) +
                  " bytes has no 4-byte encapsulation header");
  if (data[0] != 0 || data[1] > 1)
    throw IoError(where_ + ": CDR encapsulation " + std::to_string(data[0]) + " " +
                  std::to_string(data[1]) +
                  " is not plain CDR (0 0 big-endian, 0 1 little-endian; XCDR2 and "
                  "parameter lists are not read)");
  little_endian_ = data[1] == 1;
}

void CdrReader::align(std::size_t n) {
  const std::size_t body = at_ - 4;
  const std::size_t pad = (n - body % n) % n;
  need(pad, "alignment padding");
  at_ += pad;
}

void CdrReader::need(std::size_t n, const char* what) {
  if (n > size_ - at_)
    throw IoError(where_ + ": CDR message ends at byte " + std::to_string(size_) + ", " + what +
                  " at byte " + std::to_string(at_) + " needs " + std::to_string(n) +
                  " (a truncated message or another type)");
}

template <class T>
T CdrReader::scalar(const char* what) {
  align(sizeof(T));
  need(sizeof(T), what);
  std::uint8_t b[sizeof(T)];
  std::memcpy(b, data_ + at_, sizeof(T));
  at_ += sizeof(T);
  // The host is little-endian (x86-64, arm64); a big-endian message is byte-swapped.
  if (!little_endian_)
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  T value;
  std::memcpy(&value, b, sizeof(T));
  return value;
}

std::uint8_t CdrReader::u8() {
  return scalar<std::uint8_t>("a uint8");
}
std::uint32_t CdrReader::u32() {
  return scalar<std::uint32_t>("a uint32");
}
std::int32_t CdrReader::i32() {
  return scalar<std::int32_t>("an int32");
}
double CdrReader::f64() {
  return scalar<double>("a float64");
}

std::uint32_t CdrReader::count(std::size_t min_bytes) {
  const std::uint32_t n = u32();
  if (min_bytes > 0 && n > (size_ - at_) / min_bytes)
    throw IoError(where_ + ": CDR sequence at byte " + std::to_string(at_) + " claims " +
                  std::to_string(n) + " elements, more than the " + std::to_string(size_ - at_) +
                  " bytes left hold");
  return n;
}

std::string CdrReader::str() {
  const std::uint32_t n = count(1);
  if (n == 0) return "";  // some writers emit length 0 for an empty string
  need(n, "a string");
  if (data_[at_ + n - 1] != 0)
    throw IoError(where_ + ": CDR string at byte " + std::to_string(at_) +
                  " does not end with NUL");
  std::string s(reinterpret_cast<const char*>(data_ + at_), n - 1);
  at_ += n;
  return s;
}

std::vector<std::uint8_t> CdrReader::bytes() {
  const std::uint32_t n = count(1);
  std::vector<std::uint8_t> out(data_ + at_, data_ + at_ + n);
  at_ += n;
  return out;
}

std::vector<double> CdrReader::f64seq() {
  const std::uint32_t n = count(8);
  std::vector<double> out(n);
  f64array(out.data(), n);
  return out;
}

void CdrReader::f64array(double* out, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) out[i] = f64();
}

double CdrReader::stamp() {
  const std::int32_t sec = i32();
  const std::uint32_t nsec = u32();
  return static_cast<double>(sec) + static_cast<double>(nsec) * 1e-9;
}

namespace {

Eigen::Isometry3d readPose(CdrReader& r, const std::string& where) {
  // geometry_msgs/Pose: Point (x y z), Quaternion (x y z w); Transform has the same layout.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  double v[7];
  r.f64array(v, 7);
  T.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  T.linear() = rosQuaternion(v[3], v[4], v[5], v[6], where).toRotationMatrix();
  return T;
}

}  // namespace

double cdrHeaderStamp(const std::uint8_t* data, std::size_t size, const std::string& where) {
  CdrReader r(data, size, where);
  return r.stamp();
}

BagImage cdrImage(const std::string& type, const std::uint8_t* data, std::size_t size,
                  const std::string& where) {
  CdrReader r(data, size, where);
  BagImage m;
  m.stamp_s = r.stamp();
  m.frame_id = r.str();
  if (type == "sensor_msgs/CompressedImage") {
    m.compressed = true;
    m.encoding = r.str();
    m.data = r.bytes();
    return m;
  }
  m.height = r.u32();
  m.width = r.u32();
  m.encoding = r.str();
  m.big_endian = r.u8() != 0;
  m.step = r.u32();
  m.data = r.bytes();
  return m;
}

BagCameraInfo cdrCameraInfo(const std::uint8_t* data, std::size_t size, const std::string& where) {
  CdrReader r(data, size, where);
  BagCameraInfo c;
  r.stamp();
  r.str();  // frame_id
  c.height = r.u32();
  c.width = r.u32();
  c.distortion_model = r.str();
  c.d = r.f64seq();
  r.f64array(c.k, 9);
  return c;  // r, p, binning and roi follow; not needed
}

std::vector<BagTransform> cdrTransforms(const std::string& type, const std::uint8_t* data,
                                        std::size_t size, const std::string& where) {
  CdrReader r(data, size, where);
  std::vector<BagTransform> out;
  if (type == "tf2_msgs/TFMessage") {
    // Each TransformStamped is at least a stamp, two strings' lengths and 7 doubles.
    const std::uint32_t n = r.count(8 + 4 + 4 + 7 * 8);
    for (std::uint32_t i = 0; i < n; ++i) {
      BagTransform t;
      t.stamp_s = r.stamp();
      t.parent = r.str();
      t.child = r.str();
      t.T_parent_child = readPose(r, where);
      out.push_back(std::move(t));
    }
    return out;
  }
  BagTransform t;
  t.stamp_s = r.stamp();
  t.parent = r.str();
  if (type == "nav_msgs/Odometry") t.child = r.str();
  t.T_parent_child = readPose(r, where);
  out.push_back(std::move(t));
  return out;
}

}  // namespace mapfuse::io::detail
