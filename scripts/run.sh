#!/usr/bin/env bash
# The main job: the balanced walk. Builds both binaries, starts robot-server with its built-in
# default configuration (the simulated HOAP-2, rapier, on 127.0.0.1:7200), and walks the shipped
# PCPG gait (config/hoap2/gait.json) with the shipped balance policy
# (config/hoap2/balance-policy.bin) at 150% over TCP for 160 s, the thesis's episode cap. The
# controller's report (time walked, distance, fall, command cadence) is the last line.
#
# Usage: scripts/run.sh [SECONDS]            the balanced walk (default 160 s)
#        scripts/run.sh --open-loop [SPEED]  the vendor walk played open loop instead (default 1.5)
set -euo pipefail
cd "$(dirname "$0")/.."
mode=walk
if [ "${1:-}" = "--open-loop" ]; then
  mode=open-loop
  shift
fi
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
if [ "$mode" = walk ]; then
  seconds="${1:-160}"
  echo "robot-server is up on $addr (log: target/robot-server.log); walking the shipped gait and policy at 150% for ${seconds} s" >&2
  target/release/controller walk --server "$addr" --speed 1.5 --seconds "$seconds"
else
  speed="${1:-1.5}"
  echo "robot-server is up on $addr (log: target/robot-server.log); playing config/hoap2/walk.csv open loop at ${speed}x" >&2
  target/release/controller play config/hoap2/walk.csv --speed "$speed" --server "$addr"
fi
