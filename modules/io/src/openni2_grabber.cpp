#include "mapfuse/io/openni2.hpp"

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "mapfuse/core/error.hpp"

#ifdef MAPFUSE_HAVE_OPENNI2
#include <OpenNI.h>

#include <cmath>
#include <cstring>
#endif

namespace mapfuse::io {

namespace fs = std::filesystem;

std::string OpenNI2Params::validate() const {
  if (timeout_ms < 1) return "timeout_ms must be >= 1";
  if (max_frames < -1 || max_frames == 0) return "max_frames must be -1 or >= 1";
  return "";
}

namespace {

/// A recording is named by its .oni extension (or is an existing file); anything else is a
/// device URI ("1d27/0601@1/4" for a PS1080 carries slashes, so slashes prove nothing).
bool looksLikeFile(const std::string& uri) {
  std::string ext = fs::path(uri).extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  std::error_code ec;
  return ext == ".oni" || fs::is_regular_file(uri, ec);
}

}  // namespace

#ifdef MAPFUSE_HAVE_OPENNI2

bool openni2Available() {
  return true;
}

struct OpenNI2Grabber::Impl {
  openni::Device device;
  openni::VideoStream depth, color;
  bool has_color = false;
  bool is_file = false;
  int file_frames = -1;
  std::int64_t yielded = 0;
  Intrinsics intrinsics;
  std::string name;
  float depth_to_m = 0.001f;

  ~Impl() {
    if (color.isValid()) color.stop(), color.destroy();
    if (depth.isValid()) depth.stop(), depth.destroy();
    if (device.isValid()) device.close();
  }
};

namespace {
/// OpenNI2's last error text, without its tabs and newlines.
std::string lastError() {
  const char* e = openni::OpenNI::getExtendedError();
  std::string s = e ? e : "";
  for (auto& c : s)
    if (c == '\t' || c == '\n' || c == '\r') c = ' ';
  const auto first = s.find_first_not_of(' ');
  if (first == std::string::npos) return "no details from OpenNI2";
  return s.substr(first, s.find_last_not_of(' ') - first + 1);
}
}  // namespace

OpenNI2Grabber::OpenNI2Grabber(Params params)
    : p_(std::move(params)), impl_(std::make_unique<Impl>()) {
  const bool file = !p_.uri.empty() && looksLikeFile(p_.uri);
  if (file && !fs::is_regular_file(p_.uri))
    throw IoError("OpenNI2 recording '" + p_.uri + "' does not exist");
  // OpenNI2 keeps its own process-wide driver state; initialize() is reference counted and
  // safe to call from every grabber. We never call shutdown() so other grabbers keep working.
  if (openni::OpenNI::initialize() != openni::STATUS_OK)
    throw UnavailableError("OpenNI2 could not be initialised: " + lastError());
  if (impl_->device.open(p_.uri.empty() ? openni::ANY_DEVICE : p_.uri.c_str()) !=
      openni::STATUS_OK) {
    if (file)
      throw IoError("OpenNI2 cannot open recording '" + p_.uri +
                    "' (not an .oni file?): " + lastError());
    throw UnavailableError((p_.uri.empty() ? std::string("no OpenNI2 device found")
                                           : "OpenNI2 device '" + p_.uri + "' cannot be opened") +
                           ": " + lastError());
  }
  impl_->is_file = impl_->device.isFile();
  impl_->name = p_.uri.empty() ? std::string(impl_->device.getDeviceInfo().getUri()) : p_.uri;
  if (impl_->depth.create(impl_->device, openni::SENSOR_DEPTH) != openni::STATUS_OK)
    throw UnavailableError("OpenNI2 source '" + impl_->name +
                           "' has no depth stream: " + lastError());
  if (p_.load_color && impl_->device.hasSensor(openni::SENSOR_COLOR))
    impl_->has_color =
        impl_->color.create(impl_->device, openni::SENSOR_COLOR) == openni::STATUS_OK;
  if (p_.registration && impl_->has_color && !impl_->is_file &&
      impl_->device.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR))
    impl_->device.setImageRegistrationMode(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR);
  if (impl_->has_color && !impl_->is_file) impl_->device.setDepthColorSyncEnabled(true);
  if (auto* playback = impl_->device.getPlaybackControl(); impl_->is_file && playback) {
    playback->setRepeatEnabled(false);
    playback->setSpeed(-1.0f);  // frames on demand, as fast as we read them
    impl_->file_frames = playback->getNumberOfFrames(impl_->depth);
  }
  if (impl_->depth.start() != openni::STATUS_OK)
    throw UnavailableError("OpenNI2 depth stream of '" + impl_->name +
                           "' does not start: " + lastError());
  if (impl_->has_color && impl_->color.start() != openni::STATUS_OK) impl_->has_color = false;

