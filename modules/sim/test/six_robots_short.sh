#!/usr/bin/env bash
# The six-robot hall (pipelines/sim_six_robots.yaml) on its convoy only, for the ctest
# sim.six_robots_short:
#   six_robots_short.sh MAPFUSE_BINARY SOURCE_DIR
# 60 frames per robot at 10 frames/s (the first 6 s: each robot reaches the places the robot
# ahead of it saw first). Checks that the fusion puts all six robots in one group, which needs the
# chain of links 1-2-3-4-5-6 (robots three apart never see each other), and bounds the joint ATE
# (measured 0.064 and 0.059 m on two builds, 11 links accepted each time).
# Exit 77 (ctest: skipped) without a display and without xvfb-run.
set -euo pipefail
BIN=${1:?mapfuse binary}
SRC=${2:?source dir}
MAX_ATE_M=${MAX_ATE_M:-0.08}
if [[ -z ${DISPLAY:-} ]]; then
  if command -v xvfb-run >/dev/null && [[ -z ${MAPFUSE_UNDER_XVFB:-} ]]; then
    MAPFUSE_UNDER_XVFB=1 exec xvfb-run -a "$0" "$@"
  fi
  echo "SKIP: the simulated pipeline needs an X server (xvfb-run)"
  exit 77
fi
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
"$BIN" run "$SRC/pipelines/sim_six_robots.yaml" --out "$W/out" --no-progress \
  --set simulate.frames=60 --set 'simulate.set=[camera.rate_hz=10]' \
  --set 'outputs.snapshots=[]' --set 'outputs.map={type: ""}'
python3 - "$W/out/report.json" "$MAX_ATE_M" <<'PY'
import json, sys
report = json.load(open(sys.argv[1]))
bound = float(sys.argv[2])
fusion = report["fusion"]
assert len(report["robots"]) == 6, len(report["robots"])
group = sorted(fusion["groups"][0]["robots"])
print("group1:", group, "links accepted:", fusion["links_accepted"])
assert fusion["merged"], "robots were not all merged: " + json.dumps(fusion.get("groups", ""))[:400]
assert group == [1, 2, 3, 4, 5, 6], group
ate = report["accuracy"]["group1"]["ate_joint"]["translation_m"]["rmse"]
print("joint ATE %.4f m (bound %.3f m)" % (ate, bound))
assert ate <= bound, "joint ATE %.4f m above %.3f m" % (ate, bound)
PY
