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
#include "mapfuse/mapping/mapper.hpp"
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

double msBetween(std::int64_t from_ns, std::int64_t to_ns) {
  return 1e-6 * static_cast<double>(to_ns - from_ns);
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
  joinPublisher();
}

void LiveFusion::setPublishGate(std::function<void()> gate) {
  std::lock_guard<std::mutex> lock(mutex_);
  publish_gate_ = std::move(gate);
}

void LiveFusion::joinPublisher() {
  if (publisher_.joinable()) publisher_.join();
}

void LiveFusion::addError(const std::string& what) {
  logger().error("live fusion: {}", what);
  std::lock_guard<std::mutex> lock(pub_mutex_);
  pub_.errors.push_back(what);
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
      // Coalesce: wait for entries (or moved keyframes left to integrate, or a due version the
      // publisher is now free for), then until a period has passed since the last round (a
      // request to publish does not wait).
      wake_.wait(lock, [&] {
        return stop_ || !queue_.empty() || requested_ > served_ || moves_pending_ ||
               (publish_waiting_ && publisher_done_.load());
      });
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
          addError(err.what());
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
  if (entries.empty() && !moves_pending_ && !publish_waiting_) return false;
  const std::int64_t round_start = nowNs();
  try {
    bool fused = false;
    if (!entries.empty()) {
      ++rounds_;
      addEntries(entries);
      fused = mapNewKeyframes(round_start);
    }
    // Then the keyframes the fusion moved (their points are in the map already, at their last
    // integration's pose): a few per round, the farthest first, so that a regrouping that moves
    // many does not hold up the next rounds' new keyframes.
    if (fused || moves_pending_) {
      const std::int64_t moving = nowNs();
      session_.updateLiveMap(params_, params_.max_reintegrations_per_round);
      moves_pending_ = session_.liveMovesPending();
      round_ms_["live_map_moved"].add(1e-6 * static_cast<double>(nowNs() - moving));
    }
    stage_cpu_s_ = session_.cpuSeconds();
    {
      std::lock_guard<std::mutex> lock(version_mutex_);
      status_ = session_.status(nowNs());
    }
    return maybePublish(requested);
  } catch (const std::exception& err) {
    addError(err.what());
  }
  return false;
}

void LiveFusion::addEntries(const std::deque<Queued>& entries) {
  for (const Queued& q : entries) {
    const fusion::StreamEntry& e = q.entry;
    try {
      if (!session_.add(e)) continue;
    } catch (const Error& err) {
      addError(err.what());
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
}

bool LiveFusion::mapNewKeyframes(std::int64_t round_start) {
  const std::int64_t added = nowNs();
  round_ms_["add"].add(msBetween(round_start, added));
  session_.decode();
  const std::int64_t decoded = nowNs();
  round_ms_["decode"].add(msBetween(added, decoded));
  // A graph without edges yet (a robot's first keyframe) has nothing to optimize.
  const bool fused = session_.edges() > 0 && session_.fuse(params_.refine);
  std::map<NodeId, std::pair<std::int64_t, std::int64_t>> integrated;  // wall, thread CPU
  if (fused) {
    const std::int64_t fused_ns = nowNs();
    round_ms_["fuse"].add(msBetween(decoded, fused_ns));
    session_.addToLiveMap(params_, [&](const NodeId& id) {
      integrated[id] = {nowNs(), clockNs(CLOCK_THREAD_CPUTIME_ID)};
    });
    round_ms_["live_map_new"].add(msBetween(fused_ns, nowNs()));
  }
  takeLatencies(round_start, integrated);
  return fused;
}

void LiveFusion::takeLatencies(
    std::int64_t round_start,
    const std::map<NodeId, std::pair<std::int64_t, std::int64_t>>& integrated) {
  const std::int64_t now = nowNs();
  const std::int64_t now_cpu = clockNs(CLOCK_THREAD_CPUTIME_ID);
  std::vector<Pending> still;
  for (Pending& p : waiting_) {
    if (!session_.inMap(p.id)) {
      ++p.rounds_missed;
      p.missed_for_group = session_.result().graph.hasNode(p.id);
      still.push_back(p);
      continue;
    }
    // In the map since its own integration (or, in a map held otherwise, since now).
    const auto it = integrated.find(p.id);
    const std::int64_t at = it != integrated.end() ? it->second.first : now;
    const std::int64_t at_cpu = it != integrated.end() ? it->second.second : now_cpu;
    latency_ms_.add(msBetween(p.made_ns, at));
    arrival_ms_.add(msBetween(p.made_ns, p.received_ns));
    queue_ms_.add(msBetween(p.received_ns, round_start));
    mapping_round_ms_.add(msBetween(round_start, at));
    if (p.rounds_missed > 0) ++(p.missed_for_group ? waited_for_group_ : waited_for_graph_);
    if (p.rounds_missed == 0 || !p.missed_for_group) {
      latency_in_group_ms_.add(msBetween(p.made_ns, at));
      if (p.received_cpu_ns >= 0) server_cpu_to_map_ms_.add(msBetween(p.received_cpu_ns, at_cpu));
    } else {
      latency_before_link_ms_.add(msBetween(p.made_ns, at));
    }
    unpublished_.push_back(p);
  }
  waiting_ = std::move(still);
}

bool LiveFusion::maybePublish(bool requested) {
  const auto due = last_publish_ + std::chrono::duration_cast<std::chrono::nanoseconds>(
                                       std::chrono::duration<double>(params_.publish_period_s));
  publish_waiting_ = false;
  if (!requested && versions_made_ > 0 && std::chrono::steady_clock::now() < due) return false;
  if (!requested && !publisher_done_.load()) {  // the last one is still being written
    publish_waiting_ = true;
    return false;
  }
  publish(requested);
  return true;
}

void LiveFusion::publish(bool requested, bool final) {
  joinPublisher();
  std::shared_ptr<Publication> pub;
  {
    // The final version (after the final fusion, on the caller's thread) is not the server
    // thread's.
    double other = 0.0;
    CpuScope cpu(final ? other : publish_cpu_s_, CLOCK_THREAD_CPUTIME_ID);
    const auto start = std::chrono::steady_clock::now();
    pub = snapshot(requested, final);
    if (!final) round_ms_["publish_snapshot"].add(msSince(start));
  }
  if (!pub->background) {
    write(*pub);
    return;
  }
  publisher_done_ = false;
  publisher_ = std::thread([this, pub] {
    std::function<void()> gate;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      gate = publish_gate_;
    }
    if (gate) gate();
    write(*pub);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      publisher_done_ = true;
    }
    wake_.notify_all();
  });
}

