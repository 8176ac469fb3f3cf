#!/usr/bin/env bash
# Distributed run on loopback (docs/distributed.md), used by the ctest net.distributed_script:
#   distributed.sh MAPFUSE_BINARY SOURCE_DIR [PIPELINE]
# 1. certificates for the server and robots 1..ROBOTS (default 2; set it to the pipeline's robot count);
# 2. `mapfuse serve` and one `mapfuse agent` per robot on ports picked free at run time, mutual
#    TLS, every robot a peer of every other; the server SIGKILLs itself after storing a few chunks
#    (fault injection) and is restarted on the same store; agent KILL_ROBOT (default 2) is
#    SIGKILLed while it runs (AGENT_KILL_AFTER_S, default 8 s; KILL_AT_ENTRIES=N: once the
#    server holds N of its entries) or, with AGENT_KILL_AT_CRASH=1, right after the server's
#    crash, and restarted on the same state folder;
# 3. that agent is started once more after everything is done, on a server restarted on the same
#    store: its upload is complete, so are its peers', and it must exit at once without running;
# 4. the fused outputs must match the embedded `mapfuse run` (trajectories within 1e-6 m, same map
#    point count) and the store must hold no chunk twice.
# FUSION_MODE=live (default; the pipeline's fusion.mode) streams every robot's log while it runs:
# the server fuses live, refreshes <out>/live/ and the agents learn their shared frame; the server
# is killed mid-stream (after CRASH_AFTER stored entries). FUSION_MODE=batch uploads at the end.
# KILL_FOR_GOOD=1: the agent is killed and never restarted; the server (--gone-after-s) fuses what
# it streamed, and the check is that its keyframes are in the fused map. SAME_GROUP=1: every robot
# must end in one group (the six-robot hall, joined through others).
# Exit 77 (ctest: skipped) when the 7-Scenes data is absent, or for a simulated pipeline without a
# display and without xvfb-run.
set -euo pipefail
BIN=${1:?mapfuse binary}
SRC=${2:?source dir}
PIPELINE=${3:-$SRC/test/net/kitchen_two_robots_short.yaml}
# shellcheck source=common.sh
source "$SRC/test/net/common.sh"
# A simulated pipeline renders its scene (VTK): without a display, run again under xvfb-run.
if grep -q "^simulate:" "$PIPELINE" && [[ -z ${DISPLAY:-} ]]; then
  if command -v xvfb-run >/dev/null && [[ -z ${MAPFUSE_UNDER_XVFB:-} ]]; then
    MAPFUSE_UNDER_XVFB=1 exec xvfb-run -a "$0" "$@"
  fi
  echo "SKIP: a simulated pipeline needs an X server (xvfb-run)"
  exit 77
fi
MODE=${FUSION_MODE:-live}
SET=(--set "fusion.mode=$MODE")
KILL_FOR_GOOD=${KILL_FOR_GOOD:-0}
ROBOTS=${ROBOTS:-2}
K=${KILL_ROBOT:-2}
if [[ $MODE == live ]]; then CRASH_AFTER=${CRASH_AFTER:-40}; else CRASH_AFTER=${CRASH_AFTER:-3}; fi
net_setup distributed "$ROBOTS"
log "work dir $W, $ROBOTS robots, ports server $PS, robots ${PORT[*]}; agent $K is the one killed"

start_server() {  # extra args
  "$BIN" serve --listen "127.0.0.1:$PS" --store "$W/store" --robots "$ROBOTS" --pipeline "$PIPELINE" \
    "${SET[@]}" --gone-after-s "${GONE_AFTER_S:-0}" \
    --out "$W/distributed" --exit-after-fuse $(tls server) "$@" >>"$W/server.log" 2>&1 &
  SERVER=$!
  PIDS+=("$SERVER")
}
SERVER_DONE=0
# Restarts the server on the same store when it has died (its fault injection); notes when it
# has fused and exited by itself (SERVER_DONE=1).
keep_server_up() {
  ((SERVER_DONE == 0)) || return 0
  kill -0 "$SERVER" 2>/dev/null && return 0
  if wait "$SERVER"; then SERVER_DONE=1; return 0; fi
  log "server exited ($(tail -n 1 "$W/server.log")); restarting on the same store"
  start_server
}
# A simulated pipeline: the embedded run renders the scene first; the agents read that rendering.
SIM_ARGS=()
if grep -q "^simulate:" "$PIPELINE"; then
  log "embedded run of the same pipeline (renders the scene)"
  "$BIN" run "$PIPELINE" "${SET[@]}" --out "$W/embedded" --no-progress >"$W/embedded.log" 2>&1
  SIM_ARGS=(--sim-dir "$W/embedded/sim")
