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

#include <time.h>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/core/progress.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/io/image_io.hpp"
#include "mapfuse/io/trajectory_io.hpp"
#include "mapfuse/sim/geometry.hpp"
#include "mapfuse/sim/motion.hpp"
#include "mapfuse/sim/renderer.hpp"
#include "mapfuse/sim/sensor_noise.hpp"
#include "mapfuse/sim/texture.hpp"
#include "mapfuse/sim/visibility.hpp"
#include "png_writer.hpp"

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
  /// Images of an earlier job, once written, for the next frame to render into (fresh pages cost
  /// a page fault every 4 KiB); leaves them as they are when none is free.
  void recycle(ColorImage& color, DepthImage& depth) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (free_.empty()) return;
    color = std::move(free_.back().first);
    depth = std::move(free_.back().second);
    free_.pop_back();
  }
  void push(WriteJob job) {
    std::unique_lock<std::mutex> lock(mutex_);
    space_.wait(lock,
                [&] { return queue_.size() < kMaxQueuedPerThread * threads_.size() || error_; });
    rethrow(lock);
    queue_.push_back(std::move(job));
    ready_.notify_one();
  }
  /// CPU time per frame of the sensor model ("noise") and of the PNG encoding ("png"), in ms.
  StageTimes times() {
    std::lock_guard<std::mutex> lock(mutex_);
    return times_;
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
    NoiseScratch scratch;
    detail::PngWriter png;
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
      double noise_ms = 0, png_ms = 0;
      try {
        const double t0 = threadCpuMs();
        NoiseRng rng(job.noise_seed);
        applyDepthNoise(job.depth, scene_.camera.intrinsics(), scene_.noise, rng, scratch);
        applyDepthRange(job.depth, scene_.camera.min_depth_m, scene_.camera.max_depth_m);
        applyColorNoise(job.color, scene_.noise, rng, scratch);
        const double t1 = threadCpuMs();
        png.writeColor(job.color, job.color_path);
        png.writeDepth(job.depth, job.depth_path, io::kTumDepthUnitsPerMetre);
        noise_ms = t1 - t0;
        png_ms = threadCpuMs() - t1;
      } catch (...) {
        error = std::current_exception();
      }
      std::lock_guard<std::mutex> lock(mutex_);
      times_["noise"].add(noise_ms);
      times_["png"].add(png_ms);
      if (free_.size() < kMaxQueuedPerThread)
        free_.emplace_back(std::move(job.color), std::move(job.depth));
      --busy_;
      if (error && !error_) error_ = error;
      space_.notify_all();
    }
  }

  const Scene& scene_;
  std::mutex mutex_;
  StageTimes times_;
  std::condition_variable ready_, space_;
  std::deque<WriteJob> queue_;
  std::vector<std::pair<ColorImage, DepthImage>> free_;
  int busy_ = 0;
  bool done_ = false;
  std::exception_ptr error_;
  std::vector<std::thread> threads_;
};

/// The sensor model and the PNG encoding of a frame cost about 20 ms of CPU, and each file's
/// fsync (writeFileAtomically) waits about 10 ms more: two workers at least, so that one works
/// while the other waits, one per core beyond that, and no more than 4.
int writerThreads() {
  return static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 2u, 4u));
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

/// Each robot's folder (with rgb/ and depth/) and the headers of its lists.
std::vector<RobotOutput> createRobotFolders(const Scene& scene, const std::string& out_dir) {
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw IoError("cannot create output folder '" + out_dir + "': " + ec.message());
  std::vector<RobotOutput> outputs(scene.robots.size());
  for (std::size_t i = 0; i < scene.robots.size(); ++i) {
    auto& o = outputs[i];
    o.dir = fs::path(out_dir) / scene.robots[i].params.name;
    for (const char* sub : {"rgb", "depth"}) {
      fs::create_directories(o.dir / sub, ec);
      if (ec)
        throw IoError("cannot create folder '" + (o.dir / sub).string() + "': " + ec.message());
    }
    o.rgb_txt = listHeader("colour", scene.robots[i].params.name);
    o.depth_txt = listHeader("depth", scene.robots[i].params.name);
    o.associations_txt = "# t_rgb rgb_file t_depth depth_file\n";
  }
  return outputs;
}

/// The resolved scene.yaml, the static scene's mesh and (optionally) the top view.
void writeSceneFiles(const Scene& scene, const SimulateOptions& opt) {
  YAML::Emitter yaml;
  yaml << sceneToYaml(scene);
  writeFileAtomically(
      (fs::path(opt.out_dir) / "scene.yaml").string(),
      "# resolved scene written by mapfuse simulate\n" + std::string(yaml.c_str()) + "\n");
  writeMeshPly(buildStaticScene(scene), (fs::path(opt.out_dir) / "scene_mesh.ply").string());
  if (opt.top_view) writeTopView(scene, (fs::path(opt.out_dir) / "top_view.png").string());
}

