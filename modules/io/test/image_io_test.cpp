#include "mapfuse/io/image_io.hpp"

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "mapfuse/core/error.hpp"
#include "mapfuse/test/support.hpp"
#include "test_helpers.hpp"

namespace mapfuse::io {
namespace {

namespace fs = std::filesystem;

using testing::ioErrorOf;

TEST(ImageIo, SevenScenesColourAndDepth) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const auto color = readColorImage((dir / "frame-000000.color.jpg").string(), {640, 480});
  EXPECT_EQ(color.width(), 640);
  EXPECT_EQ(color.height(), 480);
  const auto depth = readDepthImage((dir / "frame-000000.depth.png").string(),
                                    kMillimetreDepthUnitsPerMetre, {640, 480});
  std::size_t valid = 0;
  float lo = 1e9f, hi = 0.f;
  for (std::size_t i = 0; i < depth.pixelCount(); ++i) {
    const float z = depth.data()[i];
    if (z <= 0) continue;
    ++valid;
    lo = std::min(lo, z);
    hi = std::max(hi, z);
    // millimetre steps
    EXPECT_NEAR(z * 1000.0f, std::round(z * 1000.0f), 2e-3f);
  }
  EXPECT_GT(valid, depth.pixelCount() / 2);
  EXPECT_GT(lo, 0.2f);  // a Kinect v1 sees nothing closer
  EXPECT_LT(hi, 10.f);  // and nothing (valid) beyond ~8 m; 65535 must not appear as 65.5 m
}

TEST(ImageIo, TumDepthIsFiveThousandPerMetre) {
  MAPFUSE_REQUIRE_DATA(dir, "rgbd-single-frames/other_formats");
  const auto depth = readDepthImage((dir / "TUM_depth.png").string(), kTumDepthUnitsPerMetre);
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < depth.pixelCount(); ++i)
    if (depth.data()[i] > 0) sum += depth.data()[i], ++n;
  ASSERT_GT(n, 0u);
  EXPECT_GT(sum / n, 0.5);
  EXPECT_LT(sum / n, 6.0);
  const auto color = readColorImage((dir / "TUM_color.png").string());
  EXPECT_EQ(color.width(), depth.width());
  EXPECT_EQ(color.height(), depth.height());
}

TEST(ImageIo, DepthRoundTripAndInvalidValues) {
  DepthImage d(4, 3);
  d.at(0, 0) = 1.234f;
  d.at(1, 0) = 65.535f;  // raw 65535 is "invalid" on reading
  d.at(3, 2) = 0.5f;
  test::TempDir tmp;
  const auto path = (tmp / "d.png").string();
  d.at(1, 0) = 0.f;
  writeDepthPng(d, path, 1000.0);
  const auto r = readDepthImage(path, 1000.0, {4, 3});
  EXPECT_FLOAT_EQ(r.at(0, 0), 1.234f);
  EXPECT_FLOAT_EQ(r.at(3, 2), 0.5f);
  EXPECT_EQ(r.at(1, 0), 0.f);
  // A depth beyond 16 bits is refused and leaves nothing behind.
  d.at(2, 1) = 70.f;
  EXPECT_THROW(writeDepthPng(d, (tmp / "far.png").string(), 1000.0), InputError);
  EXPECT_FALSE(fs::exists(tmp / "far.png"));
}

TEST(ImageIo, ColourRoundTripKeepsRgbOrder) {
  ColorImage c(2, 2);
  c.at(0, 0, 0) = 255;  // pure red
  c.at(1, 1, 2) = 200;  // blue
  test::TempDir tmp;
  const auto path = (tmp / "c.png").string();
  writeColorImage(c, path);
  const auto r = readColorImage(path);
  EXPECT_EQ(r.at(0, 0, 0), 255);
  EXPECT_EQ(r.at(0, 0, 2), 0);
  EXPECT_EQ(r.at(1, 1, 2), 200);
}

TEST(ImageIo, BadInputsNameTheFile) {
  test::TempDir tmp;
  const auto missing = (tmp / "missing.png").string();
  EXPECT_NE(ioErrorOf([&] { readDepthImage(missing, 1000); }).find(missing + "': file does not"),
            std::string::npos);

  const auto empty = (tmp / "empty.png").string();
  std::ofstream(empty).close();
  EXPECT_NE(ioErrorOf([&] { readColorImage(empty); }).find(empty + "': file is empty"),
            std::string::npos);

  const auto garbage = (tmp / "garbage.png").string();
  std::ofstream(garbage, std::ios::binary) << "\x89PNG\r\n\x1a\n this is not really a png";
  EXPECT_NE(ioErrorOf([&] { readDepthImage(garbage, 1000); }).find(garbage + "': corrupt"),
            std::string::npos);

  const auto eight_bit = (tmp / "eight.png").string();
  writeColorImage(ColorImage(8, 8), eight_bit);
  EXPECT_NE(ioErrorOf([&] { readDepthImage(eight_bit, 1000); }).find("has 8-bit pixels"),
            std::string::npos);

  const auto small = (tmp / "small.png").string();
  writeDepthPng(DepthImage(8, 8, 1.0f), small, 1000);
  const auto msg = ioErrorOf([&] { readDepthImage(small, 1000, {640, 480}); });
  EXPECT_NE(msg.find(small), std::string::npos);
  EXPECT_NE(msg.find("is 8x8 pixels, expected 640x480"), std::string::npos);
  // A 16-bit depth PNG is not a colour image.
  EXPECT_NE(ioErrorOf([&] { readColorImage(small); }).find("16-bit"), std::string::npos);
}

