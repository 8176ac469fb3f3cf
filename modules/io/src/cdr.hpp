#pragma once
// Internal: OMG CDR (XCDR1, as ROS 2's rmw serialises messages into rosbag2) for the few message
// types the bag grabbers read. A message starts with a 4-byte encapsulation header: 0x00 0x00 is
// big-endian CDR, 0x00 0x01 little-endian, then two option bytes. Every primitive is aligned to
// its size (doubles to 8) counted from the first byte after that header; a string is a uint32
// length including its terminating NUL, then the bytes; a sequence a uint32 count, then the
// elements; a fixed array (float64[9]) only the elements. Any read past the end is an IoError
// naming the message, never an out-of-bounds access (fuzzed: test/fuzz/fuzz_cdr.cpp).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "bag_reader.hpp"

namespace mapfuse::io::detail {

class CdrReader {
 public:
  /// `where` names the message in errors ("bag.db3: topic /tf, message 12").
  CdrReader(const std::uint8_t* data, std::size_t size, std::string where);

  std::uint8_t u8();
  std::uint32_t u32();
  std::int32_t i32();
  double f64();
  std::string str();
  std::vector<std::uint8_t> bytes();  ///< sequence<uint8>
  std::vector<double> f64seq();       ///< sequence<float64>
  void f64array(double* out, std::size_t n);
  /// A sequence's element count, checked against the bytes left (each element >= min_bytes).
  std::uint32_t count(std::size_t min_bytes);
  double stamp();  ///< builtin_interfaces/Time: int32 sec, uint32 nanosec -> seconds
  std::size_t offset() const { return at_; }

 private:
  void align(std::size_t n);
  void need(std::size_t n, const char* what);
  template <class T>
  T scalar(const char* what);

  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t at_ = 4;  ///< after the encapsulation header
  bool little_endian_ = true;
  std::string where_;
};

/// sensor_msgs/msg/Image or sensor_msgs/msg/CompressedImage (by `type`, ROS 1 spelling).
BagImage cdrImage(const std::string& type, const std::uint8_t* data, std::size_t size,
                  const std::string& where);
/// Only the header stamp of an image message (its first field).
double cdrHeaderStamp(const std::uint8_t* data, std::size_t size, const std::string& where);
BagCameraInfo cdrCameraInfo(const std::uint8_t* data, std::size_t size, const std::string& where);
/// tf2_msgs/msg/TFMessage, geometry_msgs/msg/PoseStamped or nav_msgs/msg/Odometry.
std::vector<BagTransform> cdrTransforms(const std::string& type, const std::uint8_t* data,
                                        std::size_t size, const std::string& where);

}  // namespace mapfuse::io::detail
