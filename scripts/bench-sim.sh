#!/usr/bin/env bash
# Stepping speed of the simulated HOAP-2 beside MuJoCo, same MJCF, same machine, same sitting.
# Usage: scripts/bench-sim.sh [SECONDS]   (needs `pip install mujoco` for the anchor)
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-10}"
cargo build --release -q -p sim-backend --bin sim-bench
ours=$(target/release/sim-bench --seconds "$secs" | tail -n 1)
echo "sim-bench: $ours"
if python3 -c "import mujoco" 2>/dev/null; then
  theirs=$(python3 scripts/mujoco/hoap2_mujoco.py bench --seconds "$secs" | tail -n 1)
else
  theirs='null'
  echo "mujoco not installed (pip install mujoco): no anchor" >&2
fi
echo "mujoco:    $theirs"
python3 - "$ours" "$theirs" <<'PY'
import json, sys
ours, theirs = json.loads(sys.argv[1]), json.loads(sys.argv[2])
ratio = ours["steps_per_s"] / theirs["steps_per_s"] if theirs else None
print(json.dumps({"ours": ours, "mujoco": theirs, "ratio_ours_over_mujoco": ratio}))
PY