TEST(ImageIo, ReusedDecoderRejectsACorruptFileAfterAGoodOne) {
  // Regression: cv::imdecode into a reused Mat keeps the previous image when decoding fails, so a
  // corrupt frame in a sequence was silently replaced by the frame before it.
  test::TempDir tmp;
  const auto good = (tmp / "good.png").string();
  writeDepthPng(DepthImage(8, 8, 1.0f), good, 1000);
  // The good file cut after its header (IHDR): it passes the header checks and fails inside
  // cv::imdecode, the case of the regression.
  const auto bad = (tmp / "bad.png").string();
  {
    std::ifstream in(good, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(bad, std::ios::binary) << bytes.substr(0, 41) << "garbage";
  }
  ImageDecoder decoder;
  EXPECT_EQ(decoder.readDepth(good, 1000).width(), 8);
  EXPECT_NE(ioErrorOf([&] { decoder.readDepth(bad, 1000); }).find(bad + "': corrupt"),
            std::string::npos);
  const auto good_color = (tmp / "good.jpg").string();
  writeColorImage(ColorImage(8, 8), good_color);
  EXPECT_EQ(decoder.readColor(good_color).width(), 8);
  EXPECT_NE(ioErrorOf([&] { decoder.readColor(bad); }).find("corrupt"), std::string::npos);
}

/// Returns the file's bytes with the size its header states replaced: the JPEG frame header
/// (SOF0, height then width) or the PNG IHDR (width then height). Nothing else changes, so the
/// data behind the header is far too short for the claimed size, as in a decompression bomb.
void claimSize(const std::string& path, std::uint32_t width, std::uint32_t height) {
  std::string b;
  {
    std::ifstream in(path, std::ios::binary);
    b.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const auto put = [&](std::size_t at, std::uint32_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) b[at + i] = static_cast<char>(v >> (8 * (bytes - 1 - i)));
  };
  if (b.compare(1, 3, "PNG") == 0) {
    put(16, width, 4);
    put(20, height, 4);
  } else {
    const auto sof = b.find("\xff\xc0");
    ASSERT_NE(sof, std::string::npos);
    put(sof + 5, height, 2);
    put(sof + 7, width, 2);
  }
  std::ofstream(path, std::ios::binary | std::ios::trunc) << b;
}

TEST(ImageIo, HeaderClaimingAHugeImageIsRefusedBeforeDecoding) {
  // Fuzz finding image/decode-bomb-128s: a 522-byte JPEG claiming 12096x14895 pixels took 128 s
  // and 1.3 GB inside cv::imdecode. 4097x4097 is just above the 16 Mpixel limit and decodes in
  // about a second without the check.
  test::TempDir tmp;
  const auto jpeg = (tmp / "bomb.jpg").string();
  writeColorImage(ColorImage(16, 8), jpeg);
  claimSize(jpeg, 4097, 4097);
  auto msg = ioErrorOf([&] { readColorImage(jpeg); });
  EXPECT_NE(msg.find(jpeg + "': its header claims 4097x4097 pixels"), std::string::npos) << msg;
  // With an expected size, any other claimed size is refused (also without decoding).
  claimSize(jpeg, 12096, 14895);
  msg = ioErrorOf([&] { readColorImage(jpeg, {640, 480}); });
  EXPECT_NE(msg.find(jpeg + "' is 12096x14895 pixels, expected 640x480"), std::string::npos) << msg;

  const auto png = (tmp / "bomb.png").string();
  writeDepthPng(DepthImage(4, 3, 1.0f), png, 1000);
  claimSize(png, 100000, 100000);
  msg = ioErrorOf([&] { readDepthImage(png, 1000); });
  EXPECT_NE(msg.find(png + "': its header claims 100000x100000 pixels"), std::string::npos) << msg;
  // The header check leaves real images alone.
  writeColorImage(ColorImage(16, 8), jpeg);
  EXPECT_EQ(readColorImage(jpeg, {16, 8}).width(), 16);
}

TEST(ImageIo, OnlyPngAndJpegReachTheDecoders) {
  // Fuzz finding image/dicom-assert-abort: bytes that are neither PNG nor JPEG went to
  // cv::imdecode, which gave a file with "DICM" at byte 128 to GDCM's DICOM reader, and that
  // asserted (abort: the whole run lost). Such files are now an IoError naming the file.
  test::TempDir tmp;
  const auto dicom = (tmp / "frame.png").string();
  {
    std::string bytes(132, '\0');
    bytes.replace(128, 4, "DICM");
    bytes += std::string("\x02\x00\x10\x00UI\xff\xff", 8) + std::string(64, '\xff');
    std::ofstream(dicom, std::ios::binary) << bytes;
  }
  auto msg = ioErrorOf([&] { readDepthImage(dicom, 1000); });
  EXPECT_NE(msg.find(dicom + "': not a PNG or JPEG file"), std::string::npos) << msg;
  msg = ioErrorOf([&] { ImageDecoder().readColor(dicom); });
  EXPECT_NE(msg.find("not a PNG or JPEG file"), std::string::npos) << msg;
  const auto bmp = (tmp / "frame.bmp").string();  // a format OpenCV reads, but not ours
  ASSERT_TRUE(cv::imwrite(bmp, cv::Mat(4, 4, CV_8UC3, cv::Scalar(1, 2, 3))));
  EXPECT_NE(ioErrorOf([&] { readColorImage(bmp); }).find("not a PNG or JPEG file"),
            std::string::npos);
}

}  // namespace
}  // namespace mapfuse::io
