#include "mapfuse/net/log_sender.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <fstream>
#include <iomanip>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "convert.hpp"
#include "log_link.hpp"
#include "mapfuse/codec/keyframe_codec.hpp"
#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/log.hpp"
#include "retry.hpp"

namespace mapfuse::net {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

std::int64_t steadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

std::int64_t unixNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

bool sameGroup(const SharedFrame& a, const SharedFrame& b) {
  return a.reference_robot == b.reference_robot && a.members == b.members;
}

std::string describe(const SharedFrame& f) {
  std::string members;
  for (const int r : f.members) members += (members.empty() ? "" : ",") + std::to_string(r);
  const Eigen::Vector3d t = f.T_group_robot.translation();
  const double deg = Eigen::AngleAxisd(f.T_group_robot.linear()).angle() * 180.0 / M_PI;
  char buf[160];
  std::snprintf(buf, sizeof buf, "t = (%.3f, %.3f, %.3f) m, %.2f deg", t.x(), t.y(), t.z(), deg);
  return "group of robot " + std::to_string(f.reference_robot) + " (robots " + members +
         "), T_group_robot: " + buf + " (live version " + std::to_string(f.version) + ")";
}

}  // namespace

std::string LiveUploadOptions::validate() const {
  if (!(max_outbox_mb >= 0)) return "max_outbox_mb must be >= 0";
  if (!(max_upload_kbps >= 0)) return "max_upload_kbps must be >= 0";
  if (!(degrade_backlog_s > 0)) return "degrade_backlog_s must be > 0";
  if (degraded_jpeg_quality < 1 || degraded_jpeg_quality > 100)
    return "degraded_jpeg_quality must be 1..100";
  return "";
}

struct LogSender::Impl {
  struct Pending {
    WireEntry w;
    bool on_disk = false;
    bool in_flight = false;
    bool degraded = false;
    /// A degraded keyframe's full-quality payload, sent again once it is acknowledged.
    std::string full_payload;
    bool refinement = false;  ///< that resend (same seq, replaces the stored payload)
  };

  int robot = 0;
  fs::path dir;  ///< <state>/log, "" = memory only
  LiveUploadOptions o;
  std::unique_ptr<detail::LogSenderLink> link;
  LaneCounter lanes;  // robot thread

  mutable std::mutex m;
  std::condition_variable cv;  ///< queue changed, stop, ack
  std::map<std::uint64_t, Pending> queue;
  std::set<std::uint64_t> held;  ///< the server held these at start
  std::uint64_t held_below = 0;
  bool stop = false, live = true, started = false;
  std::string refusal;  ///< the server refused an entry: why
  std::size_t outbox_bytes = 0;
  LiveUploadReport rep;
  std::optional<SharedFrame> frame;
  Clock::time_point last_progress = Clock::now();
  bool catching_up = false;             ///< a stream failed: measure the catch-up of the next one
  grpc::ClientContext* call = nullptr;  ///< the open stream (for the watchdog)
  Clock::time_point last_ack = Clock::now();
  std::size_t in_flight_bytes = 0;
  // Budget (token bucket, bytes).
  double tokens = 0;
  Clock::time_point refilled = Clock::now();
  // Live pose file (robot thread writes; frame under m).
  std::ofstream pose;
  double last_pose_t = -1e300;
  fusion::RobotMap replica;  ///< the robot's map from its graph entries (robot thread)
  std::thread thread, watchdog;

  fs::path fileOf(std::uint64_t seq) const { return dir / (std::to_string(seq) + ".entry"); }

  void forget(std::map<std::uint64_t, Pending>::iterator it) {
    if (it->second.on_disk) {
      std::error_code ec;
      const auto size = fs::file_size(fileOf(it->first), ec);
      if (!ec) outbox_bytes -= std::min<std::size_t>(outbox_bytes, size);
      fs::remove(fileOf(it->first), ec);
    }
    queue.erase(it);
  }

  double rateBytesPerS() const { return o.max_upload_kbps * 1000.0 / 8.0; }

  void refill() {
    if (o.max_upload_kbps <= 0) return;
    const auto now = Clock::now();
    const double burst = std::max(rateBytesPerS(), 16384.0);
    tokens = std::min(
        burst, tokens + rateBytesPerS() * std::chrono::duration<double>(now - refilled).count());
    refilled = now;
  }