std::shared_ptr<LiveFusion::Publication> LiveFusion::snapshot(bool requested, bool final) {
  const auto start = std::chrono::steady_clock::now();
  const std::int64_t now = nowNs();
  last_publish_ = start;
  auto pub = std::make_shared<Publication>();
  pub->final = final;
  pub->background = !requested && !final;
  const std::uint64_t version = ++versions_made_;
  nlohmann::json extra;
  extra["live"] = report();
  extra["live"]["versions"] = version;  // report() counts the versions written, not this one yet
  pub->outputs = session_.liveOutputs(version, extra, now);
  // The map file: written when the folder has none yet, or when the map changed and a map
  // publication is due (or asked for); else the previous version's file, linked.
  const std::uint64_t revision = session_.mapRevision();
  const bool changed = !map_in_folder_ || revision != map_revision_;
  const bool map_due =
      requested ||
      start >= last_map_publish_ + std::chrono::duration_cast<std::chrono::nanoseconds>(
                                       std::chrono::duration<double>(params_.map_publish_period_s));
  const bool write_map = pub->outputs.has_map && (!map_in_folder_ || (changed && map_due));
  if (write_map) {
    // A frozen copy (voxel: its voxels copied) is extracted by the publisher; without one the
    // points are extracted here.
    pub->frozen = session_.liveMapSnapshot();
    if (!pub->frozen) pub->cloud = std::make_unique<PointCloudRGB>(session_.currentMapCloud());
    last_map_publish_ = start;
  }
  pub->revision = write_map ? revision : map_revision_;
  // The keyframes mapped so far are in this version's map file if it is written now or the map
  // has not changed since the file was.
  if (pub->outputs.has_map && (write_map || !changed)) {
    pub->covered = std::move(unpublished_);
    unpublished_.clear();
    std::lock_guard<std::mutex> lock(pub_mutex_);
    pub->covered.insert(pub->covered.end(), pub_.not_published.begin(), pub_.not_published.end());
    pub_.not_published.clear();
  }
  pub->groups = {version, session_.result().groups};
  return pub;
}

