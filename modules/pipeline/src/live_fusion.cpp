#include "mapfuse/pipeline/live_fusion.hpp"

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include <fcntl.h>
#include <pthread.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/eval/report.hpp"
#include "mapfuse/pipeline/output_writer.hpp"
#include "threads.hpp"

namespace mapfuse {
namespace fs = std::filesystem;

namespace {

/// `clock`'s time in ns (a thread's CPU clock read from another thread).
std::int64_t clockNs(clockid_t clock) {
  timespec ts{};
  ::clock_gettime(clock, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

std::int64_t nowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

/// Puts folder `fresh` in place of `target` at once: an exchange of the two names where the
/// kernel can (renameat2 RENAME_EXCHANGE), else two renames. `fresh` is removed afterwards.
void replaceFolder(const fs::path& fresh, const fs::path& target) {
  std::error_code ec;
  if (!fs::exists(target)) {
    fs::rename(fresh, target);
    return;
  }
#if defined(SYS_renameat2)
  constexpr unsigned kExchange = 1u << 1;  // RENAME_EXCHANGE
  if (::syscall(SYS_renameat2, AT_FDCWD, fresh.c_str(), AT_FDCWD, target.c_str(), kExchange) == 0) {
    fs::remove_all(fresh, ec);  // now the old version
    return;
  }
#endif
  const fs::path old = target.string() + ".old";
  fs::remove_all(old, ec);
  fs::rename(target, old);
  fs::rename(fresh, target);
  fs::remove_all(old, ec);
}

}  // namespace

LiveFusion::LiveFusion(FusionSession& session, LiveFusionParams params, const std::string& out_dir)
    : session_(session),
      params_(std::move(params)),
      dir_((fs::path(out_dir) / params_.folder).string()),
      thread_([this] { loop(); }) {}

LiveFusion::~LiveFusion() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  served_cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (auto w = takeMapWrite()) {
    std::error_code ec;
    fs::remove_all(w->folder, ec);
  }
}

std::shared_ptr<LiveFusion::MapWrite> LiveFusion::takeMapWrite() {
  if (map_writer_.joinable()) map_writer_.join();
  std::shared_ptr<MapWrite> w = std::move(map_write_);
  map_write_.reset();
  if (w) {
    map_writer_cpu_s_ += w->cpu_s;
    if (!w->ok) {
      logger().error("live fusion: {}", w->error);
      errors_.push_back(w->error);
    }
  }
  return w;
}

void LiveFusion::onEntry(const fusion::StreamEntry& entry) {
  const std::int64_t received = nowNs();
  const std::int64_t received_cpu =
      thread_clock_known_.load() ? clockNs(thread_clock_.load()) : std::int64_t{-1};
  {
    std::lock_guard<std::mutex> lock(mutex_);
    queue_.push_back({entry, received, received_cpu});
  }
  wake_.notify_all();
}

void LiveFusion::loop() {
  session_.setCpuClock(CLOCK_THREAD_CPUTIME_ID);
  clockid_t mine{};
  if (::pthread_getcpuclockid(::pthread_self(), &mine) == 0) {
    thread_clock_ = mine;
    thread_clock_known_ = true;
  }
  auto last = std::chrono::steady_clock::now() - std::chrono::hours(1);
  const auto period = std::chrono::duration<double>(params_.period_s);
  for (;;) {
    bool stop = false;
    std::uint64_t requested = 0;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      // Coalesce: wait for entries, then until a period has passed since the last round (a
      // request to publish does not wait).
      wake_.wait(lock, [&] { return stop_ || !queue_.empty() || requested_ > served_; });
      wake_.wait_until(lock, last + std::chrono::duration_cast<std::chrono::nanoseconds>(period),
                       [&] { return stop_ || requested_ > served_; });
      stop = stop_;
      requested = requested_;
    }
    last = std::chrono::steady_clock::now();
    {
      CpuScope cpu(cpu_s_, CLOCK_THREAD_CPUTIME_ID);  // per round: the report shows it mid-run
      const bool want = requested > served_;
      const bool published = round(want);
      if (want && !published) {
        try {
          publish(true);
        } catch (const std::exception& err) {
          logger().error("live fusion: {}", err.what());
          errors_.push_back(err.what());
        }
      }
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      served_ = std::max(served_, requested);
    }
    served_cv_.notify_all();
    if (stop) return;
  }
}

std::uint64_t LiveFusion::publishNow() {
  std::unique_lock<std::mutex> lock(mutex_);
  if (stop_) return version();
  const std::uint64_t mine = ++requested_;
  wake_.notify_all();
  served_cv_.wait(lock, [&] { return served_ >= mine || stop_; });
  lock.unlock();
  return version();
}

bool LiveFusion::round(bool requested) {
  std::deque<Queued> entries;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    entries.swap(queue_);
  }
  if (entries.empty()) return false;
  ++rounds_;
  const std::int64_t round_start = nowNs();
  const auto msFrom = [](std::int64_t from, std::int64_t to) {
    return 1e-6 * static_cast<double>(to - from);
  };
  for (const Queued& q : entries) {
    const fusion::StreamEntry& e = q.entry;
    try {
      if (!session_.add(e)) continue;
    } catch (const Error& err) {
      logger().error("live fusion: {}", err.what());
      errors_.push_back(err.what());
      continue;
    }
    ++entries_;
    bytes_ += e.bytes();
    if (e.kind == fusion::StreamEntry::Kind::kKeyframe) {
      ++keyframes_;
      keyframe_bytes_ += e.bytes();
      Pending p;
      p.id = {e.robot, e.keyframe.index};
      p.made_ns = e.made_ns;
      p.received_ns = q.received_ns;
      p.received_cpu_ns = q.received_cpu_ns;
      waiting_.push_back(p);
    } else if (e.kind == fusion::StreamEntry::Kind::kGraph) {
      ++graph_entries_;
      graph_bytes_ += e.bytes();
    }
  }
  try {
    const std::int64_t added = nowNs();
    round_ms_["add"].add(msFrom(round_start, added));
    session_.decode();
    const std::int64_t decoded = nowNs();
    round_ms_["decode"].add(msFrom(added, decoded));
    // A graph without edges yet (a robot's first keyframe) has nothing to optimize. New
    // keyframes go into the map first; the ones the fusion moved are integrated again after the
    // latencies are taken (their points are in the map already, at their last integration's pose).
    const bool fused = session_.edges() > 0 && session_.fuse(params_.refine);
    if (fused) {
      const std::int64_t fused_ns = nowNs();
      round_ms_["fuse"].add(msFrom(decoded, fused_ns));
      session_.addToLiveMap(params_);
      round_ms_["live_map_new"].add(msFrom(fused_ns, nowNs()));
    }
    const std::int64_t now = nowNs();
    const std::int64_t now_cpu = clockNs(CLOCK_THREAD_CPUTIME_ID);
    // Keyframes now in the fused map: their latency from creation on the robot, and its parts.
    std::vector<Pending> still;
    for (Pending& p : waiting_) {
      if (session_.inMap(p.id)) {
        latency_ms_.add(msFrom(p.made_ns, now));
        arrival_ms_.add(msFrom(p.made_ns, p.received_ns));
        queue_ms_.add(msFrom(p.received_ns, round_start));
        mapping_round_ms_.add(msFrom(round_start, now));
        if (p.rounds_missed > 0) ++(p.missed_for_group ? waited_for_group_ : waited_for_graph_);
        if (p.rounds_missed == 0 || !p.missed_for_group) {
          latency_in_group_ms_.add(msFrom(p.made_ns, now));
          if (p.received_cpu_ns >= 0) server_cpu_to_map_ms_.add(msFrom(p.received_cpu_ns, now_cpu));
        }
        unpublished_.push_back(p);
      } else {
        ++p.rounds_missed;
        p.missed_for_group = session_.result().graph.hasNode(p.id);
        still.push_back(p);
      }
    }
    waiting_ = std::move(still);
    if (fused) {
      const std::int64_t moving = nowNs();
      session_.updateLiveMap(params_);
      round_ms_["live_map_moved"].add(msFrom(moving, nowNs()));
    }
    stage_cpu_s_ = session_.cpuSeconds();
    {
      std::lock_guard<std::mutex> lock(version_mutex_);
      status_ = session_.status(now);
    }
    const auto due = last_publish_ + std::chrono::duration_cast<std::chrono::nanoseconds>(
                                         std::chrono::duration<double>(params_.publish_period_s));
    if (requested || version() == 0 || std::chrono::steady_clock::now() >= due) {
      publish(requested);
      return true;
    }
  } catch (const std::exception& err) {
    logger().error("live fusion: {}", err.what());
    errors_.push_back(err.what());
  }
  return false;
}