  bool refinementsPending() const {
    return std::any_of(queue.begin(), queue.end(),
                       [](const auto& q) { return q.second.refinement; });
  }
  /// Nothing but refinements left: the backlog of the robot's own entries is empty.
  bool backlogEmpty() const {
    return std::all_of(queue.begin(), queue.end(),
                       [](const auto& q) { return q.second.refinement; });
  }

  /// The next entry to write (lock held): graph lane first, then keyframes within the budget,
  /// then refinements (the end waits for them, so the final fusion has the full quality).
  /// Returns queue.end() when none; `wait_s` then says how long until the budget allows one.
  std::map<std::uint64_t, Pending>::iterator pick(double& wait_s) {
    wait_s = 0.5;
    auto keyframe = queue.end(), refinement = queue.end();
    const bool refining = refinementsPending();
    for (auto it = queue.begin(); it != queue.end(); ++it) {
      if (it->second.in_flight) continue;
      if (it->second.w.isGraphLane()) {
        // Graph changes are never held; the end waits for the refinements.
        if (it->second.w.kind != EntryKind::kEnd || !refining) return it;
        continue;
      }
      if (it->second.refinement) {
        if (refinement == queue.end()) refinement = it;
      } else if (keyframe == queue.end()) {
        keyframe = it;
      }
    }
    if (keyframe == queue.end()) keyframe = refinement;
    if (keyframe == queue.end() || o.max_upload_kbps <= 0) return keyframe;
    refill();
    const double need = std::min<double>(static_cast<double>(keyframe->second.w.payload.size()),
                                         std::max(rateBytesPerS(), 16384.0));
    if (tokens >= need) return keyframe;
    wait_s = std::min(0.5, (need - tokens) / rateBytesPerS());
    return queue.end();
  }

  /// Under the budget, a keyframe that would wait longer than degrade_backlog_s goes at a lower
  /// colour quality (lock released while re-encoding).
  void maybeDegrade(std::unique_lock<std::mutex>& lock, std::uint64_t seq) {
    if (o.max_upload_kbps <= 0) return;
    auto it = queue.find(seq);
    if (it == queue.end() || it->second.degraded || it->second.refinement ||
        it->second.w.kind != EntryKind::kKeyframe)
      return;
    std::size_t backlog = 0;
    for (const auto& [s, p] : queue)
      if (!p.in_flight && !p.w.isGraphLane() && !p.refinement) backlog += p.w.payload.size();
    if (static_cast<double>(backlog) / rateBytesPerS() <= o.degrade_backlog_s) return;
    const WireEntry w = it->second.w;
    lock.unlock();
    std::string payload;
    try {
      const fusion::StreamEntry e = decodeEntry(w);
      if (e.keyframe.color_codec == "jpeg") {
        codec::KeyframeCodecOptions c;
        c.depth_codec = e.keyframe.depth_codec;
        c.depth_units_per_metre = e.keyframe.depth_units_per_metre;
        c.jpeg_quality = o.degraded_jpeg_quality;
        Keyframe kf = codec::decodeKeyframe(e.keyframe);
        pb::EncodedKeyframe m;
        codec::EncodedKeyframe re = codec::encodeKeyframe(kf, c);
        re.sequence = e.keyframe.sequence;
        toProto(re, &m);
        payload = serializeDeterministic(m, "degraded keyframe");
      }
    } catch (const Error& err) {
      logger().warn("robot {}: keyframe entry {} not re-encoded: {}", robot, w.seq, err.what());
    }
    lock.lock();
    it = queue.find(seq);
    if (it == queue.end()) return;
    it->second.degraded = true;
    if (payload.empty() || payload.size() >= it->second.w.payload.size()) return;
    ++rep.keyframes_degraded;
    rep.degraded_bytes_saved += it->second.w.payload.size() - payload.size();
    if (o.refine_degraded) it->second.full_payload = std::move(it->second.w.payload);
    it->second.w.payload = std::move(payload);
  }

