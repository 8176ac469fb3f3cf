#include "mapfuse/io/camera_model.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <yaml-cpp/yaml.h>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "mapfuse/core/error.hpp"

namespace mapfuse::io {
namespace {

std::string list(const std::vector<double>& v) {
  std::ostringstream s;
  for (std::size_t i = 0; i < v.size(); ++i) s << (i ? ", " : "") << v[i];
  return s.str();
}

cv::Mat cameraMatrix(const Intrinsics& k) {
  return (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
}

}  // namespace

bool CameraModel::distorted() const {
  if (model == DistortionModel::kNone) return false;
  for (double c : coefficients)
    if (c != 0) return true;
  return false;
}

std::string CameraModel::describe() const {
  if (!distorted()) return "pinhole";
  return std::string(model == DistortionModel::kRadTan ? "radtan" : "equidistant") + " k = (" +
         list(coefficients) + ")";
}

CameraModel cameraModelFromRos(const std::string& name, const std::vector<double>& d,
                               const double k[9], int width, int height, const std::string& where) {
  CameraModel m;
  m.pinhole = {k[0], k[4], k[2], k[5], width, height};
  if (auto e = m.pinhole.validate(); !e.empty()) throw IoError(where + ": camera matrix K: " + e);
  m.coefficients = d;
  if (name == "plumb_bob" || name == "radtan" || name == "rational_polynomial") {
    m.model = DistortionModel::kRadTan;
    if (d.size() != 4 && d.size() != 5 && d.size() != 8)
      throw IoError(where + ": distortion model '" + name + "' takes 4, 5 or 8 coefficients, got " +
                    std::to_string(d.size()));
  } else if (name == "equidistant" || name == "fisheye") {
    m.model = DistortionModel::kEquidistant;
    if (d.size() != 4)
      throw IoError(where + ": distortion model '" + name + "' takes 4 coefficients, got " +
                    std::to_string(d.size()));
  } else if (name.empty()) {
    for (double c : d)
      if (c != 0)
        throw IoError(where + ": distortion coefficients (" + list(d) +
                      ") without a distortion model");
  } else {
    throw IoError(where + ": distortion model '" + name +
                  "' is unknown (plumb_bob, rational_polynomial, equidistant)");
  }
  for (double c : d)
    if (!std::isfinite(c)) throw IoError(where + ": distortion coefficient is not finite");
  return m;
}

namespace {

CameraModel readRosYaml(const std::string& path) {
  YAML::Node y;
  try {
    y = YAML::LoadFile(path);
    const auto matrix = [&](const char* key) {
      const YAML::Node n = y[key];
      if (!n || !n["data"])
        throw IoError("camera file '" + path + "' has no " + key + " (with data: [...])");
      return n["data"].as<std::vector<double>>();
    };
    const auto k = matrix("camera_matrix");
    if (k.size() != 9)
      throw IoError("camera file '" + path + "': camera_matrix has " + std::to_string(k.size()) +
                    " values, expected 9");
    const std::vector<double> d =
        y["distortion_coefficients"] ? matrix("distortion_coefficients") : std::vector<double>{};
    const std::string model = y["distortion_model"] ? y["distortion_model"].as<std::string>() : "";
    if (!y["image_width"] || !y["image_height"])
      throw IoError("camera file '" + path + "' has no image_width / image_height");
    return cameraModelFromRos(model, d, k.data(), y["image_width"].as<int>(),
                              y["image_height"].as<int>(), "camera file '" + path + "'");
  } catch (const YAML::Exception& e) {
    throw IoError("cannot read camera file '" + path + "': " + e.what());
  }
}

CameraModel readOpen3dJson(const std::string& path) {
  std::ifstream in(path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
    const auto m = j.at("intrinsic_matrix").get<std::vector<double>>();
    if (m.size() != 9)
      throw IoError("camera file '" + path + "': intrinsic_matrix has " + std::to_string(m.size()) +
                    " values, expected 9");
    // Open3D stores the matrix column-major: fx 0 0, 0 fy 0, cx cy 1.
    const double k[9] = {m[0], m[3], m[6], m[1], m[4], m[7], m[2], m[5], m[8]};
    return cameraModelFromRos("", {}, k, j.at("width").get<int>(), j.at("height").get<int>(),
                              "camera file '" + path + "'");
  } catch (const nlohmann::json::exception& e) {
    throw IoError("cannot read camera file '" + path + "': " + e.what());
  }
}

}  // namespace

CameraModel readCameraModel(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw IoError("camera file '" + path + "' does not exist");
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext == ".yaml" || ext == ".yml") return readRosYaml(path);
  if (ext == ".json") return readOpen3dJson(path);
  throw IoError("camera file '" + path +
                "': expected a ROS camera-info .yaml or Open3D camera_intrinsic .json");
}

struct Undistorter::Maps {
  CameraModel model;
  cv::Mat map1, map2;  ///< fixed-point maps for bilinear colour
  cv::Mat nearest_x, nearest_y;
};

Undistorter::Undistorter(const CameraModel& model) : maps_(std::make_unique<Maps>()) {
  maps_->model = model;
  const cv::Mat K = cameraMatrix(model.pinhole);
  const cv::Size size(model.pinhole.width, model.pinhole.height);
  cv::Mat fx, fy;  // float maps: output pixel -> input (distorted) pixel
  if (model.model == DistortionModel::kEquidistant) {
    cv::fisheye::initUndistortRectifyMap(K, cv::Mat(model.coefficients), cv::Mat(), K, size,
                                         CV_32FC1, fx, fy);
  } else {
    cv::initUndistortRectifyMap(K, model.distorted() ? cv::Mat(model.coefficients) : cv::Mat(),
                                cv::Mat(), K, size, CV_32FC1, fx, fy);
  }
  cv::convertMaps(fx, fy, maps_->map1, maps_->map2, CV_16SC2);
  maps_->nearest_x = fx;
  maps_->nearest_y = fy;
}

Undistorter::~Undistorter() = default;
Undistorter::Undistorter(Undistorter&&) noexcept = default;
Undistorter& Undistorter::operator=(Undistorter&&) noexcept = default;

namespace {
template <class Img>
void checkSize(const Img& img, const Intrinsics& k, const std::string& source) {
  if (img.width() != k.width || img.height() != k.height)
    throw IoError(source + ": image is " + std::to_string(img.width()) + "x" +
                  std::to_string(img.height()) + ", the camera model's " + std::to_string(k.width) +
                  "x" + std::to_string(k.height));
}
}  // namespace

ColorImage Undistorter::color(const ColorImage& image, const std::string& source) const {
  checkSize(image, maps_->model.pinhole, source);
  const cv::Mat in(image.height(), image.width(), CV_8UC3, const_cast<std::uint8_t*>(image.data()));
  ColorImage out(image.width(), image.height());
  cv::Mat dst(out.height(), out.width(), CV_8UC3, out.data());
  cv::remap(in, dst, maps_->map1, maps_->map2, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  return out;
}

DepthImage Undistorter::depth(const DepthImage& image, const std::string& source) const {
  checkSize(image, maps_->model.pinhole, source);
  DepthImage out(image.width(), image.height());
  // Nearest by rounding the float map; outside the image: no measurement.
  for (int v = 0; v < out.height(); ++v) {
    const float* mx = maps_->nearest_x.ptr<float>(v);
    const float* my = maps_->nearest_y.ptr<float>(v);
    float* dst = out.row(v);
    for (int u = 0; u < out.width(); ++u) {
      const int x = static_cast<int>(std::lround(mx[u])), y = static_cast<int>(std::lround(my[u]));
      dst[u] = x >= 0 && y >= 0 && x < image.width() && y < image.height() ? image.at(x, y) : 0.0f;
    }
  }
  return out;
}

void distortPixel(const CameraModel& m, double u, double v, double* u_d, double* v_d) {
  const Intrinsics& k = m.pinhole;
  const double x = (u - k.cx) / k.fx, y = (v - k.cy) / k.fy;
  std::vector<cv::Point3d> p = {{x, y, 1.0}};
  std::vector<cv::Point2d> out;
  const cv::Mat K = cameraMatrix(k), zero = cv::Mat::zeros(3, 1, CV_64F);
  if (m.model == DistortionModel::kEquidistant)
    cv::fisheye::projectPoints(p, out, zero, zero, K, cv::Mat(m.coefficients));
  else
    cv::projectPoints(p, zero, zero, K, m.distorted() ? cv::Mat(m.coefficients) : cv::Mat(), out);
  *u_d = out[0].x;
  *v_d = out[0].y;
}

}  // namespace mapfuse::io
