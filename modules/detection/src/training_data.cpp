#include "mapfuse/detection/training_data.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "mapfuse/core/error.hpp"

namespace mapfuse::detection {
namespace fs = std::filesystem;

namespace {
long long microseconds(double t) {
  return std::llround(t * 1e6);
}

GrayImage fromMat(const cv::Mat& m) {
  GrayImage g(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y)
    std::copy(m.ptr<std::uint8_t>(y), m.ptr<std::uint8_t>(y) + m.cols, g.row(y));
  return g;
}
cv::Mat view(const GrayImage& g) {
  return cv::Mat(g.height(), g.width(), CV_8UC1, const_cast<std::uint8_t*>(g.data()));
}
}  // namespace

std::vector<VisibilityRecord> readVisibility(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open visibility file");
  std::vector<VisibilityRecord> out;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    VisibilityRecord r;
    int in_view = 0;
    double t[3], q[4];
    if (!(s >> r.timestamp_s >> r.frame >> r.robot_id >> in_view >> r.visible_fraction >>
          r.visible_px >> r.u_min >> r.v_min >> r.u_max >> r.v_max >> t[0] >> t[1] >> t[2] >>
          q[0] >> q[1] >> q[2] >> q[3]))
      throw IoError(path + ":" + std::to_string(n) +
                    ": expected 17 fields (timestamp frame robot_id in_view visible_fraction "
                    "visible_px u_min v_min u_max v_max tx ty tz qx qy qz qw)");
    r.in_view = in_view != 0;
    const Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
    if (std::abs(quat.norm() - 1.0) > 1e-3)
      throw IoError(path + ":" + std::to_string(n) + ": quaternion is not unit length");
    r.T_camera_base = Eigen::Isometry3d::Identity();
    r.T_camera_base.linear() = quat.normalized().toRotationMatrix();
    r.T_camera_base.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
    out.push_back(r);
  }
  return out;
}

std::vector<SimFrameFiles> listSimFrames(const std::string& robot_dir) {
  const fs::path dir(robot_dir);
  std::vector<SimFrameFiles> out;
  const fs::path assoc = dir / "associations.txt";
  std::ifstream in(assoc);
  if (!in) throw IoError(assoc.string() + ": cannot open (not a simulated robot folder?)");
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    SimFrameFiles f;
    double td = 0;
    if (!(s >> f.timestamp_s >> f.rgb >> td >> f.depth))
      throw IoError(assoc.string() + ":" + std::to_string(n) +
                    ": expected 't_rgb rgb t_depth depth'");
    f.rgb = (dir / f.rgb).string();
    f.depth = (dir / f.depth).string();
    f.frame = static_cast<int>(out.size());
    out.push_back(f);
  }
  return out;
}

std::vector<std::string> findRobotFolders(const std::string& dir) {
  if (fs::exists(fs::path(dir) / "visibility.txt")) return {dir};
  std::vector<std::string> out;
  if (!fs::is_directory(dir)) throw IoError(dir + ": not a folder");
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_directory() && fs::exists(e.path() / "visibility.txt"))
      out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  if (out.empty()) throw IoError(dir + ": no robot folder with visibility.txt in it");
  return out;
}

std::array<int, 4> cropForBox(int u_min, int v_min, int u_max, int v_max, double margin, int ww,
                              int wh) {
  const double bw = u_max - u_min + 1, bh = v_max - v_min + 1;
  const double cx = u_min + bw / 2, cy = v_min + bh / 2;
  double h = bh * (1 + 2 * margin);
  double w = h * ww / wh;
  if (w < bw * (1 + 2 * margin)) {  // wider than the window's aspect: grow the height instead
    w = bw * (1 + 2 * margin);
    h = w * wh / ww;
  }
  return {static_cast<int>(std::lround(cx - w / 2)), static_cast<int>(std::lround(cy - h / 2)),
          static_cast<int>(std::lround(w)), static_cast<int>(std::lround(h))};
}