  void onAck(const pb::EntryAck& ack) {
    const auto it = queue.find(ack.seq());
    if (it != queue.end() && it->second.refinement != ack.refinement()) {
      // An acknowledgement of the other one (a refinement queued while the degraded entry's
      // acknowledgement of an earlier stream was still due): nothing to forget.
    } else if (it != queue.end() && ack.refinement()) {
      ++rep.keyframes_refined;
      rep.refined_bytes += it->second.w.payload.size();
      in_flight_bytes -= std::min(in_flight_bytes, it->second.w.payload.size());
      queue.erase(it);
      if (!refinementsPending())
        logger().info(
            "robot {}: the {} keyframes sent at a lower quality under the budget are "
            "on the server at full quality now ({} kB)",
            robot, rep.keyframes_refined, rep.refined_bytes / 1000);
    } else if (it != queue.end()) {
      ++rep.acknowledged;
      rep.ack_latency_ms.push_back(1e-6 * static_cast<double>(steadyNs() - it->second.w.made_ns));
      in_flight_bytes -= std::min(in_flight_bytes, it->second.w.payload.size());
      std::string full = std::move(it->second.full_payload);
      WireEntry w = std::move(it->second.w);
      forget(it);
      if (!full.empty()) {  // refined later: the same keyframe at full quality
        Pending p;
        w.payload = std::move(full);
        p.w = std::move(w);
        p.refinement = true;
        queue.emplace(ack.seq(), std::move(p));
      }
    }
    last_progress = last_ack = Clock::now();
    if (ack.has_frame()) {
      SharedFrame f;
      try {
        f = fromProto(ack.frame());
      } catch (const Error&) {
        return;
      }
      if (!frame || !sameGroup(*frame, f)) {
        ++rep.frame_changes;
        logger().info("robot {}: now in the {}", robot, describe(f));
      } else if (frame->version != f.version &&
                 (frame->T_group_robot.translation() - f.T_group_robot.translation()).norm() >
                     0.01) {
        logger().info("robot {}: {}", robot, describe(f));
      }
      frame = f;
      rep.frame = f;
    }
    cv.notify_all();
  }

  /// One StreamLog call: writes while there is something to send, reads acknowledgements.
  /// Returns the call's status.
  grpc::Status streamOnce() {
    grpc::ClientContext ctx;
    auto stream = link->stub->StreamLog(&ctx);
    const auto opened = Clock::now();
    std::unique_lock<std::mutex> lock(m);
    call = &ctx;
    last_ack = Clock::now();
    ++rep.streams;
    bool broken = false;
    std::size_t in_flight = 0;
    for (;;) {
      if (catching_up && backlogEmpty()) {
        rep.catch_up_s.push_back(std::chrono::duration<double>(Clock::now() - opened).count());
        logger().info("robot {}: caught up {:.1f} s after the link came back", robot,
                      rep.catch_up_s.back());
        catching_up = false;
      }
      if (stop && queue.empty()) break;
      double wait_s = 0.5;
      auto next = in_flight < 8 ? pick(wait_s) : queue.end();
      if (next != queue.end()) {
        const std::uint64_t seq = next->first;
        maybeDegrade(lock, seq);
        next = queue.find(seq);
        if (next == queue.end()) continue;
        ++in_flight;
        if (!write(lock, *stream, next->second)) {
          broken = true;
          break;
        }
        continue;
      }
      if (in_flight == 0) {
        // Nothing in flight, nothing to send now: wait for the robot or the budget.
        cv.wait_for(lock, std::chrono::duration<double>(wait_s));
        continue;
      }
      if (!readAck(lock, *stream, in_flight)) {
        broken = true;
        break;
      }
    }
    call = nullptr;
    for (auto& [seq, p] : queue) p.in_flight = false;
    in_flight_bytes = 0;
    lock.unlock();
    if (!broken) stream->WritesDone();
    return stream->Finish();
  }

  /// Writes one queued entry (the lock released during the write); false when the stream broke.
  template <class Stream>
  bool write(std::unique_lock<std::mutex>& lock, Stream& stream, Pending& p) {
    p.in_flight = true;
    const pb::LogEntry msg = toProto(p.w, p.refinement);
    const std::size_t bytes = p.w.payload.size();
    if (o.max_upload_kbps > 0) tokens -= static_cast<double>(bytes);
    in_flight_bytes += bytes;
    lock.unlock();
    const bool ok = stream.Write(msg);
    lock.lock();
    if (!ok) return false;
    ++rep.sent;
    rep.bytes_sent += bytes;
    if (link->count) link->count(msg.ByteSizeLong());
    return true;
  }