void LiveFusion::publish(bool requested, bool final) {
  const auto start = std::chrono::steady_clock::now();
  // The final version (after the final fusion, on the caller's thread) is not the server thread's.
  CpuScope cpu(final ? final_publish_cpu_s_ : publish_cpu_s_, CLOCK_THREAD_CPUTIME_ID);
  struct Timed {  // the publication's wall time, with or without writing the map file
    StageTimes& times;
    std::chrono::steady_clock::time_point start;
    bool map;
    bool final;
    ~Timed() {
      times[final ? "publish_final"
            : map ? "publish_with_map"
                  : "publish_without_map"]
          .add(msSince(start));
    }
  };
  last_publish_ = start;
  // A map file written in the background since the last version, now done: this version links
  // it (its keyframes are published with this version).
  std::string link_from = dir_;
  std::string staged;
  std::vector<Pending> published_now;
  if (map_write_ && (map_write_->done.load() || requested || final)) {
    const std::shared_ptr<MapWrite> w = takeMapWrite();
    staged = w->folder;
    if (w->ok) {
      map_revision_ = w->revision;
      map_version_ = w->version;
      ++map_writes_;
      link_from = w->folder;
      published_now = std::move(w->covered);
    } else {
      unpublished_.insert(unpublished_.begin(), w->covered.begin(), w->covered.end());
    }
  }
  // The map file: written when the folder has none yet, or when the map changed and a map
  // publication is due (or asked for); else the previous version's file, linked.
  const std::uint64_t revision = session_.mapRevision();
  const bool changed = !map_in_folder_ || revision != map_revision_;
  const bool map_due =
      requested ||
      start >= last_map_publish_ + std::chrono::duration_cast<std::chrono::nanoseconds>(
                                       std::chrono::duration<double>(params_.map_publish_period_s));
  const bool write_map = !map_in_folder_ || (changed && map_due);
  // A due map file of a live round is written on its own thread from a copy of the map (unless
  // one is being written: then a later version writes it), and this version links the previous
  // file. A request, the final version (both wait for a write in flight and take it, above) and
  // the first map file are written here.
  const bool deferred =
      write_map && map_in_folder_ && !requested && !final && session_.liveMap() != nullptr;
  const bool background = deferred && !map_write_;
  const Timed timed{round_ms_, start, write_map && !deferred, final};
  std::uint64_t version = 0;
  {
    std::lock_guard<std::mutex> lock(version_mutex_);
    version = ++version_;
  }
  if (background) {
    auto w = std::make_shared<MapWrite>();
    w->cloud = session_.liveMapCloud();
    w->folder = dir_ + ".map-" + std::to_string(version);
    w->revision = revision;
    w->version = version;
    w->covered = std::move(unpublished_);
    unpublished_.clear();
    last_map_publish_ = start;
    ++background_map_writes_;
    map_write_ = w;
    const std::string file = (fs::path(w->folder) / session_.spec().outputs.map_file).string();
    map_writer_ = std::thread([this, w, file] {
      const double cpu0 = threadCpuMs();
      try {
        std::error_code ec;
        fs::remove_all(w->folder, ec);
        fs::create_directories(w->folder);
        w->ok = session_.writeMapFile(w->cloud, file);
        if (!w->ok) w->error = "no map output to write";
      } catch (const std::exception& e) {
        w->error = std::string("map file ") + file + ": " + e.what();
      }
      w->cloud = PointCloudRGB{};
      w->cpu_s = (threadCpuMs() - cpu0) / 1e3;
      w->done = true;
    });
  }
  const fs::path target(dir_);
  const fs::path fresh = target.string() + ".tmp-" + std::to_string(version);
  std::error_code ec;
  fs::remove_all(fresh, ec);
  const std::int64_t now = nowNs();
  {
    OutputWriter out(fresh.string());
    nlohmann::json extra;
    extra["live"] = report();
    const bool inline_map = write_map && !deferred;
    const bool has_map = session_.writeLiveOutputs(out, version, extra, now,
                                                   inline_map ? "" : link_from, map_version_);
    if (has_map && inline_map) {
      ++map_writes_;
      map_revision_ = revision;
      map_version_ = version;
      last_map_publish_ = start;
    } else if (has_map) {
      ++map_reuses_;
    }
    map_in_folder_ = has_map;
  }
  replaceFolder(fresh, target);
  if (!staged.empty()) {  // linked into the folder (or failed): the staging folder goes
    std::error_code ec;
    fs::remove_all(staged, ec);
  }
  if (map_in_folder_) {
    const std::int64_t linked = nowNs();
    for (const Pending& p : published_now)
      publish_latency_ms_.add(1e-6 * static_cast<double>(linked - p.made_ns));
  } else {
    unpublished_.insert(unpublished_.begin(), published_now.begin(), published_now.end());
  }
  {
    std::lock_guard<std::mutex> lock(version_mutex_);
    status_ = session_.status(now);
    groups_ = {version, session_.result().groups};
  }
  if (!map_in_folder_ || map_revision_ != revision) return;  // their points not published yet
  const std::int64_t done = nowNs();
  for (const Pending& p : unpublished_)
    publish_latency_ms_.add(1e-6 * static_cast<double>(done - p.made_ns));
  unpublished_.clear();
}