GrayImage toGrey(const ColorImage& c) {
  GrayImage g(c.width(), c.height());
  const cv::Mat rgb(c.height(), c.width(), CV_8UC3, const_cast<std::uint8_t*>(c.data()));
  cv::Mat out(g.height(), g.width(), CV_8UC1, g.data());
  cv::cvtColor(rgb, out, cv::COLOR_RGB2GRAY);
  return g;
}

GrayImage readGrey(const std::string& path) {
  cv::Mat m = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (m.empty()) throw IoError(path + ": cannot read image");
  return fromMat(m);
}

namespace {
/// A crop of `img` (replicating the border where the box leaves the image), resized.
cv::Mat cropResized(const cv::Mat& img, cv::Rect2d r, cv::Size size) {
  const int pad = static_cast<int>(std::max(r.width, r.height)) + 2;
  cv::Mat padded;
  cv::copyMakeBorder(img, padded, pad, pad, pad, pad, cv::BORDER_REPLICATE);
  cv::Rect ri(static_cast<int>(std::lround(r.x)) + pad, static_cast<int>(std::lround(r.y)) + pad,
              std::max(1, static_cast<int>(std::lround(r.width))),
              std::max(1, static_cast<int>(std::lround(r.height))));
  ri &= cv::Rect(0, 0, padded.cols, padded.rows);
  cv::Mat out;
  cv::resize(padded(ri), out, size, 0, 0, cv::INTER_AREA);
  return out;
}
/// One positive box (inclusive u_min, v_min, u_max, v_max): its crop for the histogram template
/// and the window-sized positive with `augmentations` jittered copies.
void addPositive(const cv::Mat& img, const std::array<int, 4>& box, int robot_id,
                 const TrainingDataParams& p, std::mt19937_64& rng, TrainingData& data) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const cv::Size win(p.window_width, p.window_height);
  const auto c =
      cropForBox(box[0], box[1], box[2], box[3], p.box_margin, p.window_width, p.window_height);
  const cv::Rect2d base(c[0], c[1], c[2], c[3]);
  data.crops.push_back(fromMat(cropResized(img, base, cv::Size(c[2], c[3]))));
  data.crop_robot_ids.push_back(robot_id);
  ++data.positive_boxes;
  for (int a = 0; a <= p.augmentations; ++a) {
    cv::Rect2d q = base;
    if (a > 0) {
      const double s = 1.0 + p.max_scale * U(rng);
      q.x += q.width * (1 - s) / 2 + p.max_shift * q.width * U(rng);
      q.y += q.height * (1 - s) / 2 + p.max_shift * q.height * U(rng);
      q.width *= s;
      q.height *= s;
    }
    cv::Mat w = cropResized(img, q, win);
    if (a > 0) {
      if (a % 2 == 1) cv::flip(w, w, 1);
      // Drawn one per statement: as two arguments of one call their order was up to the
      // compiler (GCC drew the offset first, Clang the gain), and so was the training set.
      const double offset = 20.0 * U(rng);
      const double gain = 1.0 + p.max_brightness * U(rng);
      w.convertTo(w, CV_8U, gain, offset);
    }
    data.set.positives.push_back(fromMat(w));
  }
}
}  // namespace

void addSimulatedSequences(const std::vector<std::string>& sim_dirs, const TrainingDataParams& p,
                           TrainingData& data) {
  std::mt19937_64 rng(p.seed);
  for (const auto& sim_dir : sim_dirs)
    for (const auto& robot_dir : findRobotFolders(sim_dir)) {
      std::map<long long, std::vector<VisibilityRecord>> vis;
      for (const auto& r : readVisibility((fs::path(robot_dir) / "visibility.txt").string()))
        vis[microseconds(r.timestamp_s)].push_back(r);
      int free_count = 0, negatives_here = 0;
      for (const auto& f : listSimFrames(robot_dir)) {
        const auto it = vis.find(microseconds(f.timestamp_s));
        std::vector<VisibilityRecord> seen;
        if (it != vis.end())
          for (const auto& r : it->second)
            if (r.visible_px > 0 && r.u_min >= 0) seen.push_back(r);
        std::vector<VisibilityRecord> good;
        for (const auto& r : seen)
          if (r.in_view && r.visible_fraction >= p.min_visible_fraction &&
              r.v_max - r.v_min + 1 >= p.min_box_height_px)
            good.push_back(r);
        const bool want_negative =
            seen.empty() ? (free_count++ % p.negative_frame_stride == 0) : !good.empty();
        if (good.empty() && !want_negative) continue;
        ++data.sim_frames;
        const GrayImage grey = readGrey(f.rgb);
        const cv::Mat img = view(grey);
        for (const auto& r : good)
          addPositive(img, {r.u_min, r.v_min, r.u_max, r.v_max}, r.robot_id, p, rng, data);
        if (negatives_here < p.max_negative_images) {
          NegativeImage neg{grey, {}};
          for (const auto& r : seen) {
            // Forbid the whole robot, grown generously: part-visible robots are not background.
            const int w = r.u_max - r.u_min + 1, h = r.v_max - r.v_min + 1;
            neg.forbidden.push_back({r.u_min - w / 2, r.v_min - h / 2, 2 * w, 2 * h});
          }
          data.set.negatives.push_back(std::move(neg));
          ++data.negative_images;
          ++negatives_here;
        }
      }
    }
}