  /// Reads one acknowledgement (the lock released during the read); false when the stream broke
  /// or the server refused the entry (then `refusal` says why).
  template <class Stream>
  bool readAck(std::unique_lock<std::mutex>& lock, Stream& stream, std::size_t& in_flight) {
    lock.unlock();
    pb::EntryAck ack;
    const bool got = stream.Read(&ack);
    lock.lock();
    if (!got) return false;
    if (!ack.stored() && ack.refinement()) {  // the degraded copy stays: not fatal
      logger().warn("robot {}: refinement of keyframe entry {} not applied: {}", robot, ack.seq(),
                    ack.error());
      --in_flight;
      const auto it = queue.find(ack.seq());
      if (it != queue.end() && it->second.refinement) {
        in_flight_bytes -= std::min(in_flight_bytes, it->second.w.payload.size());
        queue.erase(it);
      }
      return true;
    }
    if (!ack.stored()) {
      refusal = "entry " + std::to_string(ack.seq()) + " refused: " + ack.error();
      return false;
    }
    --in_flight;
    onAck(ack);
    return true;
  }

  /// What the server holds of this robot's log; drops it from the queue.
  bool askHeld(const RetryPolicy& policy, bool* ended) {
    pb::LogStatusRequest request;
    request.set_robot(robot);
    pb::LogStatusReply reply;
    callWithRetries(
        policy, "log status of robot " + std::to_string(robot) + " at " + link->far_end.address,
        [&] {
          grpc::ClientContext ctx;
          ctx.set_deadline(deadlineIn(policy.call_deadline_s));
          reply.Clear();
          return link->stub->GetLogStatus(&ctx, request, &reply);
        },
        &link->far_end);
    std::lock_guard<std::mutex> lock(m);
    held_below = reply.held_below();
    held.insert(reply.held_above().begin(), reply.held_above().end());
    for (auto it = queue.begin(); it != queue.end();) {
      if (it->second.refinement || !(it->first < held_below || held.count(it->first))) {
        ++it;
      } else if (!it->second.full_payload.empty()) {
        // The server has its degraded copy (its acknowledgement was lost with the stream): what
        // is left to send is the refinement.
        if (it->second.on_disk) {
          std::error_code ec;
          const auto size = fs::file_size(fileOf(it->first), ec);
          if (!ec) outbox_bytes -= std::min<std::size_t>(outbox_bytes, size);
          fs::remove(fileOf(it->first), ec);
          it->second.on_disk = false;
        }
        it->second.w.payload = std::move(it->second.full_payload);
        it->second.full_payload.clear();
        it->second.refinement = true;
        ++it;
      } else {
        forget(it++);
      }
    }
    live = reply.live();
    if (ended) *ended = reply.ended();
    return reply.live();
  }

