// The CDR decoder of the rosbag2 grabber against the independent writer of the test helpers:
// both byte orders, alignment after odd-sized fields, and every truncation of a message.
#include "../src/cdr.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/test/cdr_writer.hpp"

namespace mapfuse::io::detail {
namespace {

std::vector<std::uint8_t> imageMessage(bool little_endian) {
  test::CdrWriter w(little_endian);
  w.header(1305031102.175304, "/openni_rgb_optical_frame");
  w.u32(2);  // height
  w.u32(3);  // width
  w.str("rgb8");
  w.u8(1);  // is_bigendian: the u32 after it must be realigned to 4
  w.u32(9);
  w.bytes({1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18});
  return w.data();
}

class CdrByteOrder : public ::testing::TestWithParam<bool> {};

TEST_P(CdrByteOrder, ImageRoundTrips) {
  const auto bytes = imageMessage(GetParam());
  const BagImage m = cdrImage("sensor_msgs/Image", bytes.data(), bytes.size(), "msg");
  EXPECT_NEAR(m.stamp_s, 1305031102.175304, 1e-9);
  EXPECT_EQ(m.frame_id, "/openni_rgb_optical_frame");
  EXPECT_EQ(m.height, 2u);
  EXPECT_EQ(m.width, 3u);
  EXPECT_EQ(m.encoding, "rgb8");
  EXPECT_TRUE(m.big_endian);
  EXPECT_EQ(m.step, 9u);
  ASSERT_EQ(m.data.size(), 18u);
  EXPECT_EQ(m.data[17], 18);
  EXPECT_NEAR(cdrHeaderStamp(bytes.data(), 12, "msg"), 1305031102.175304, 1e-9);
}

TEST_P(CdrByteOrder, OdometryAlignsItsDoublesToEight) {
  test::CdrWriter w(GetParam());
  w.header(2.5, "odom");  // 4 + 4 + (4 + 5) bytes: the first double needs 7 bytes of padding
  w.str("base_link");
  for (double v : {1.0, 2.0, 3.0, 0.0, 0.0, std::sin(0.25), std::cos(0.25)}) w.f64(v);
  const auto bytes = w.data();
  const auto t = cdrTransforms("nav_msgs/Odometry", bytes.data(), bytes.size(), "msg");
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].parent, "odom");
  EXPECT_EQ(t[0].child, "base_link");
  EXPECT_DOUBLE_EQ(t[0].T_parent_child.translation().y(), 2.0);
  EXPECT_NEAR(Eigen::AngleAxisd(t[0].T_parent_child.rotation()).angle(), 0.5, 1e-12);
}

INSTANTIATE_TEST_SUITE_P(Endianness, CdrByteOrder, ::testing::Values(true, false),
                         [](const auto& info) { return info.param ? "Little" : "Big"; });

TEST(Cdr, EveryTruncationIsAnErrorNamingTheMessage) {
  const auto bytes = imageMessage(true);
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    try {
      cdrImage("sensor_msgs/Image", bytes.data(), n, "bag.db3: topic /rgb, message 7");
      ADD_FAILURE() << "no error at " << n << " bytes";
    } catch (const IoError& e) {
      EXPECT_NE(std::string(e.what()).find("bag.db3: topic /rgb, message 7"), std::string::npos)
          << e.what();
    }
  }
}

TEST(Cdr, ASequenceLongerThanTheMessageIsRefusedBeforeAllocating) {
  test::CdrWriter w;
  w.header(0, "");
  w.str("png");
  w.u32(0xFFFFFFF0u);  // claims ~4 GB of data
  const auto bytes = w.data();
  try {
    cdrImage("sensor_msgs/CompressedImage", bytes.data(), bytes.size(), "m");
    ADD_FAILURE() << "accepted";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("claims 4294967280 elements"), std::string::npos)
        << e.what();
  }
}

TEST(Cdr, OtherEncapsulationsAreNamed) {
  std::vector<std::uint8_t> xcdr2 = {0x00, 0x07, 0, 0, 0, 0, 0, 0};
  try {
    cdrHeaderStamp(xcdr2.data(), xcdr2.size(), "m");
    ADD_FAILURE() << "accepted";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("is not plain CDR"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace mapfuse::io::detail