void LiveFusion::write(Publication& pub) {
  const auto start = std::chrono::steady_clock::now();
  double cpu_s = 0.0;
  const std::uint64_t version = pub.outputs.version;
  const bool writes_map = pub.cloud != nullptr || pub.frozen != nullptr;
  bool has_map = false;
  try {
    CpuScope cpu(cpu_s, CLOCK_THREAD_CPUTIME_ID);
    if (pub.frozen) {
      pub.cloud = std::make_unique<PointCloudRGB>(pub.frozen->extractPointCloud());
      pub.frozen.reset();
    }
    const fs::path target(dir_);
    const fs::path fresh = target.string() + ".tmp-" + std::to_string(version);
    std::error_code ec;
    fs::remove_all(fresh, ec);
    {
      OutputWriter out(fresh.string());
      has_map = session_.writeLiveOutputs(out, pub.outputs, pub.cloud.get(),
                                          map_in_folder_ ? dir_ : "", map_version_);
    }
    pub.cloud.reset();
    replaceFolder(fresh, target);
  } catch (const std::exception& err) {
    addError(err.what());
    has_map = false;
  }
  const std::int64_t done = nowNs();
  if (has_map && writes_map) {
    map_revision_ = pub.revision;
    map_version_ = version;
  }
  map_in_folder_ = has_map;
  {
    std::lock_guard<std::mutex> lock(pub_mutex_);
    if (has_map) {
      for (const Pending& p : pub.covered) pub_.latency_ms.add(msBetween(p.made_ns, done));
      ++(writes_map ? pub_.map_writes : pub_.map_reuses);
      if (writes_map && pub.background) ++pub_.map_writes_in_background;
    } else {
      pub_.not_published.insert(pub_.not_published.end(), pub.covered.begin(), pub.covered.end());
    }
    pub_.wall_ms[pub.final    ? "publish_final"
                 : writes_map ? "publish_with_map"
                              : "publish_without_map"]
        .add(msSince(start));
    (pub.final ? pub_.final_cpu_s : pub_.publisher_cpu_s) += cpu_s;
  }
  std::lock_guard<std::mutex> lock(version_mutex_);
  version_ = std::max(version_, version);
  groups_ = pub.groups;
}

void LiveFusion::finish() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  served_cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  joinPublisher();  // the final version comes after it (publishFinal)
  session_.setCpuClock(CLOCK_PROCESS_CPUTIME_ID);
}

void LiveFusion::publishFinal() {
  try {
    publish(true, true);
  } catch (const std::exception& err) {
    addError(std::string("final publication: ") + err.what());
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
  j["max_reintegrations_per_round"] = params_.max_reintegrations_per_round;
  j["versions"] = version();
  j["entries"] = entries_;
  j["keyframes"] = keyframes_;
  j["bytes"] = bytes_;
  j["bytes_per_keyframe"] = keyframes_ ? static_cast<double>(bytes_) / keyframes_ : 0.0;
  j["publish_period_s"] = params_.publish_period_s;
  j["map_publish_period_s"] = params_.map_publish_period_s;
  j["keyframe_bytes"] = keyframe_bytes_;
  j["graph_entries"] = graph_entries_;
  j["graph_bytes"] = graph_bytes_;
  j["graph_bytes_per_keyframe"] = keyframes_ ? static_cast<double>(graph_bytes_) / keyframes_ : 0.0;
  j["keyframe_latency_ms"] = eval::timingToJson(latency_ms_);
  j["keyframes_measured"] = latency_ms_.count();
  j["latency_parts_ms"] = {{"arrival", eval::timingToJson(arrival_ms_)},
                           {"queue", eval::timingToJson(queue_ms_)},
                           {"round", eval::timingToJson(mapping_round_ms_)},
                           {"in_group", eval::timingToJson(latency_in_group_ms_)},
                           {"before_first_link", eval::timingToJson(latency_before_link_ms_)},
                           {"in_group_server_cpu", eval::timingToJson(server_cpu_to_map_ms_)},
                           {"keyframes_that_waited_for_their_graph", waited_for_graph_},
                           {"keyframes_that_waited_for_a_link", waited_for_group_}};
  j["round_ms"] = eval::timingToJson(round_ms_);
  nlohmann::json cpu = stage_cpu_s_;
  cpu["publish_snapshot"] = publish_cpu_s_;
  std::lock_guard<std::mutex> lock(pub_mutex_);
  j["publish_latency_ms"] = eval::timingToJson(pub_.latency_ms);
  j["publish_ms"] = eval::timingToJson(pub_.wall_ms);
  j["map_writes"] = pub_.map_writes;
  j["map_writes_in_background"] = pub_.map_writes_in_background;
  j["map_reuses"] = pub_.map_reuses;
  cpu["publisher (its own thread)"] = pub_.publisher_cpu_s;
  if (pub_.final_cpu_s > 0) cpu["publish_final (not the server thread)"] = pub_.final_cpu_s;
  j["server_thread_cpu_s_by_stage"] = cpu;
  j["server_thread_cpu_s"] = cpu_s_;
  j["publisher_cpu_s"] = pub_.publisher_cpu_s;
  // The server's CPU: its thread's and the publisher's.
  j["server_cpu_ms_per_keyframe"] =
      keyframes_ ? 1e3 * (cpu_s_ + pub_.publisher_cpu_s) / keyframes_ : 0.0;
  j["errors"] = pub_.errors;
  return j;
}

}  // namespace mapfuse