/// One rendered frame of robot `o` at time t into its lists, ground truth and visibility.
void recordFrame(const Scene& scene, const RenderedView& view, int frame, double t,
                 const Eigen::Isometry3d& T_world_camera, const std::string& name, RobotOutput& o) {
  char stamp[32];
  std::snprintf(stamp, sizeof stamp, "%.6f", t);
  o.rgb_txt += std::string(stamp) + " rgb/" + name + "\n";
  o.depth_txt += std::string(stamp) + " depth/" + name + "\n";
  o.associations_txt += std::string(stamp) + " rgb/" + name + " " + stamp + " depth/" + name + "\n";
  o.groundtruth.push_back({t, T_world_camera});
  for (const auto& r : view.robots) {
    VisibilityRecord rec;
    rec.timestamp_s = t;
    rec.frame = frame;
    rec.robot_id = scene.robots[static_cast<std::size_t>(r.robot_index)].params.id;
    rec.in_view = r.in_view;
    rec.visible_fraction = r.visible_fraction;
    rec.visible_px = r.visible_px;
    rec.u_min = r.u_min, rec.v_min = r.v_min, rec.u_max = r.u_max, rec.v_max = r.v_max;
    rec.T_camera_base = r.T_camera_base;
    o.visibility.push_back(rec);
  }
}

/// Renders every robot at every frame; images are written by a FrameWriter's threads.
void renderFrames(const Scene& scene, const SimulateOptions& opt, const std::vector<int>& frames,
                  std::vector<RobotOutput>& outputs, SimulationSummary& summary) {
  SceneRenderer renderer(scene, opt.min_visible_px);
  const SceneMotion motion(scene);
  Progress progress("simulate", frames.size() * scene.robots.size(),
                    opt.progress && Progress::stderrIsTerminal());
  {
    FrameWriter writer(scene, writerThreads());
    RenderedView view;
    for (int f : frames) {
      const double t = motion.frameTime(f);
      const auto bases = motion.basesAt(t);
      for (std::size_t i = 0; i < scene.robots.size(); ++i) {
        auto& o = outputs[i];
        const Eigen::Isometry3d T_world_camera = motion.cameraAt(i, t);
        const auto t_render = Clock::now();
        writer.recycle(view.color, view.depth);
        renderer.render(static_cast<int>(i), T_world_camera, bases, view);
        summary.render_s += secondsSince(t_render);

        const std::string name = frameFileName(t);
        recordFrame(scene, view, f, t, T_world_camera, name, o);
        writer.push({std::move(view.color), std::move(view.depth),
                     mixSeed(scene.seed, 0xd15ea5e + i, static_cast<std::uint64_t>(f)),
                     (o.dir / "rgb" / name).string(), (o.dir / "depth" / name).string()});
        progress.tick();
      }
    }
    writer.drain();
    summary.stages = writer.times();
    for (const auto& [name, stats] : renderer.times().all()) summary.stages[name] = stats;
  }
  progress.finish();
}

/// rgb.txt, depth.txt, associations.txt, groundtruth.txt and visibility.txt of every robot.
void writeRobotLists(const Scene& scene, const std::vector<RobotOutput>& outputs) {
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

  std::vector<RobotOutput> outputs = createRobotFolders(scene, opt.out_dir);
  writeSceneFiles(scene, opt);
  std::vector<int> frames;
  for (int f = opt.first_frame; f < scene.frames; f += opt.stride) frames.push_back(f);

  SimulationSummary summary;
  summary.robots = static_cast<int>(scene.robots.size());
  summary.frames_per_robot = static_cast<int>(frames.size());
  renderFrames(scene, opt, frames, outputs, summary);
  writeRobotLists(scene, outputs);
  summary.total_s = secondsSince(t_start);
  logger().info("simulate: {} robots x {} frames in {:.1f} s ({:.1f} rendered frames/s)",
                summary.robots, summary.frames_per_robot, summary.total_s,
                summary.renderedFramesPerSecond());
  std::string stages;
  for (const auto& [name, stats] : summary.stages.all())
    stages += fmt::format("{}{} {:.1f}", stages.empty() ? "" : ", ", name,
                          stats.total() / std::max<std::size_t>(1, stats.count()));
  logger().info("simulate: mean ms per frame: {}", stages);
  return summary;
}

}  // namespace mapfuse::sim