  void run() {
    // During the run the server is retried for ever (the robot keeps mapping through outages);
    // drain() bounds the wait at the end. Attempts at most 2 s apart: the backlog starts to move
    // within seconds of the link coming back.
    RetryPolicy policy = link->policy;
    policy.unreachable_wait_s = 1e12;
    policy.max_attempts = 1 << 30;
    policy.max_backoff_s = std::min(policy.max_backoff_s, 2.0);
    Backoff backoff(
        policy,
        "live log of robot " + std::to_string(robot) + " to the server at " + link->far_end.address,
        &link->far_end);
    bool reconnected = false;
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(m);
        cv.wait(lock, [&] { return stop || !queue.empty(); });
        if (stop && queue.empty()) return;
        if (!refusal.empty()) return;
      }
      grpc::Status status;
      try {
        if (reconnected) askHeld(policy, nullptr);  // what arrived before the stream broke
        status = streamOnce();
      } catch (const ConfigError& e) {
        std::lock_guard<std::mutex> lock(m);
        refusal = e.what();
        cv.notify_all();
        return;
      } catch (const Error& e) {
        logger().warn("robot {}: live log: {}", robot, e.what());
        status = grpc::Status(grpc::StatusCode::UNAVAILABLE, e.what());
      }
      {
        std::lock_guard<std::mutex> lock(m);
        if (!refusal.empty()) {
          cv.notify_all();
          return;
        }
        if (stop && queue.empty()) return;
      }
      if (status.ok()) {
        backoff.reset();
        continue;
      }
      // CANCELLED: the watchdog cut a stream whose acknowledgements stopped; reconnect.
      if (!retryable(status) && status.error_code() != grpc::StatusCode::CANCELLED) {
        std::lock_guard<std::mutex> lock(m);
        refusal = describeStatus(status);
        cv.notify_all();
        return;
      }
      reconnected = true;
      {
        std::lock_guard<std::mutex> lock(m);
        catching_up = true;
      }
      try {
        const grpc::Status retry_as = status.error_code() == grpc::StatusCode::CANCELLED
                                          ? grpc::Status(grpc::StatusCode::UNAVAILABLE, "cut")
                                          : status;
        if (!backoff.retryAfter(retry_as)) backoff.reset();
      } catch (const ConfigError& e) {
        std::lock_guard<std::mutex> lock(m);
        refusal = e.what();
        cv.notify_all();
        return;
      }
    }
  }

  /// Cuts a stream whose acknowledgements stopped (a link held silent: no error would come).
  void watch() {
    std::unique_lock<std::mutex> lock(m);
    while (!stop || !queue.empty()) {
      cv.wait_for(lock, std::chrono::milliseconds(250));
      if (stop && !started) return;
      if (!refusal.empty()) return;
      if (call == nullptr || in_flight_bytes == 0) continue;
      const double allowed_s =
          10.0 +
          (o.max_upload_kbps > 0 ? static_cast<double>(in_flight_bytes) / rateBytesPerS() : 0.0);
      if (std::chrono::duration<double>(Clock::now() - last_ack).count() > allowed_s) {
        logger().warn("robot {}: no acknowledgement for {:.0f} s: reconnecting", robot, allowed_s);
        call->TryCancel();
        last_ack = Clock::now();
      }
    }
  }

  void writePoses(const fusion::GraphDelta& delta) {
    if (!pose.is_open()) return;
    try {
      applyDelta(replica, delta);
    } catch (const Error& e) {
      logger().warn("robot {}: live pose: {}", robot, e.what());
      return;
    }
    const fusion::RobotMap& graph = replica;
    Eigen::Isometry3d T_group_robot = Eigen::Isometry3d::Identity();
    {
      std::lock_guard<std::mutex> lock(m);
      if (frame) T_group_robot = frame->T_group_robot;
    }
    for (const fusion::FramePose& f : graph.frames) {
      if (f.timestamp_s <= last_pose_t || !graph.graph.hasNode({robot, f.keyframe})) continue;
      const Eigen::Isometry3d T =
          T_group_robot * graph.graph.node({robot, f.keyframe}).T_world_node * f.T_keyframe_camera;
      const Eigen::Quaterniond q(T.linear());
      pose << std::fixed << std::setprecision(6) << f.timestamp_s << ' ' << T.translation().x()
           << ' ' << T.translation().y() << ' ' << T.translation().z() << ' ' << q.x() << ' '
           << q.y() << ' ' << q.z() << ' ' << q.w() << '\n';
      last_pose_t = f.timestamp_s;
    }
    pose.flush();
  }
};

LogSender::LogSender(int robot, const fs::path& state_dir, LiveUploadOptions options,
                     std::unique_ptr<detail::LogSenderLink> link)
    : impl_(std::make_unique<Impl>()) {
  if (const std::string why = options.validate(); !why.empty())
    throw ConfigError("live upload: " + why);
  impl_->robot = robot;
  impl_->replica.robot_id = robot;
  impl_->o = std::move(options);
  impl_->link = std::move(link);
  if (!state_dir.empty()) {
    impl_->dir = state_dir / "log";
    std::error_code ec;
    fs::create_directories(impl_->dir, ec);
    if (ec)
      throw IoError(impl_->dir.string() + ": cannot create the log outbox (" + ec.message() + ")");
  }
  if (!impl_->o.shared_pose_file.empty()) {
    impl_->pose.open(impl_->o.shared_pose_file, std::ios::app);
    if (!impl_->pose)
      throw IoError(impl_->o.shared_pose_file.string() + ": cannot open for the live pose");
    impl_->pose << "# robot " << robot
                << ": live pose in the shared frame (timestamp tx ty tz qx qy qz qw)\n";
  }
}

LogSender::~LogSender() {
  {
    std::lock_guard<std::mutex> lock(impl_->m);
    impl_->stop = true;
    impl_->queue.clear();  // what is unsent stays on disk for the next process
    if (impl_->call) impl_->call->TryCancel();
  }
  impl_->cv.notify_all();
  if (impl_->thread.joinable()) impl_->thread.join();
  if (impl_->watchdog.joinable()) impl_->watchdog.join();
}