fi
AGENT=()
start_agent() {  # robot
  "$BIN" agent "$PIPELINE" --robot "$1" --server "127.0.0.1:$PS" --listen "127.0.0.1:${PORT[$1]}" \
    --peers "$(peers_of "$1" "$ROBOTS")" --state "$W/state$1" "${SIM_ARGS[@]}" "${SET[@]}" \
    --peer-wait-s "${PEER_WAIT_S:-60}" $(tls "robot-$1") \
    >>"$W/agent$1.log" 2>&1 &
  AGENT[$1]=$!
  PIDS+=("$!")
}

# The server dies (SIGKILL, by itself) after storing CRASH_AFTER chunks (batch: of the first
# upload) or log entries (live: mid-stream, while both robots run).
start_server --crash-after-chunks "$CRASH_AFTER"
for ((r = 1; r <= ROBOTS; ++r)); do start_agent "$r"; done

# Agent K is killed and restarted on the same state folder: a few seconds into its run
# (AGENT_KILL_AFTER_S), or with AGENT_KILL_AT_CRASH=1 as soon as the server has crashed, i.e.
# while it waits for the server with its upload in its outbox when it was the one uploading. The
# restarted agent then sends that upload and runs again only to answer robot 1 (issue 9: that
# run sent its upload again after the server had fused and exited, and waited 300 s for it). On
# a fast machine the 8 s kill lands there too; the second mode reaches it on any machine.
if [[ $KILL_FOR_GOOD == 1 || -n ${KILL_AT_ENTRIES:-} ]]; then
  # Killed once the server holds a few of its entries (keyframes and graph changes): what it
  # streamed must still be fused.
  for _ in $(seq 1 3000); do
    n=$(python3 -c 'import sqlite3,sys; print(sqlite3.connect(sys.argv[1]).execute("SELECT COUNT(*) FROM entries WHERE robot = ?", (int(sys.argv[2]),)).fetchone()[0])' "$W/store/chunks.sqlite" "$K" 2>/dev/null || echo 0)
    ((n >= ${KILL_AT_ENTRIES:-8})) && break
    keep_server_up  # with many robots the server's crash comes before this robot's entries
    sleep 0.2
  done
elif [[ ${AGENT_KILL_AT_CRASH:-0} == 1 ]]; then
  for _ in $(seq 1 3000); do kill -0 "$SERVER" 2>/dev/null || break; sleep 0.2; done
else
  sleep "${AGENT_KILL_AFTER_S:-8}"
fi
kill -9 "${AGENT[K]}" 2>/dev/null && log "agent $K killed (SIGKILL) after ${SECONDS} s"
wait "${AGENT[K]}" 2>/dev/null || true
if [[ $KILL_FOR_GOOD == 1 ]]; then
  log "agent $K stays dead"
else
  start_agent "$K"
fi

# Restart the server whenever it is gone, until it has fused.
for _ in $(seq 1 1200); do
  keep_server_up
  ((SERVER_DONE == 0)) || break
  sleep 1
done
SERVER_DONE_AT=$SECONDS  # the server has fused and exited (--exit-after-fuse)
for ((r = 1; r <= ROBOTS; ++r)); do
  [[ $KILL_FOR_GOOD == 1 && $r == "$K" ]] && continue
  wait "${AGENT[r]}" || { log "agent $r failed"; show_log "$W/agent$r.log"; exit 1; }
done
# Agents leave once the final fusion is done: the server tells them it is finishing before it
# exits (issue 22: agent 1 once retried "unreachable" for its whole 10-minute linger).
LEFT_AFTER=$((SECONDS - SERVER_DONE_AT))
log "agents exited ${LEFT_AFTER} s after the server had fused and exited"
if ((LEFT_AFTER > 30)); then
  log "an agent lingered ${LEFT_AFTER} s for a server that had finished"; exit 1
