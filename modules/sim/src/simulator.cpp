#include "mapfuse/sim/simulator.hpp"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <exception>
#include <filesystem>
#include <mutex>
#include <optional>
#include <thread>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/core/progress.hpp"
#include "mapfuse/io/image_io.hpp"
#include "mapfuse/io/trajectory_io.hpp"
#include "mapfuse/sim/geometry.hpp"
#include "mapfuse/sim/motion.hpp"
#include "mapfuse/sim/renderer.hpp"
#include "mapfuse/sim/sensor_noise.hpp"
#include "mapfuse/sim/texture.hpp"
#include "mapfuse/sim/visibility.hpp"

namespace mapfuse::sim {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// One rendered frame waiting for noise and PNG encoding.
struct WriteJob {
  ColorImage color;
  DepthImage depth;
  std::uint64_t noise_seed;
  std::string color_path, depth_path;
};

/// Applies the sensor model and writes PNGs on worker threads while the next frames render.
/// Every job has its own noise seed, so the output does not depend on which worker takes it.
class FrameWriter {
 public:
  FrameWriter(const Scene& scene, int threads) : scene_(scene) {
    for (int i = 0; i < std::max(1, threads); ++i) threads_.emplace_back([this] { run(); });
  }
  ~FrameWriter() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      done_ = true;
    }
    ready_.notify_all();
    for (auto& t : threads_) t.join();
  }
  void push(WriteJob job) {
    std::unique_lock<std::mutex> lock(mutex_);
    space_.wait(lock,
                [&] { return queue_.size() < kMaxQueuedPerThread * threads_.size() || error_; });
    rethrow(lock);
    queue_.push_back(std::move(job));
    ready_.notify_one();
  }
  /// Waits until everything queued is written; rethrows the first error of the worker.
  void drain() {
    std::unique_lock<std::mutex> lock(mutex_);
    space_.wait(lock, [&] { return (queue_.empty() && busy_ == 0) || error_; });
    rethrow(lock);
  }

 private:
  static constexpr std::size_t kMaxQueuedPerThread = 4;
  void rethrow(std::unique_lock<std::mutex>&) {
    if (error_) std::rethrow_exception(error_);
  }
  void run() {
    for (;;) {
      WriteJob job;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        ready_.wait(lock, [&] { return done_ || !queue_.empty(); });
        if (queue_.empty()) return;
        job = std::move(queue_.front());
        queue_.pop_front();
        ++busy_;
      }
      std::exception_ptr error;
      try {
        NoiseRng rng(job.noise_seed);
        applyDepthNoise(job.depth, scene_.camera.intrinsics(), scene_.noise, rng);
        applyDepthRange(job.depth, scene_.camera.min_depth_m, scene_.camera.max_depth_m);
        applyColorNoise(job.color, scene_.noise, rng);
        io::writeColorImage(job.color, job.color_path);
        io::writeDepthPng(job.depth, job.depth_path, io::kTumDepthUnitsPerMetre);
      } catch (...) {
        error = std::current_exception();
      }
      std::lock_guard<std::mutex> lock(mutex_);
      --busy_;
      if (error && !error_) error_ = error;
      space_.notify_all();
    }
  }

  const Scene& scene_;
  std::mutex mutex_;
  std::condition_variable ready_, space_;
  std::deque<WriteJob> queue_;
  int busy_ = 0;
  bool done_ = false;
  std::exception_ptr error_;
  std::vector<std::thread> threads_;
};

/// Noise and PNG encoding cost about as much CPU as rendering: one worker per core beyond the
/// one that renders, at least one, and no more than the robots' frames in flight need.
int writerThreads() {
  const unsigned cores = std::thread::hardware_concurrency();
  return static_cast<int>(std::clamp(cores > 1 ? cores - 1 : 1u, 1u, 4u));
}

struct RobotOutput {
  fs::path dir;
  std::string rgb_txt, depth_txt, associations_txt;
  Trajectory groundtruth;
  std::vector<VisibilityRecord> visibility;
};

std::string listHeader(const char* what, const std::string& robot) {
  return "# " + std::string(what) + " images of " + robot +
         " (mapfuse simulator)\n# file: timestamp filename\n";
}

}  // namespace

std::string frameFileName(double timestamp_s) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6f.png", timestamp_s);
  return buf;
}