bool LogSender::start() {
  Impl& s = *impl_;
  // What a previous process left unsent.
  if (!s.dir.empty()) {
    std::lock_guard<std::mutex> lock(s.m);
    for (const auto& f : fs::directory_iterator(s.dir)) {
      if (f.path().extension() != ".entry") continue;
      pb::LogEntry m;
      if (!m.ParseFromString(readFile(f.path().string())) || m.robot() != s.robot ||
          crc32(m.payload()) != m.crc32()) {
        logger().warn("robot {}: {}: not a log entry of this robot; removed", s.robot,
                      f.path().string());
        std::error_code ec;
        fs::remove(f.path(), ec);
        continue;
      }
      Impl::Pending p;
      p.w = entryFromProto(m);
      p.on_disk = true;
      s.outbox_bytes += f.file_size();
      s.queue[p.w.seq] = std::move(p);
    }
    if (!s.queue.empty())
      logger().info("robot {}: {} log entries left unsent by a previous run", s.robot,
                    s.queue.size());
  }
  bool ended = false;
  const bool live = s.askHeld(s.link->policy, &ended);
  // The whole log on the server (a previous run finished it): nothing to send, whether or not
  // this server fuses live (one restarted only to serve the results does not).
  if (ended) return true;
  if (!live) {
    logger().warn(
        "robot {}: the server does not fuse live (its pipeline says fusion.mode: batch): the "
        "robot uploads at the end",
        s.robot);
    return false;
  }
  s.started = true;
  s.thread = std::thread([this] { impl_->run(); });
  s.watchdog = std::thread([this] { impl_->watch(); });
  return false;
}

void LogSender::add(const fusion::StreamEntry& entry) {
  Impl& s = *impl_;
  WireEntry w = s.lanes.encode(entry);
  w.made_unix_ns = unixNs();
  w.made_total = entry.seq + 1;
  if (entry.kind == fusion::StreamEntry::Kind::kGraph) s.writePoses(entry.delta);
  std::unique_lock<std::mutex> lock(s.m);
  ++s.rep.entries;
  if (!s.live || !s.started) return;
  if (w.seq < s.held_below || s.held.count(w.seq) || s.queue.count(w.seq)) {
    ++s.rep.skipped_held;  // a restarted agent makes again what the server (or its outbox) has
    return;
  }
  Impl::Pending p;
  if (!s.dir.empty()) {
    const std::string bytes = toProto(w, false).SerializeAsString();
    const double limit = s.o.max_outbox_mb * 1e6;
    if (w.isGraphLane() || s.o.max_outbox_mb <= 0 ||
        static_cast<double>(s.outbox_bytes + bytes.size()) <= limit) {
      lock.unlock();
      writeFileAtomically(s.fileOf(w.seq).string(), bytes);  // before it is sent
      lock.lock();
      p.on_disk = true;
      s.outbox_bytes += bytes.size();
      s.rep.outbox_peak_bytes = std::max(s.rep.outbox_peak_bytes, s.outbox_bytes);
    } else {
      if (s.rep.memory_only++ == 0)
        logger().warn(
            "robot {}: the outbox holds {:.0f} MB (--max-outbox-mb): keyframes beyond it are "
            "kept in memory only until sent",
            s.robot, 1e-6 * static_cast<double>(s.outbox_bytes));
    }
  }
  p.w = std::move(w);
  s.queue[p.w.seq] = std::move(p);
  lock.unlock();
  s.cv.notify_all();
}

void LogSender::drain(double unreachable_wait_s) {
  Impl& s = *impl_;
  std::unique_lock<std::mutex> lock(s.m);
  if (!s.started) return;
  s.stop = true;
  s.last_progress = Clock::now();
  s.cv.notify_all();
  for (;;) {
    if (!s.refusal.empty())
      throw InputError("robot " + std::to_string(s.robot) + ": live log: " + s.refusal);
    if (s.queue.empty()) break;
    s.cv.wait_for(lock, std::chrono::milliseconds(200));
    if (std::chrono::duration<double>(Clock::now() - s.last_progress).count() > unreachable_wait_s)
      throw UnavailableError("robot " + std::to_string(s.robot) +
                             ": live log: " + std::to_string(s.queue.size()) +
                             " entries still unacknowledged after " +
                             std::to_string(static_cast<int>(unreachable_wait_s)) +
                             " s without progress (they stay in the outbox)");
  }
  lock.unlock();
  if (s.thread.joinable()) s.thread.join();
  if (s.watchdog.joinable()) s.watchdog.join();
}

bool LogSender::serverIsLive() const {
  std::lock_guard<std::mutex> lock(impl_->m);
  return impl_->live;
}

LiveUploadReport LogSender::report() const {
  std::lock_guard<std::mutex> lock(impl_->m);
  return impl_->rep;
}

std::optional<SharedFrame> LogSender::frame() const {
  std::lock_guard<std::mutex> lock(impl_->m);
  return impl_->frame;
}

}  // namespace mapfuse::net