  const openni::VideoMode mode = impl_->depth.getVideoMode();
  impl_->depth_to_m = mode.getPixelFormat() == openni::PIXEL_FORMAT_DEPTH_100_UM ? 0.0001f : 0.001f;
  Intrinsics& k = impl_->intrinsics;
  k.width = mode.getResolutionX();
  k.height = mode.getResolutionY();
  const double hfov = impl_->depth.getHorizontalFieldOfView();
  const double vfov = impl_->depth.getVerticalFieldOfView();
  if (hfov > 0 && vfov > 0) {
    k.fx = k.width / (2.0 * std::tan(hfov / 2.0));
    k.fy = k.height / (2.0 * std::tan(vfov / 2.0));
  }
  k.cx = (k.width - 1) / 2.0;
  k.cy = (k.height - 1) / 2.0;
}

OpenNI2Grabber::~OpenNI2Grabber() = default;

GrabResult OpenNI2Grabber::doGrab() {
  GrabResult r;
  Impl& s = *impl_;
  if (p_.max_frames > 0 && s.yielded >= p_.max_frames) return r;
  if (s.is_file && s.file_frames >= 0 && s.yielded >= s.file_frames) return r;
  openni::VideoStream* streams[] = {&s.depth};
  int ready = -1;
  if (openni::OpenNI::waitForAnyStream(streams, 1, &ready, p_.timeout_ms) != openni::STATUS_OK) {
    if (s.is_file) return r;  // end of the recording
    r.status = GrabResult::Status::kSkipped;
    r.reason = "no depth frame within " + std::to_string(p_.timeout_ms) + " ms";
    return r;
  }
  openni::VideoFrameRef df;
  if (s.depth.readFrame(&df) != openni::STATUS_OK || !df.isValid()) {
    r.status = GrabResult::Status::kSkipped;
    r.reason = "depth frame could not be read: " + lastError();
    return r;
  }
  Frame& f = r.frame;
  f.intrinsics = s.intrinsics;
  f.intrinsics.width = df.getWidth();
  f.intrinsics.height = df.getHeight();
  f.sequence = df.getFrameIndex();
  f.timestamp_s = static_cast<double>(df.getTimestamp()) * 1e-6;
  f.source = s.name;
  {
    ScopedTimer t(mutableTimes()["depth_decode"]);
    f.depth = DepthImage(df.getWidth(), df.getHeight());
    const auto* base = static_cast<const std::uint8_t*>(df.getData());
    for (int v = 0; v < df.getHeight(); ++v) {
      const auto* src = reinterpret_cast<const std::uint16_t*>(base + v * df.getStrideInBytes());
      float* dst = f.depth.row(v);
      for (int u = 0; u < df.getWidth(); ++u)
        dst[u] = src[u] == 0 ? 0.0f : static_cast<float>(src[u]) * s.depth_to_m;
    }
  }
  if (s.has_color) {
    openni::VideoFrameRef cf;
    if (s.color.readFrame(&cf) == openni::STATUS_OK && cf.isValid() &&
        cf.getVideoMode().getPixelFormat() == openni::PIXEL_FORMAT_RGB888) {
      ScopedTimer t(mutableTimes()["color_decode"]);
      f.color = ColorImage(cf.getWidth(), cf.getHeight());
      const auto* base = static_cast<const std::uint8_t*>(cf.getData());
      for (int v = 0; v < cf.getHeight(); ++v)
        std::memcpy(f.color.row(v), base + v * cf.getStrideInBytes(),
                    static_cast<std::size_t>(cf.getWidth()) * 3);
    }
  }
  ++s.yielded;
  r.status = GrabResult::Status::kOk;
  return r;
}

std::optional<std::size_t> OpenNI2Grabber::doSize() const {
  if (!impl_->is_file || impl_->file_frames < 0) return std::nullopt;
  std::size_t n = static_cast<std::size_t>(impl_->file_frames);
  if (p_.max_frames > 0) n = std::min(n, static_cast<std::size_t>(p_.max_frames));
  return n;
}

std::string OpenNI2Grabber::doDescribe() const {
  return std::string(impl_->is_file ? "OpenNI2 recording " : "OpenNI2 device ") + impl_->name +
         " (" + std::to_string(impl_->intrinsics.width) + "x" +
         std::to_string(impl_->intrinsics.height) +
         (impl_->has_color ? ", colour" : ", depth only") + ")";
}

bool OpenNI2Grabber::doIsLive() const {
  return !impl_->is_file;
}

#else  // no OpenNI2 in this build

bool openni2Available() {
  return false;
}

struct OpenNI2Grabber::Impl {};

OpenNI2Grabber::OpenNI2Grabber(Params params) : p_(std::move(params)) {
  const bool file = !p_.uri.empty() && looksLikeFile(p_.uri);
  if (file && !fs::is_regular_file(p_.uri))
    throw IoError("OpenNI2 recording '" + p_.uri + "' does not exist");
  throw UnavailableError(
      "grabber 'openni2' needs OpenNI2, which this build of mapfuse lacks "
      "(install libopenni2-dev and rebuild)");
}
OpenNI2Grabber::~OpenNI2Grabber() = default;
GrabResult OpenNI2Grabber::doGrab() {
  return {};
}
std::optional<std::size_t> OpenNI2Grabber::doSize() const {
  return std::nullopt;
}
std::string OpenNI2Grabber::doDescribe() const {
  return "OpenNI2 (unavailable)";
}
bool OpenNI2Grabber::doIsLive() const {
  return true;
}

#endif

}  // namespace mapfuse::io