void addNegativeImages(const std::string& dir, int stride, int first, int last,
                       TrainingData& data) {
  if (!fs::is_directory(dir)) throw IoError(dir + ": not a folder");
  std::vector<std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string ext = e.path().extension().string();
    const std::string name = e.path().filename().string();
    if (name.find(".depth.") != std::string::npos || e.path().parent_path().filename() == "depth")
      continue;
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg") files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) throw IoError(dir + ": no .png/.jpg images");
  const int end = last < 0 ? static_cast<int>(files.size()) - 1
                           : std::min(last, static_cast<int>(files.size()) - 1);
  for (int i = std::max(0, first); i <= end; i += std::max(1, stride)) {
    data.set.negatives.push_back({readGrey(files[static_cast<std::size_t>(i)]), {}});
    ++data.negative_images;
  }
}

namespace {

int parseInt(const std::string& field, const std::string& where) {
  try {
    std::size_t used = 0;
    const int v = std::stoi(field, &used);
    if (used == field.size()) return v;
  } catch (const std::exception&) {
  }
  throw IoError(where + ": '" + field + "' is not an integer");
}

double parseNumber(const std::string& field, const std::string& where) {
  try {
    std::size_t used = 0;
    const double v = std::stod(field, &used);
    if (used == field.size() && std::isfinite(v)) return v;
  } catch (const std::exception&) {
  }
  throw IoError(where + ": '" + field + "' is not a number");
}

}  // namespace

std::vector<AnnotatedImage> readOpencvAnnotations(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot read annotation file '" + path + "'");
  std::vector<AnnotatedImage> out;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    std::istringstream s(line);
    std::vector<std::string> f;
    for (std::string w; s >> w;) f.push_back(w);
    if (f.empty() || f[0][0] == '#') continue;
    const std::string where = path + ":" + std::to_string(n);
    if (f.size() < 2) throw IoError(where + ": expected 'image n x y w h ...'");
    const int count = parseInt(f[1], where);
    if (count < 0 || f.size() != 2 + 4 * static_cast<std::size_t>(count))
      throw IoError(where + ": " + f[1] + " boxes need " + std::to_string(2 + 4 * count) +
                    " fields, the line has " + std::to_string(f.size()));
    AnnotatedImage a;
    a.image = (fs::path(path).parent_path() / f[0]).string();
    for (int b = 0; b < count; ++b) {
      const int x = parseInt(f[2 + 4 * b], where), y = parseInt(f[3 + 4 * b], where);
      const int w = parseInt(f[4 + 4 * b], where), h = parseInt(f[5 + 4 * b], where);
      if (w <= 0 || h <= 0) throw IoError(where + ": box " + std::to_string(b + 1) + " is empty");
      a.boxes.push_back({x, y, x + w - 1, y + h - 1});
      a.labels.push_back(-1);
    }
    out.push_back(std::move(a));
  }
  return out;
}

