// Training positives from annotated photos: opencv_annotation files and YOLO folders give the
// same boxes, and the same boxes give the same training data whichever format they came in.
#include <cstring>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "mapfuse/core/error.hpp"
#include "mapfuse/detection/annotation_export.hpp"
#include "mapfuse/detection/detection_eval.hpp"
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

// The Ultralytics layout (DATA/images/x.png, DATA/labels/x.txt) is read whether the folder given
// is DATA or DATA/images (the form data.yaml files name).
TEST(Annotations, YoloLabelsBesideTheImagesFolderAreFoundFromEitherFolder) {
  test::TempDir dir;
  fs::create_directories(dir / "data" / "images" / "train");
  fs::create_directories(dir / "data" / "labels" / "train");
  cv::imwrite((dir / "data" / "images" / "train" / "p.png").string(),
              cv::Mat(20, 40, CV_8UC1, cv::Scalar(0)));
  std::ofstream(dir / "data" / "labels" / "train" / "p.txt") << "0 0.5 0.5 0.5 0.5\n";
  for (const fs::path& folder :
       {dir / "data", dir / "data" / "images", dir / "data" / "images" / "train"}) {
    const auto photos = readYoloFolder(folder.string());
    ASSERT_EQ(photos.size(), 1u) << folder;
    ASSERT_EQ(photos[0].boxes.size(), 1u) << folder;
    EXPECT_EQ(photos[0].boxes[0][0], 10) << folder;  // u0
    EXPECT_EQ(photos[0].boxes[0][1], 5) << folder;   // v0
  }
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

namespace mapfuse::detection {
namespace {

/// A simulator robot folder of 8 frames: a robot fully visible in frames 0-2, only partly in
/// frame 3, none in 4-7 (visibility.txt as docs/simulator.md describes it).
fs::path fakeSimFolder(const fs::path& dir) {
  const fs::path robot = dir / "sim" / "robot1";
  fs::create_directories(robot / "rgb");
  fs::create_directories(robot / "depth");
  std::ofstream assoc(robot / "associations.txt"), vis(robot / "visibility.txt");
  for (int i = 0; i < 8; ++i) {
    const double t = 1.0 + i / 30.0;
    char name[32];
    std::snprintf(name, sizeof name, "%.6f.png", t);
    cv::imwrite((robot / "rgb" / name).string(), cv::Mat(240, 320, CV_8UC3, cv::Scalar(i, i, i)));
    cv::imwrite((robot / "depth" / name).string(), cv::Mat(240, 320, CV_16UC1, cv::Scalar(10000)));
    assoc << std::fixed << t << " rgb/" << name << " " << t << " depth/" << name << "\n";
    const bool seen = i < 4;
    const double fraction = i < 3 ? 0.9 : 0.4;
    const int u0 = 50 + 10 * i, v0 = 60;
    vis << std::fixed << t << " " << i << " 2 " << (seen ? 1 : 0) << " " << (seen ? fraction : 0)
        << " " << (seen ? 900 : 0) << " " << (seen ? u0 : -1) << " " << (seen ? v0 : -1) << " "
        << (seen ? u0 + 29 : -1) << " " << (seen ? v0 + 39 : -1) << " 0 0 2 0 0 0 1\n";
  }
  return dir / "sim";
}

TEST(AnnotationExport, WritesTheVisibleBoxesInBothFormatsAndLeavesOutPartlyVisibleRobots) {
  test::TempDir dir;
  const fs::path sim = fakeSimFolder(dir.path());
  AnnotationExportParams p;
  p.negative_frame_stride = 2;
  p.depth = true;
  const auto yolo = exportAnnotations({sim.string()}, (dir / "yolo").string(), p);
  p.format = AnnotationFormat::kOpencv;
  const auto ocv = exportAnnotations({sim.string()}, (dir / "ocv").string(), p);
  // Frames 0-2 with the robot, frame 3 left out, robot-free frames 4 and 6.
  EXPECT_EQ(yolo.photos, 5u);
  EXPECT_EQ(yolo.boxes, 3u);
  EXPECT_EQ(yolo.negatives, 2u);
  EXPECT_EQ(yolo.skipped_partial, 1u);
  EXPECT_EQ(ocv.photos, 5u);
  const auto a = readAnnotations(yolo.annotations), b = readAnnotations(ocv.annotations);
  ASSERT_EQ(a.size(), 5u);
  ASSERT_EQ(b.size(), 5u);
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(fs::path(a[i].image).filename(), fs::path(b[i].image).filename());
    EXPECT_EQ(a[i].boxes, b[i].boxes) << i;
  }
  ASSERT_EQ(a[1].boxes.size(), 1u);
  EXPECT_EQ(a[1].boxes[0], (std::array<int, 4>{60, 60, 89, 99}));  // visibility's box, exactly
  EXPECT_EQ(a[1].labels, std::vector<int>{1});                     // robot 2 -> class 1
  EXPECT_EQ(b[1].labels, std::vector<int>{-1});
  EXPECT_TRUE(a[3].boxes.empty());
  EXPECT_TRUE(fs::exists(dir / "yolo" / "camera.yaml"));
  const cv::Mat depth = cv::imread(fs::path(a[0].image).replace_extension(".depth.png").string(),
                                   cv::IMREAD_ANYDEPTH);
  ASSERT_FALSE(depth.empty());
  EXPECT_EQ(depth.at<std::uint16_t>(10, 10), 2000);  // 2 m: TUM 10000 -> 2000 mm
  // An existing folder is refused; nothing half-written is left by a failed export.
  EXPECT_THROW(exportAnnotations({sim.string()}, (dir / "yolo").string(), p), ConfigError);
  EXPECT_THROW(exportAnnotations({(dir / "nothing").string()}, (dir / "x").string(), p), IoError);
  EXPECT_FALSE(fs::exists(dir / "x"));
}

TEST(AnnotatedScorer, MatchesEachBoxOnceIgnoresSmallBoxesAndCountsTheRest) {
  DetectionEvalOptions o;
  AnnotatedScorer scorer(o, 48);
  AnnotatedImage img;
  img.boxes = {{100, 100, 139, 159}, {300, 100, 309, 119}};  // 60 px high; 20 px high
  const auto crop = cropForBox(100, 100, 139, 159, o.box_margin, o.window_width, o.window_height);
  const auto small = cropForBox(300, 100, 309, 119, o.box_margin, o.window_width, o.window_height);
  DetectionResult r;
  const auto det = [](int x, int y, int w, int h) {
    Detection d;
    d.x = x, d.y = y, d.width = w, d.height = h;
    return d;
  };
  r.detections = {det(crop[0] + 3, crop[1], crop[2], crop[3]),  // the robot, slightly off
                  det(crop[0], crop[1], crop[2], crop[3]),      // the robot again, exactly
                  det(small[0], small[1], small[2], small[3]),  // the small one: ignored
                  det(500, 300, 40, 50)};                       // nothing there
  const auto out = scorer.add(img, r);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[0].kind, DetectionOutcome::kFalsePositive);  // the better match took the box
  EXPECT_EQ(out[1].kind, DetectionOutcome::kTruePositive);
  EXPECT_EQ(out[2].kind, DetectionOutcome::kIgnored);
  EXPECT_EQ(out[3].kind, DetectionOutcome::kFalsePositive);
  const AnnotatedScore& s = scorer.score();
  EXPECT_EQ(s.targets, 1u);
  EXPECT_EQ(s.tp, 1u);
  EXPECT_EQ(s.fp, 2u);
  EXPECT_DOUBLE_EQ(s.meanIou(), 1.0);
  EXPECT_DOUBLE_EQ(s.precision(), 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(s.recall(), 1.0);
}

}  // namespace
}  // namespace mapfuse::detection
