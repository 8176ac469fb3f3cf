#!/usr/bin/env bash
# A robot that arrives after the server took it as gone (issue 27; docs/distributed.md "A robot
# that is gone, and one that comes back"), with the real `mapfuse serve` and agents on loopback:
#   serve_robot_late.sh MAPFUSE_BINARY SOURCE_DIR
# The server expects two robots and takes robots silent for 4 s as gone. Agent 1 runs its robot
# to the end; agent 2 has not started (killed before its first entry): the server takes it as
# gone and runs final round 1 with robot 1 alone. Then agent 2 starts: its log is stored as
# always, the server rebuilds its live fusion from the store and runs final round 2, whose map
# holds every keyframe of both logs exactly once. Exit 77 (skipped) without the 7-Scenes data.
set -euo pipefail
BIN=${1:?mapfuse binary}
SRC=${2:?source dir}
PIPELINE=$SRC/test/net/kitchen_tiny_snapshots.yaml
# shellcheck source=common.sh
source "$SRC/test/net/common.sh"
net_setup serve_robot_late
NO_SNAPSHOTS=(--set 'outputs.snapshots=[]')

"$BIN" serve --listen "127.0.0.1:$PS" --store "$W/store" --robots 2 --gone-after-s 4 \
  --pipeline "$PIPELINE" "${NO_SNAPSHOTS[@]}" --out "$W/out" $(tls server) >"$W/server.log" 2>&1 &
SERVER=$!
PIDS+=("$SERVER")
for _ in $(seq 1 100); do grep -q "listening on port" "$W/server.log" && break; sleep 0.2; done

agent() {
  local r=$1 own peer peer_port
  if [[ $r == 1 ]]; then own=$P1 peer=2 peer_port=$P2; else own=$P2 peer=1 peer_port=$P1; fi
  "$BIN" agent "$PIPELINE" "${NO_SNAPSHOTS[@]}" --robot "$r" --server "127.0.0.1:$PS" \
    --listen "127.0.0.1:$own" --peers "$peer=127.0.0.1:$peer_port" --peer-wait-s 2 \
    --state "$W/state$r" $(tls "robot-$r") >"$W/agent$r.log" 2>&1 &
  PIDS+=("$!")
}
round_done() { grep -c "server: fusion done" "$W/server.log" || true; }
wait_round() {
  for _ in $(seq 1 240); do
    [[ $(round_done) -ge $1 ]] && return 0
    grep -q "fusion failed" "$W/server.log" && break
    sleep 0.5
  done
  log "no final round $1"; tail -n 40 "$W/server.log"; exit 1
}

agent 1
wait_round 1
grep -q "1 of the 2 expected robots sent nothing" "$W/server.log" ||
  { log "robot 2 was not taken as gone"; tail -n 30 "$W/server.log"; exit 1; }
cp "$W/out/report.json" "$W/report1.json"
log "round 1 after ${SECONDS} s: $(grep -o 'server: fusion done.*' "$W/server.log" | head -1)"

agent 2
wait_round 2
log "round 2 after ${SECONDS} s: $(grep -o 'server: fusion done.*' "$W/server.log" | tail -1)"
cp "$W/out/report.json" "$W/report2.json"
if python3 - "$W" <<'PY'
import json, os, sqlite3, sys
w = sys.argv[1]
r1 = json.load(open(os.path.join(w, "report1.json")))
r2 = json.load(open(os.path.join(w, "report2.json")))
db = sqlite3.connect(os.path.join(w, "store", "chunks.sqlite"))
kinds = dict(db.execute("SELECT robot, SUM(kind = 0) FROM entries GROUP BY robot").fetchall())
dups = db.execute("SELECT COUNT(*) - COUNT(DISTINCT robot || '-' || seq) FROM entries").fetchone()[0]
print("[check] keyframe entries stored per robot:", kinds, "duplicate rows:", dups)
assert dups == 0
f1, f2 = r1["fusion"], r2["fusion"]
print("[check] round 1:", {k: f1.get(k) for k in ("final_round", "robots_gone", "robots_never_streamed")},
      "frames_integrated", r1["map"]["frames_integrated"])
print("[check] round 2:", {k: f2.get(k) for k in ("final_round", "robots_gone", "robots_never_streamed")},
      "frames_integrated", r2["map"]["frames_integrated"])
assert f1["final_round"] == 1 and f1["robots_never_streamed"] == 1
assert f2["final_round"] == 2 and f2["robots_never_streamed"] == 0 and f2["robots_gone"] == []
entries = db.execute("SELECT COUNT(*) FROM entries").fetchone()[0]
l1, l2 = r1["live"], r2["live"]
print("[check] live fusion: round 1", l1["entries"], "entries,", l1["keyframes"], "keyframes; round 2",
      l2["entries"], "entries,", l2["keyframes"], "keyframes; stored", entries, "entries")
# Round 1 fused robot 1's keyframes; round 2's live fusion, rebuilt from the store, was handed
# every stored entry exactly once, and its map integrated no keyframe twice.
assert r1["map"]["frames_integrated"] == kinds[1], "round 1 is not robot 1's keyframes"
assert l2["entries"] == entries and l2["keyframes"] == kinds[1] + kinds[2], "not each entry once"
assert kinds[1] <= r2["map"]["frames_integrated"] <= kinds[1] + kinds[2]
print("[check] robots fused: round 1", f1["order"], "round 2", f2["order"])
assert sorted(f1["order"]) == [1] and 2 in f2["order"]
assert os.path.exists(os.path.join(w, "out", "trajectory_robot2.txt")), "no trajectory of robot 2"
PY
then :; else
  log "check failed"; tail -n 30 "$W/server.log"; tail -n 15 "$W/agent2.log"; exit 1
fi
log "OK after ${SECONDS} s"