fi
grep -q "refused\|error" "$W/server.log" && grep "refused\|error" "$W/server.log" | head -5 || true
# A process that crashed and was restarted (a server by the loop above) is a failure all the same.
for f in "$W"/server.log "$W"/agent*.log; do
  if grep -q "^mapfuse: fatal signal" "$f"; then log "$(basename "$f"): a crash"; show_log "$f"; exit 1; fi
done
[[ -f $W/distributed/report.json ]] || { log "no fused report"; show_log "$W/server.log"; exit 1; }
log "distributed run done after ${SECONDS} s"
if grep -q "only to answer" "$W/agent$K.log"; then
  log "restarted agent $K had its upload in its outbox and ran again only to answer its peers"
fi

if [[ $MODE == live && -f $W/distributed/live/report.json ]]; then
  log "live outputs: $(python3 -c 'import json,sys; r=json.load(open(sys.argv[1])); print("version", r["version"], "final", r["final"])' "$W/distributed/live/report.json")"
fi
# Agent K restarted when its upload is complete (the CI failure of issue 9: it ran its robot again
# and waited for robot 1, which had exited). The server (restarted, fusing only on request) holds
# both uploads: the agent must say so and exit 0 without running.
if [[ $KILL_FOR_GOOD != 1 ]]; then
"$BIN" serve --listen "127.0.0.1:$PS" --store "$W/store" --robots 0 --out "$W/again" $(tls server) \
  >>"$W/server_again.log" 2>&1 &
SERVER=$!
PIDS+=("$SERVER")
start_agent "$K"
for _ in $(seq 1 120); do kill -0 "${AGENT[K]}" 2>/dev/null || break; sleep 1; done
if kill -0 "${AGENT[K]}" 2>/dev/null; then
  log "agent $K, restarted after the end, still runs after 120 s"; tail -n 20 "$W/agent$K.log"; exit 1
fi
wait "${AGENT[K]}" || { log "agent $K, restarted after the end, failed"; tail -n 20 "$W/agent$K.log"; exit 1; }
tail -n 1 "$W/agent$K.log" | grep -q "not running again" ||
  { log "agent $K restarted after the end did not see its upload complete"; tail -n 5 "$W/agent$K.log"; exit 1; }
log "agent $K restarted after the end: $(tail -n 1 "$W/agent$K.log")"
kill "$SERVER" 2>/dev/null || true
wait "$SERVER" 2>/dev/null || true
fi