void LiveFusion::finish() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  served_cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (map_writer_.joinable()) map_writer_.join();  // the final version takes it (publishFinal)
  session_.setCpuClock(CLOCK_PROCESS_CPUTIME_ID);
}

void LiveFusion::publishFinal() {
  try {
    publish(true, true);
  } catch (const std::exception& err) {
    logger().error("live fusion: final publication: {}", err.what());
    errors_.push_back(err.what());
  }
}

std::uint64_t LiveFusion::version() const {
  std::lock_guard<std::mutex> lock(version_mutex_);
  return version_;
}

std::vector<RobotLogStatus> LiveFusion::status() const {
  std::lock_guard<std::mutex> lock(version_mutex_);
  return status_;
}

LiveFusion::PublishedGroups LiveFusion::groups() const {
  std::lock_guard<std::mutex> lock(version_mutex_);
  return groups_;
}

nlohmann::json LiveFusion::report() const {
  nlohmann::json j;
  j["folder"] = dir_;
  j["period_s"] = params_.period_s;
  j["rounds"] = rounds_;
  j["fusions"] = session_.fusions();
  j["regroupings"] = session_.regroupings();
  j["warm_fusions"] = session_.warmFusions();
  j["map_rebuilds"] = session_.mapRebuilds();
  j["map_integrations"] = session_.liveIntegrations();
  j["map_reintegrations"] = session_.liveReintegrations();
  j["reintegrate_translation_m"] = params_.reintegrate_translation_m;
  j["reintegrate_rotation_deg"] = params_.reintegrate_rotation_deg;
  j["versions"] = version();
  j["entries"] = entries_;
  j["keyframes"] = keyframes_;
  j["bytes"] = bytes_;
  j["bytes_per_keyframe"] = keyframes_ ? static_cast<double>(bytes_) / keyframes_ : 0.0;
  j["publish_period_s"] = params_.publish_period_s;
  j["map_publish_period_s"] = params_.map_publish_period_s;
  j["map_writes"] = map_writes_;
  j["map_writes_in_background"] = background_map_writes_;
  j["map_reuses"] = map_reuses_;
  j["keyframe_bytes"] = keyframe_bytes_;
  j["graph_entries"] = graph_entries_;
  j["graph_bytes"] = graph_bytes_;
  j["graph_bytes_per_keyframe"] = keyframes_ ? static_cast<double>(graph_bytes_) / keyframes_ : 0.0;
  j["keyframe_latency_ms"] = eval::timingToJson(latency_ms_);
  j["keyframes_measured"] = latency_ms_.count();
  j["publish_latency_ms"] = eval::timingToJson(publish_latency_ms_);
  j["latency_parts_ms"] = {{"arrival", eval::timingToJson(arrival_ms_)},
                           {"queue", eval::timingToJson(queue_ms_)},
                           {"round", eval::timingToJson(mapping_round_ms_)},
                           {"in_group", eval::timingToJson(latency_in_group_ms_)},
                           {"in_group_server_cpu", eval::timingToJson(server_cpu_to_map_ms_)},
                           {"keyframes_that_waited_for_their_graph", waited_for_graph_},
                           {"keyframes_that_waited_for_a_link", waited_for_group_}};
  j["round_ms"] = eval::timingToJson(round_ms_);
  nlohmann::json cpu = stage_cpu_s_;
  cpu["publish"] = publish_cpu_s_;
  cpu["publish_write_map_file_in_background (its own thread)"] = map_writer_cpu_s_;
  if (final_publish_cpu_s_ > 0) cpu["publish_final (not the server thread)"] = final_publish_cpu_s_;
  j["server_thread_cpu_s_by_stage"] = cpu;
  j["server_thread_cpu_s"] = cpu_s_;
  j["map_writer_cpu_s"] = map_writer_cpu_s_;
  // The server's CPU: its thread's and the background map writes'.
  j["server_cpu_ms_per_keyframe"] =
      keyframes_ ? 1e3 * (cpu_s_ + map_writer_cpu_s_) / keyframes_ : 0.0;
  j["errors"] = errors_;
  return j;
}

}  // namespace mapfuse
