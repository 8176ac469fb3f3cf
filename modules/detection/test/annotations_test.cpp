// Training positives from annotated photos: opencv_annotation files and YOLO folders give the
// same boxes, and the same boxes give the same training data whichever format they came in.
#include <cstring>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "mapfuse/core/error.hpp"
#include "mapfuse/detection/training_data.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::detection {
namespace {

namespace fs = std::filesystem;

/// Two 320x240 photos with a dark "robot" box each (and one photo without), in both formats.
struct AnnotatedPhotos {
  test::TempDir dir;
  fs::path yolo = dir / "yolo", opencv = dir / "opencv" / "robots.txt";
  AnnotatedPhotos() {
    fs::create_directories(yolo);
    fs::create_directories(opencv.parent_path());
    std::ofstream ann(opencv);
    const int boxes[2][4] = {{40, 60, 48, 64}, {200, 100, 60, 80}};  // x y w h
    for (int i = 0; i < 3; ++i) {
      cv::Mat img(240, 320, CV_8UC3, cv::Scalar(180, 170, 160));
      cv::randu(img, cv::Scalar(120, 120, 120), cv::Scalar(220, 220, 220));
      const std::string name = "photo" + std::to_string(i) + ".png";
      std::ofstream txt(yolo / ("photo" + std::to_string(i) + ".txt"));
      if (i < 2) {
        const auto& b = boxes[i];
        cv::rectangle(img, cv::Rect(b[0], b[1], b[2], b[3]), cv::Scalar(30, 30, 30), cv::FILLED);
        ann << "../yolo/" << name << " 1 " << b[0] << " " << b[1] << " " << b[2] << " " << b[3]
            << "\n";
        txt << "0 " << (b[0] + b[2] / 2.0) / 320 << " " << (b[1] + b[3] / 2.0) / 240 << " "
            << b[2] / 320.0 << " " << b[3] / 240.0 << "\n";
      } else {
        ann << "../yolo/" << name << " 0\n";
      }
      cv::imwrite((yolo / name).string(), img);
    }
  }
};

TEST(Annotations, OpencvAndYoloFormatsGiveTheSameBoxesAndTrainingData) {
  AnnotatedPhotos photos;
  const auto a = readAnnotations(photos.opencv.string());
  const auto b = readAnnotations(photos.yolo.string());
  ASSERT_EQ(a.size(), 3u);
  ASSERT_EQ(b.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(fs::canonical(a[i].image), fs::canonical(b[i].image));
    EXPECT_EQ(a[i].boxes, b[i].boxes) << i;
  }
  EXPECT_EQ(a[0].boxes.at(0), (std::array<int, 4>{40, 60, 87, 123}));
  TrainingDataParams p;
  TrainingData da, db;
  addAnnotatedImages(a, p, da);
  addAnnotatedImages(b, p, db);
  EXPECT_EQ(da.positive_boxes, 2u);
  EXPECT_EQ(da.set.positives.size(), 2u * (1 + static_cast<std::size_t>(p.augmentations)));
  EXPECT_EQ(da.negative_images, 3u);
  ASSERT_EQ(da.set.positives.size(), db.set.positives.size());
  for (std::size_t i = 0; i < da.set.positives.size(); ++i) {
    const auto& x = da.set.positives[i];
    const auto& y = db.set.positives[i];
    ASSERT_EQ(x.width(), p.window_width);
    ASSERT_EQ(x.height(), p.window_height);
    EXPECT_EQ(std::memcmp(x.data(), y.data(), x.pixelCount()), 0) << i;
  }
  // The robot is the dark box: the un-augmented crop is darker than the photo around it.
  double mean = 0;
  for (std::size_t i = 0; i < da.crops[0].pixelCount(); ++i) mean += da.crops[0].data()[i];
  EXPECT_LT(mean / static_cast<double>(da.crops[0].pixelCount()), 120.0);
}

TEST(Annotations, MalformedLinesNameFileAndLine) {
  test::TempDir dir;
  const auto ann = dir / "a.txt";
  std::ofstream(ann) << "img.png 2 1 2 3 4\n";
  try {
    readOpencvAnnotations(ann.string());
    ADD_FAILURE() << "accepted";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(ann.string() + ":1: 2 boxes need 10 fields"),
              std::string::npos)
        << e.what();
  }
  fs::create_directories(dir / "y");
  cv::imwrite((dir / "y" / "p.png").string(), cv::Mat(10, 10, CV_8UC1, cv::Scalar(0)));
  std::ofstream(dir / "y" / "p.txt") << "0 0.5 0.5 1.5 0.2\n";
  try {
    readYoloFolder((dir / "y").string());
    ADD_FAILURE() << "accepted";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("p.txt:1: YOLO boxes are normalised"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace mapfuse::detection