SimulationSummary simulate(const Scene& input, const SimulateOptions& opt) {
  if (opt.out_dir.empty()) throw ConfigError("simulate: no output folder given");
  if (opt.stride < 1 || opt.first_frame < 0 || opt.frames < 0)
    throw ConfigError("simulate: frames >= 0, first_frame >= 0 and stride >= 1 are required");
  const auto t_start = Clock::now();
  Scene scene = resolveLayout(input);
  if (opt.frames > 0) scene.frames = opt.frames;
  scene.frames = scene.frameCount();

  std::error_code ec;
  fs::create_directories(opt.out_dir, ec);
  if (ec) throw IoError("cannot create output folder '" + opt.out_dir + "': " + ec.message());
  std::vector<RobotOutput> outputs(scene.robots.size());
  for (std::size_t i = 0; i < scene.robots.size(); ++i) {
    auto& o = outputs[i];
    o.dir = fs::path(opt.out_dir) / scene.robots[i].params.name;
    for (const char* sub : {"rgb", "depth"}) {
      fs::create_directories(o.dir / sub, ec);
      if (ec)
        throw IoError("cannot create folder '" + (o.dir / sub).string() + "': " + ec.message());
    }
    o.rgb_txt = listHeader("colour", scene.robots[i].params.name);
    o.depth_txt = listHeader("depth", scene.robots[i].params.name);
    o.associations_txt = "# t_rgb rgb_file t_depth depth_file\n";
  }

  {
    YAML::Emitter yaml;
    yaml << sceneToYaml(scene);
    writeFileAtomically(
        (fs::path(opt.out_dir) / "scene.yaml").string(),
        "# resolved scene written by mapfuse simulate\n" + std::string(yaml.c_str()) + "\n");
  }
  writeMeshPly(buildStaticScene(scene), (fs::path(opt.out_dir) / "scene_mesh.ply").string());
  if (opt.top_view) writeTopView(scene, (fs::path(opt.out_dir) / "top_view.png").string());

  SceneRenderer renderer(scene, opt.min_visible_px);
  const SceneMotion motion(scene);
  std::vector<int> frames;
  for (int f = opt.first_frame; f < scene.frames; f += opt.stride) frames.push_back(f);

  SimulationSummary summary;
  summary.robots = static_cast<int>(scene.robots.size());
  summary.frames_per_robot = static_cast<int>(frames.size());
  Progress progress("simulate", frames.size() * scene.robots.size(),
                    opt.progress && Progress::stderrIsTerminal());
  {
    FrameWriter writer(scene, writerThreads());
    for (int f : frames) {
      const double t = motion.frameTime(f);
      const auto bases = motion.basesAt(t);
      for (std::size_t i = 0; i < scene.robots.size(); ++i) {
        auto& o = outputs[i];
        const Eigen::Isometry3d T_world_camera = motion.cameraAt(i, t);
        const auto t_render = Clock::now();
        RenderedView view = renderer.render(static_cast<int>(i), T_world_camera, bases);
        summary.render_s += secondsSince(t_render);

        const std::string name = frameFileName(t);
        char stamp[32];
        std::snprintf(stamp, sizeof stamp, "%.6f", t);
        o.rgb_txt += std::string(stamp) + " rgb/" + name + "\n";
        o.depth_txt += std::string(stamp) + " depth/" + name + "\n";
        o.associations_txt +=
            std::string(stamp) + " rgb/" + name + " " + stamp + " depth/" + name + "\n";
        o.groundtruth.push_back({t, T_world_camera});
        for (const auto& r : view.robots) {
          VisibilityRecord rec;
          rec.timestamp_s = t;
          rec.frame = f;
          rec.robot_id = scene.robots[static_cast<std::size_t>(r.robot_index)].params.id;
          rec.in_view = r.in_view;
          rec.visible_fraction = r.visible_fraction;
          rec.visible_px = r.visible_px;
          rec.u_min = r.u_min, rec.v_min = r.v_min, rec.u_max = r.u_max, rec.v_max = r.v_max;
          rec.T_camera_base = r.T_camera_base;
          o.visibility.push_back(rec);
        }
        writer.push({std::move(view.color), std::move(view.depth),
                     mixSeed(scene.seed, 0xd15ea5e + i, static_cast<std::uint64_t>(f)),
                     (o.dir / "rgb" / name).string(), (o.dir / "depth" / name).string()});
        progress.tick();
      }
    }
    writer.drain();
  }
  progress.finish();

  for (std::size_t i = 0; i < outputs.size(); ++i) {
    const auto& o = outputs[i];
    writeFileAtomically((o.dir / "rgb.txt").string(), o.rgb_txt);
    writeFileAtomically((o.dir / "depth.txt").string(), o.depth_txt);
    writeFileAtomically((o.dir / "associations.txt").string(), o.associations_txt);
    io::writeTumTrajectory(o.groundtruth, (o.dir / "groundtruth.txt").string(),
                           "ground truth of " + scene.robots[i].params.name +
                               " (mapfuse simulator)\ntimestamp tx ty tz qx qy qz qw");
    writeFileAtomically((o.dir / "visibility.txt").string(), formatVisibility(o.visibility));
  }
  summary.total_s = secondsSince(t_start);
  logger().info("simulate: {} robots x {} frames in {:.1f} s ({:.1f} rendered frames/s)",
                summary.robots, summary.frames_per_robot, summary.total_s,
                summary.renderedFramesPerSecond());
  return summary;
}

}  // namespace mapfuse::sim