if [[ ${#SIM_ARGS[@]} -eq 0 ]]; then
  log "embedded run of the same pipeline"
  "$BIN" run "$PIPELINE" "${SET[@]}" --out "$W/embedded" --no-progress >"$W/embedded.log" 2>&1
fi

python3 - "$W" "$MODE" "$KILL_FOR_GOOD" "$ROBOTS" "$K" "${SAME_GROUP:-0}" <<'PY'
import json, sqlite3, sys, glob, os
w, mode, for_good = sys.argv[1], sys.argv[2], sys.argv[3] == "1"
n_robots, killed, same_group = int(sys.argv[4]), int(sys.argv[5]), sys.argv[6] == "1"
db = sqlite3.connect(os.path.join(w, "store", "chunks.sqlite"))
re, rd = (json.load(open(os.path.join(w, d, "report.json"))) for d in ("embedded", "distributed"))
def ate(r):
    return r["accuracy"]["group1"]["ate_joint"]["translation_m"]["rmse"]
if mode == "live":
    dup = db.execute("SELECT COUNT(*) FROM (SELECT 1 FROM entries GROUP BY robot, seq HAVING COUNT(*) > 1)").fetchone()[0]
    logs = db.execute("SELECT robot, COUNT(*), SUM(kind = 0), MAX(kind = 2) FROM entries GROUP BY robot").fetchall()
    print("[check] store logs (robot, entries, keyframes, ended):", logs, "duplicate rows:", dup)
    assert dup == 0, "duplicate entries in the store"
    assert len(logs) == n_robots
    for robot in range(1, n_robots + 1):
        a = json.load(open(os.path.join(w, "state%d" % robot, "agent_report.json"))) if os.path.exists(os.path.join(w, "state%d" % robot, "agent_report.json")) else None
        if a and "live_upload" in a:
            lu = a["live_upload"]
            print("[check] agent %d: %d entries, %d acknowledged in its last run, shared frame %s" % (
                robot, lu["entries"], lu["acknowledged"], lu.get("shared_frame", {}).get("members")))
        poses = os.path.join(w, "state%d" % robot, "shared_pose.tum")
        n = sum(1 for l in open(poses) if l.strip() and not l.startswith("#")) if os.path.exists(poses) else 0
        print("[check] agent %d: %d live poses in the shared frame" % (robot, n))
        assert n > 0 or (for_good and robot == killed), "no live pose written"
    if for_good:
        kf2 = [l for l in logs if l[0] == killed][0][2]
        print("[check] robot %d (killed for good) streamed %d keyframes; ended: %d" % (killed, kf2, [l for l in logs if l[0] == killed][0][3]))
        assert kf2 > 0
        t2 = os.path.join(w, "distributed", "trajectory_robot%d.txt" % killed)
        n2 = sum(1 for l in open(t2) if l.strip() and not l.startswith("#")) if os.path.exists(t2) else 0
        groups = rd["fusion"]["groups"]
        print("[check] robot %d's fused trajectory: %d poses; groups %s" % (killed, n2, [g["robots"] for g in groups]))
        assert n2 > 0, "the killed robot's streamed frames are not in the fused result"
        assert any(killed in g["robots"] for g in groups), "the killed robot is not in the fusion"
        print("[check] OK: robot %d's streamed log is fused (map of %d points)" % (killed, rd["map"]["points"]))
        sys.exit(0)
    # Not for a robot killed for good: it may have streamed too little to be linked (no group1).
    print("[check] joint ATE embedded live %.4f m, distributed live %.4f m" % (ate(re), ate(rd)))
    assert abs(ate(re) - ate(rd)) <= 0.002, "live distributed ATE differs from the embedded live run by more than 2 mm"
else:
  dup = db.execute("SELECT COUNT(*) FROM (SELECT 1 FROM chunks GROUP BY robot, upload, seq HAVING COUNT(*) > 1)").fetchone()[0]
  uploads = db.execute("SELECT robot, upload, COUNT(*), MAX(total) FROM chunks GROUP BY robot, upload").fetchall()
  print("[check] store uploads:", uploads, "duplicate rows:", dup)
  assert dup == 0, "duplicate chunks in the store"
  assert all(n == t for _, _, n, t in uploads), "incomplete upload"
  assert len({r for r, *_ in uploads}) == n_robots
if same_group:
    for name, r in (("embedded", re), ("distributed", rd)):
        groups = [sorted(g["robots"]) for g in r["fusion"]["groups"]]
        print("[check] %s groups: %s" % (name, groups))
        assert groups == [list(range(1, n_robots + 1))], name + ": the robots are not all in one group"

def traj(path):
    rows = {}
    for line in open(path):
        if line.startswith("#") or not line.strip(): continue
        v = [float(x) for x in line.split()]
        rows[v[0]] = v[1:4]
    return rows
worst = 0.0
for f in sorted(glob.glob(os.path.join(w, "embedded", "trajectory_*.txt"))):
    a, b = traj(f), traj(os.path.join(w, "distributed", os.path.basename(f)))
    assert a.keys() == b.keys(), f + ": different timestamps"
    for t in a:
        worst = max(worst, max(abs(x - y) for x, y in zip(a[t], b[t])))
print("[check] largest trajectory difference embedded vs distributed: %.3g m" % worst)
# Live: the final fusion starts from scratch, so the same logs give the same poses; but a robot
# restarted mid-run runs again and its link requests may meet its peers at other times (other
# link-nodes, as on a real network), so the criterion is the ATE.
if mode == "batch":
    assert worst <= 1e-6, "trajectories differ"
pe, pd = re["map"]["points"], rd["map"]["points"]
print("[check] map points embedded %d, distributed %d" % (pe, pd))
if mode == "batch":
    assert pe == pd, "map point counts differ"
for r in rd["network"]["robots"]:
    if mode == "live":
        print("[check] robot %d: %d log entries, %d keyframes, %d bytes" % (r["robot"], r["log_entries"], r["keyframes"], r["log_bytes"]))
    else:
        print("[check] robot %d: %d keyframes, %.0f bytes per keyframe, decode %.2f ms, upload %d bytes"
              % (r["robot"], r["keyframes"], r["bytes_per_keyframe"], r["decode_cpu_ms_per_keyframe"], r["upload_bytes"]))
PY
log "OK after ${SECONDS} s"
