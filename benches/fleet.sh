#!/usr/bin/env bash
# The fleet figure of issue 12: the largest N for which N default gearboxes, run as one
# process (`gearbox-sim run --fleet`), keep real time for DURATION s with 0 deadline misses.
#
#   bash benches/fleet.sh [DURATION_S=60] [MAX_N=12]
#
# For N = 1, 2, … it writes a fleet of N default instances (/gb1 … /gbN), runs it for
# DURATION_S of simulated time at real time (the release binary, loopback only, ROS domain
# 201) and prints, per N: the deadline misses and dropped blocks summed over the instances, the
# least lead of a block over its deadline, the p99 publish lateness, the process's CPU
# (user + system ÷ wall, in cores) and the instances' least compute factor
# (`compute_realtime_factor`: simulated time per second of the simulation thread's block
# computing, wall clock, so it falls as the instances wait for the cores). It stops after the
# first N that misses a deadline.
set -euo pipefail
cd "$(dirname "$0")/.."
duration=${1:-60}
max_n=${2:-12}
cargo build --release --locked --quiet
bin="$PWD/target/release/gearbox-sim"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs); load before: $(cut -d' ' -f1-3 /proc/loadavg)"
printf '%3s %8s %8s %12s %14s %10s %14s\n' N misses dropped "least lead" "p99 lateness" "CPU cores" "least compute"
best=0
for n in $(seq 1 "$max_n"); do
  {
    echo "instances:"
    for i in $(seq 1 "$n"); do echo "  - namespace: /gb$i"; done
  } > "$work/fleet.yaml"
  # The child's user + system CPU and the wall time, written to $work/time.
  ROS_DOMAIN_ID=201 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST python3 -c '
import resource, subprocess, sys, time
t = time.monotonic()
rc = subprocess.call(sys.argv[2:], stderr=open(sys.argv[1] + "/log", "w"))
ru = resource.getrusage(resource.RUSAGE_CHILDREN)
open(sys.argv[1] + "/time", "w").write(f"{ru.ru_utime} {ru.ru_stime} {time.monotonic() - t}")
sys.exit(rc)' "$work" "$bin" run --fleet "$work/fleet.yaml" --duration "$duration" \
    --report-json "$work/r.json" || { cat "$work/log"; exit 1; }
  line=$(python3 - "$work/r.json" "$work/time" <<'EOF'
import json, sys
r = json.load(open(sys.argv[1]))
u, s, e = map(float, open(sys.argv[2]).read().split()[-3:])
inst = r["instances"]
lead = min(i["min_block_lead_s"] for i in inst)
p99 = max(i["publish_lateness_p99_s"] for i in inst)
compute = min(i["compute_realtime_factor"] for i in inst)
print(r["deadline_misses"], r["dropped_blocks"], f"{lead * 1e3:.1f} ms", f"{p99 * 1e3:.2f} ms", f"{(u + s) / e:.2f}", f"{compute:.2f}")
EOF
)
  read -r misses dropped lead lead_u p99 p99_u cpu compute <<< "$line"
  printf '%3s %8s %8s %12s %14s %10s %14s\n' "$n" "$misses" "$dropped" "$lead $lead_u" "$p99 $p99_u" "$cpu" "$compute"
  if [ "$misses" != "0" ] || [ "$dropped" != "0" ]; then break; fi
  best=$n
done
echo "largest N at real time for ${duration} s with 0 deadline misses: $best"
