// The trainer's cascade must load in the stock cv::CascadeClassifier and decide as our own
// evaluation does.
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

#include "mapfuse/core/error.hpp"
#include "mapfuse/detection/cascade_trainer.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::detection {
namespace {

constexpr int kW = 18, kH = 24;

/// Textured clutter: random rectangles and noise.
cv::Mat clutter(int w, int h, std::mt19937& rng) {
  cv::Mat img(h, w, CV_8UC1);
  cv::randu(img, 60, 200);
  std::uniform_int_distribution<int> X(0, w - 1), Y(0, h - 1), G(0, 255), S(3, 40);
  for (int i = 0; i < w * h / 300; ++i) {
    // One draw per statement (or a braced list): the arguments of one call are evaluated in an
    // order the compiler chooses, which gave GCC and Clang different clutter.
    const int grey = G(rng);
    const cv::Rect box{X(rng), Y(rng), S(rng), S(rng)};
    cv::rectangle(img, box, cv::Scalar(grey), cv::FILLED);
  }
  cv::GaussianBlur(img, img, cv::Size(3, 3), 0.8);
  return img;
}

/// The "robot": a dark rounded body with a bright band, drawn into a box of the image.
void drawTarget(cv::Mat& img, const cv::Rect& box) {
  const cv::Point c(box.x + box.width / 2, box.y + box.height / 2);
  cv::ellipse(img, c, cv::Size(box.width * 4 / 10, box.height * 45 / 100), 0, 0, 360,
              cv::Scalar(25), cv::FILLED);
  cv::rectangle(img,
                cv::Rect(box.x + box.width / 4, box.y + box.height * 2 / 5, box.width / 2,
                         std::max(1, box.height / 8)),
                cv::Scalar(235), cv::FILLED);
}

GrayImage toGray(const cv::Mat& m) {
  GrayImage g(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y)
    std::copy(m.ptr<std::uint8_t>(y), m.ptr<std::uint8_t>(y) + m.cols, g.row(y));
  return g;
}

CascadeTrainingSet syntheticSet(std::mt19937& rng) {
  CascadeTrainingSet set;
  for (int i = 0; i < 300; ++i) {
    cv::Mat p = clutter(kW, kH, rng);
    drawTarget(p, cv::Rect(0, 0, kW, kH));
    cv::Mat noise(kH, kW, CV_8UC1);
    cv::randn(noise, 0, 6);
    cv::add(p, noise, p);
    set.positives.push_back(toGray(p));
  }
  for (int i = 0; i < 20; ++i) set.negatives.push_back({toGray(clutter(240, 180, rng)), {}});
  return set;
}

CascadeTrainerParams tinyParams() {
  CascadeTrainerParams p;
  p.stages = 5;
  p.features_per_stage = 400;
  p.feature_step_px = 2;
  p.max_weak_per_stage = 15;
  p.max_false_alarm = 0.3;
  return p;
}

TEST(CascadeTrainer, FeaturePoolHasTheFiveBasicShapes) {
  const auto pool = enumerateHaarFeatures(kW, kH, 1);
  EXPECT_GT(pool.size(), 20000u);
  for (const auto& f : pool) {
    // Zero-mean: the weighted areas cancel, so a flat window gives 0.
    double s = 0;
    for (int r = 0; r < f.count; ++r)
      s += f.rects[static_cast<std::size_t>(r)].weight *
           f.rects[static_cast<std::size_t>(r)].width * f.rects[static_cast<std::size_t>(r)].height;
    ASSERT_NEAR(s, 0.0, 1e-6);
  }
}

TEST(CascadeTrainer, RejectsWrongSizedPositives) {
  CascadeTrainingSet set;
  set.positives.push_back(GrayImage(10, 10, 128));
  set.negatives.push_back({GrayImage(64, 64, 100), {}});
  EXPECT_THROW(trainCascade(set, tinyParams()), InputError);
  CascadeTrainerParams bad = tinyParams();
  bad.min_hit_rate = 1.5;
  EXPECT_FALSE(bad.validate().empty());
}

TEST(CascadeTrainer, StockCascadeClassifierLoadsAndDetects) {
  std::mt19937 rng(3);
  const CascadeTrainingSet set = syntheticSet(rng);
  const CascadeModel model = trainCascade(set, tinyParams());
  ASSERT_GE(model.stages.size(), 2u);
  test::TempDir dir;
  const std::string xml = (dir.path() / "tiny.xml").string();
  writeCascadeXml(model, xml, tinyParams());

  cv::CascadeClassifier cc;
  ASSERT_TRUE(cc.load(xml));
  EXPECT_EQ(cc.getOriginalWindowSize(), cv::Size(kW, kH));

  // Our evaluation and OpenCV's agree window by window (OpenCV run on a window-sized image).
  int agree = 0, total = 0, accepted_pos = 0;
  std::mt19937 rng2(11);
  for (int i = 0; i < 120; ++i) {
    const bool pos = i % 2 == 0;
    cv::Mat p = clutter(kW, kH, rng2);
    if (pos) drawTarget(p, cv::Rect(0, 0, kW, kH));
    std::vector<cv::Rect> found;
    cc.detectMultiScale(p, found, 1.5, 0, 0, cv::Size(kW, kH), cv::Size(kW, kH));
    const bool ours = evaluateCascade(model, toGray(p)) == static_cast<int>(model.stages.size());
    agree += ours == !found.empty();
    accepted_pos += pos && ours;
    ++total;
  }
  EXPECT_GE(agree, total - 1);
  EXPECT_GE(accepted_pos, 50);  // of 60 targets

  // A scene with targets at 1x and 2x the window size, on the scan grid of the pyramid levels
  // (OpenCV steps windows by 2 px below a scale of 2): both found, little else.
  cv::Mat scene = clutter(320, 240, rng2);
  const cv::Rect at1(200, 100, kW, kH), at2(48, 64, 2 * kW, 2 * kH);
  // Paste a target patch that the cascade accepts, at 1x and 2x. Accepted by both our evaluation
  // and OpenCV's on the patch alone: the two may disagree on one window in 60 (above), and a
  // borderline patch made this test depend on the compiler's floating-point contraction.
  cv::Mat patch;
  for (int tries = 0; tries < 50; ++tries) {
    patch = clutter(kW, kH, rng2);
    drawTarget(patch, cv::Rect(0, 0, kW, kH));
    std::vector<cv::Rect> alone;
    cc.detectMultiScale(patch, alone, 1.1, 0, 0, cv::Size(kW, kH), cv::Size(kW, kH));
    if (evaluateCascade(model, toGray(patch)) == static_cast<int>(model.stages.size()) &&
        !alone.empty())
      break;
  }
  patch.copyTo(scene(at1));
  cv::resize(patch, scene(at2), at2.size(), 0, 0, cv::INTER_NEAREST);
  std::vector<cv::Rect> found;
  cc.detectMultiScale(scene, found, 2.0, 0, 0, cv::Size(kW, kH));
  auto near = [&](const cv::Rect& truth) {
    for (const auto& r : found) {
      const double inter = (r & truth).area();
      if (inter / static_cast<double>((r | truth).area()) > 0.6) return true;
    }
    return false;
  };
  EXPECT_TRUE(near(at1));
  EXPECT_TRUE(near(at2));
  EXPECT_LE(found.size(), 12u) << "raw windows in clutter";
}

}  // namespace
}  // namespace mapfuse::detection