std::vector<AnnotatedImage> readYoloFolder(const std::string& dir) {
  if (!fs::is_directory(dir)) throw IoError("YOLO folder '" + dir + "' does not exist");
  std::vector<std::string> images;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string ext = e.path().extension().string();
    if (e.is_regular_file() && (ext == ".png" || ext == ".jpg" || ext == ".jpeg"))
      images.push_back(e.path().string());
  }
  std::sort(images.begin(), images.end());
  std::vector<AnnotatedImage> out;
  for (const auto& image : images) {
    std::string txt = fs::path(image).replace_extension(".txt").string();
    if (!fs::exists(txt)) {
      // Ultralytics: the last "images" in the image's path becomes "labels", whether the folder
      // given is the data set (DIR/images/x.png) or its images folder itself (DIR = .../images).
      const fs::path whole = fs::absolute(image).lexically_normal();
      std::vector<fs::path> parts(whole.begin(), whole.end());
      for (auto it = parts.rbegin(); it != parts.rend(); ++it)
        if (*it == "images") {
          *it = "labels";
          break;
        }
      fs::path labels;
      for (const auto& part : parts) labels /= part;
      txt = labels.replace_extension(".txt").string();
    }
    if (!fs::exists(txt)) continue;  // not annotated: not a positive, not a known negative
    const cv::Mat m = cv::imread(image, cv::IMREAD_GRAYSCALE);
    if (m.empty()) throw IoError(image + ": cannot read image");
    AnnotatedImage a;
    a.image = image;
    std::ifstream in(txt);
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
      std::istringstream s(line);
      std::vector<std::string> f;
      for (std::string w; s >> w;) f.push_back(w);
      if (f.empty()) continue;
      const std::string where = txt + ":" + std::to_string(n);
      if (f.size() != 5) throw IoError(where + ": expected 'class cx cy w h' (normalised)");
      const int label = parseInt(f[0], where);
      if (label < 0) throw IoError(where + ": class " + f[0] + " is negative");
      const double cx = parseNumber(f[1], where), cy = parseNumber(f[2], where);
      const double w = parseNumber(f[3], where), h = parseNumber(f[4], where);
      if (cx < 0 || cx > 1 || cy < 0 || cy > 1 || w <= 0 || w > 1 || h <= 0 || h > 1)
        throw IoError(where + ": YOLO boxes are normalised to 0..1");
      const double u0 = (cx - w / 2) * m.cols, v0 = (cy - h / 2) * m.rows;
      a.boxes.push_back({static_cast<int>(std::lround(u0)), static_cast<int>(std::lround(v0)),
                         static_cast<int>(std::lround(u0 + w * m.cols)) - 1,
                         static_cast<int>(std::lround(v0 + h * m.rows)) - 1});
      a.labels.push_back(label);
    }
    out.push_back(std::move(a));
  }
  if (out.empty())
    throw IoError(
        "YOLO folder '" + dir +
        "' holds no image with a .txt beside it (or in the labels/ folder beside images/)");
  return out;
}

std::vector<AnnotatedImage> readAnnotations(const std::string& path) {
  return fs::is_directory(path) ? readYoloFolder(path) : readOpencvAnnotations(path);
}

void addAnnotatedImages(const std::vector<AnnotatedImage>& images, const TrainingDataParams& p,
                        TrainingData& data) {
  std::mt19937_64 rng(p.seed);
  for (const auto& a : images) {
    const GrayImage grey = readGrey(a.image);
    const cv::Mat img = view(grey);
    for (std::size_t i = 0; i < a.boxes.size(); ++i) {
      const auto& b = a.boxes[i];
      const int label = i < a.labels.size() ? a.labels[i] : -1;
      if (b[3] - b[1] + 1 >= p.min_box_height_px) addPositive(img, b, label, p, rng, data);
    }
    // The rest of an annotated photo is background; its robots are forbidden, grown 2x.
    NegativeImage neg{grey, {}};
    for (const auto& b : a.boxes) {
      const int w = b[2] - b[0] + 1, h = b[3] - b[1] + 1;
      neg.forbidden.push_back({b[0] - w / 2, b[1] - h / 2, 2 * w, 2 * h});
    }
    data.set.negatives.push_back(std::move(neg));
    ++data.negative_images;
  }
}

}  // namespace mapfuse::detection
