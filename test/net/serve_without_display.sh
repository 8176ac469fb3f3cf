#!/usr/bin/env bash
# A real `mapfuse serve` on a machine without a display (DISPLAY unset, no Xvfb on its PATH) with a
# pipeline that lists snapshots (issue 27), used by the ctest net.serve_without_display:
#   serve_without_display.sh MAPFUSE_BINARY SOURCE_DIR
# The server says at start-up that the snapshots will fail; two agents stream their logs; the
# server fuses and writes every other output (map, trajectories, graphs, report.json), lists the
# snapshots under outputs_failed with the reason; a `mapfuse download --wait-s 600` started before
# the fusion returns within seconds of it with the files and the failure (exit 1), never waiting
# out its 600 s. Exit 77 (skipped) without the 7-Scenes data.
set -euo pipefail
BIN=${1:?mapfuse binary}
SRC=${2:?source dir}
PIPELINE=$SRC/test/net/kitchen_tiny_snapshots.yaml
# shellcheck source=common.sh
source "$SRC/test/net/common.sh"
net_setup serve_without_display
mkdir -p "$W/empty-path"

# No display and no Xvfb to start: DISPLAY unset, PATH with nothing on it.
env -u DISPLAY PATH="$W/empty-path" "$BIN" serve --listen "127.0.0.1:$PS" --store "$W/store" \
  --robots 2 --pipeline "$PIPELINE" --out "$W/out" --exit-after-fuse --exit-grace-s 20 $(tls server) \
  >"$W/server.log" 2>&1 &
SERVER=$!
PIDS+=("$SERVER")
for _ in $(seq 1 100); do grep -q "listening on port" "$W/server.log" && break; sleep 0.2; done
grep -q "snapshots cannot be rendered" "$W/server.log" ||
  { log "the server did not warn about the snapshots at start-up"; cat "$W/server.log"; exit 1; }
log "server warned at start-up: $(grep -o 'snapshots cannot be rendered[^:]*' "$W/server.log" | head -1)"

"$BIN" download --server "127.0.0.1:$PS" --out "$W/results" --wait-s 600 $(tls robot-1) \
  >"$W/download.log" 2>&1 &
DOWNLOAD=$!
PIDS+=("$DOWNLOAD")
for r in 1 2; do
  if [[ $r == 1 ]]; then own=$P1 peer=2 peer_port=$P2; else own=$P2 peer=1 peer_port=$P1; fi
  "$BIN" agent "$PIPELINE" --robot $r --server "127.0.0.1:$PS" --listen "127.0.0.1:$own" \
    --peers "$peer=127.0.0.1:$peer_port" --state "$W/state$r" $(tls robot-$r) >"$W/agent$r.log" 2>&1 &
  PIDS+=("$!")
done

for _ in $(seq 1 1200); do grep -q "fusion done\|fusion failed" "$W/server.log" && break; sleep 0.5; done
FUSED_AT=$SECONDS
grep -q "fusion done" "$W/server.log" || { log "no fusion"; tail -n 30 "$W/server.log"; exit 1; }
log "server: $(grep -o 'fusion done.*' "$W/server.log")"
rc=0
for _ in $(seq 1 60); do kill -0 "$DOWNLOAD" 2>/dev/null || break; sleep 0.5; done
if kill -0 "$DOWNLOAD" 2>/dev/null; then
  log "download still waiting 30 s after the fusion"; cat "$W/download.log"; exit 1
fi
wait "$DOWNLOAD" || rc=$?
log "download returned $((SECONDS - FUSED_AT)) s after the fusion, exit code $rc"
cat "$W/download.log"
[[ $rc == 1 ]] || { log "download should exit 1 for a partial fusion"; exit 1; }
grep -q "snapshot" "$W/download.log" || { log "download did not name the failed snapshots"; exit 1; }
python3 - "$W" <<'PY'
import json, os, sys
w = sys.argv[1]
r = json.load(open(os.path.join(w, "results", "report.json")))
failed = r.get("outputs_failed", {})
print("[check] outputs_failed:", failed)
assert any("snapshot" in k or "top" in k for k in failed), "the snapshot failure is not in report.json"
got = set(os.listdir(os.path.join(w, "results")))
print("[check] downloaded:", sorted(got))
for must in ("report.json", "map.ply"):
    assert must in got, must + " not downloaded"
assert any(f.startswith("trajectory_") for f in got), "no trajectory downloaded"
assert not any(f.endswith(".png") and "top" in f for f in got), "a snapshot appeared without a display"
PY
log "OK after ${SECONDS} s"
