#!/usr/bin/env bash
# The main job: the vendor walk, played by the controller over TCP to robot-server, which drives
# the simulated HOAP-2 (the built-in default configuration) in real time. Prints the
# controller's report (steps walked, distance, any fall) as its last line.
#
# Usage: scripts/run.sh [SPEED]      (1.0 = the recorded speed; the thesis walked at 1.5)
set -euo pipefail
cd "$(dirname "$0")/.."
speed="${1:-1.0}"
addr="127.0.0.1:7200"
cargo build --release -q -p robot-server -p controller
target/release/robot-server --listen "$addr" > target/robot-server.log 2>&1 &
server=$!
trap 'kill $server 2>/dev/null; wait $server 2>/dev/null || true' EXIT
for _ in $(seq 1 300); do
  if ! kill -0 "$server" 2>/dev/null; then
    echo "robot-server exited; see target/robot-server.log:" >&2
    tail -n 20 target/robot-server.log >&2
    exit 1
  fi
  (exec 3<>"/dev/tcp/${addr%:*}/${addr#*:}") 2>/dev/null && break
  sleep 0.1
done
echo "robot-server is up on $addr (log: target/robot-server.log); playing config/hoap2/walk.csv at ${speed}x" >&2
target/release/controller play config/hoap2/walk.csv --speed "$speed" --server "$addr"
