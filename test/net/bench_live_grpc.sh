#!/usr/bin/env bash
# `mapfuse bench live --transport grpc` on a short pipeline, used by the ctest bench.live_grpc_short:
#   bench_live_grpc.sh MAPFUSE_BINARY SOURCE_DIR [PIPELINE]
# The benchmark starts `mapfuse serve` and one `mapfuse agent` per robot as processes on loopback
# with mutual TLS and reads the server's live report. Checked: it ran over gRPC and produced the
# figures (latency parts, CPU, bytes, per-robot frames), not their values (speed is the
# benchmark's business, not a test's). Exit 77 (skipped) without the 7-Scenes data.
set -euo pipefail
BIN=${1:?mapfuse binary}
SRC=${2:?source dir}
PIPELINE=${3:-$SRC/test/net/kitchen_two_robots_short.yaml}
# shellcheck source=common.sh
source "$SRC/test/net/common.sh"
require_data
W=$(mktemp -d "${TMPDIR:-/tmp}/mapfuse-bench-live-XXXXXX")
trap '[[ ${KEEP:-0} == 1 ]] || rm -rf "$W"' EXIT
if ! "$BIN" bench live "$PIPELINE" --transport grpc --speed 1 --out "$W/out" --json "$W/b.json" \
  >"$W/bench.log" 2>&1; then
  tail -n 30 "$W/bench.log"
  for f in "$W"/out/net/*.log; do echo "== $f"; tail -n 15 "$f"; done
  exit 1
fi
cat "$W/bench.log" | grep -v '^\[' || true
python3 - "$W/b.json" "$W/out" <<'PY'
import json, os, sys
j = json.load(open(sys.argv[1]))
out = sys.argv[2]
def need(cond, what):
    if not cond:
        print("bench_live_grpc: " + what); sys.exit(1)
need(j["transport"] == "grpc", "not run over grpc")
need(j["robots"] == 2 and len(j["per_robot"]) == 2, "two robots expected")
need(j["keyframes"] > 0, "no keyframe reached the server")
lat = j["latency_in_group_ms"]
need(lat["count"] + j["latency_before_first_link_ms"]["count"] == j["latency_parts_ms"]["round"]["count"],
     "in-group and before-link keyframes should be every keyframe measured")
need(lat["count"] > 0 and lat["p95_ms"] > 0, "no in-group latency")
for key in ("arrival", "queue", "round", "in_group_server_cpu"):
    need(j["latency_parts_ms"][key]["count"] > 0, "no latency part " + key)
need(j["server_cpu_ms_per_keyframe"] > 0, "no server CPU")
need(j["bytes_per_keyframe"] > 0, "no bytes per keyframe")
need(all(r["frames_read"] > 0 for r in j["per_robot"]), "a robot read no frame")
need(j["ate_joint_rmse_m"] > 0, "no final joint ATE")
# The figures are the server's own: its live folder, written by `mapfuse serve`.
live = json.load(open(os.path.join(out, "live", "report.json")))
need(live["final"] and live["live"]["keyframes"] == j["keyframes"], "figures not from the server's live report")
need(os.path.isfile(os.path.join(out, "net", "certs", "ca.pem")), "no certificates: not mutual TLS")
print("bench_live_grpc: ok")
PY
