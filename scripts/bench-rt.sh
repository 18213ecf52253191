#!/usr/bin/env bash
# Side-by-side real-time benchmarks on this machine, in one sitting:
#   1. cyclictest (Debian rt-tests) at the same priority and period: the machine's floor;
#   2. robot-server bench-loop: our 1 ms loop with the mock backend;
#   3. robot-server bench-rtt: command -> applied round trip over loopback.
# Usage: scripts/bench-rt.sh [SECONDS] [PRIORITY]   (needs root or LimitRTPRIO for SCHED_FIFO)
# Prints one JSON object per benchmark; the last line holds all three.
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-60}"
prio="${2:-80}"
command -v cyclictest >/dev/null || { echo "cyclictest not found: apt-get install rt-tests" >&2; exit 1; }
cargo build --release -q -p robot-server
bin=target/release/robot-server

hist=$(mktemp)
cyclictest -m -p "$prio" -i 1000 -D "$secs" -q -h 20000 > "$hist"
cyc=$(python3 - "$hist" <<'PY'
import json, sys
counts, mx = {}, 0
for line in open(sys.argv[1]):
    if line.startswith('#'):
        if 'Max Latencies' in line:
            mx = int(line.split(':')[1].split()[0])
        continue
    parts = line.split()
    if len(parts) >= 2 and parts[0].isdigit():
        counts[int(parts[0])] = int(parts[1])
total = sum(counts.values())
def q(p):
    rank, seen = max(1, int(-(-p * total // 1))), 0
    for us in sorted(counts):
        seen += counts[us]
        if seen >= rank:
            return us
    return mx
print(json.dumps({"samples": total, "p50_us": q(0.5), "p99_us": q(0.99), "p999_us": q(0.999), "max_us": mx}))
PY
)
rm -f "$hist"
echo "cyclictest: $cyc"
loop=$("$bin" bench-loop --seconds "$secs" --priority "$prio" 2>/dev/null | tail -n 1)
echo "bench-loop: $loop"
rtt=$("$bin" bench-rtt --seconds "$secs" --priority "$prio" --relay-priority "$((prio > 10 ? prio - 10 : 0))" 2>/dev/null | tail -n 1)
echo "bench-rtt:  $rtt"
echo "{\"seconds\": $secs, \"priority\": $prio, \"cyclictest\": $cyc, \"bench_loop\": $loop, \"bench_rtt\": $rtt}"
