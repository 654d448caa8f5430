#!/usr/bin/env bash
# Issue 12's compute figures in one command, each against its target:
#
#   bash benches/headroom.sh [RUNS=3] [NODE_DURATION_S=20]
#
# - the RK4 step and one right-hand-side evaluation (criterion medians of `benches/dynamics.rs`,
#   and its interleaved rounds: healthy, bearing spall, every fault, worn);
# - the node's compute factor at the defaults, recorder off and on: `gearbox-sim run --set
#   realtime_factor=0 --duration NODE_DURATION_S`, simulated_s / wall_s of --report-json, RUNS
#   runs each, alternately (median, and every run);
# - for comparison, the simulation thread's own compute factor (`compute_realtime_factor` of
#   --report-json) in one run paced at real time (the defaults), NODE_DURATION_S long;
# - the model real-time factor of `simulate --no-bag --no-lyapunov --duration 3`
#   (`realtime_factor` in summary.json), RUNS runs (median, and every run).
#
# Release binaries, loopback only (ROS domain 202), scratch in a temporary folder. Run it on a
# quiet machine: the figures are ratios of wall time (docs/performance.md says how they were
# taken and what the targets need). The fleet figure has its own script, benches/fleet.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-3}
node_s=${2:-20}
cargo build --release --locked --quiet
cargo bench --no-default-features --bench dynamics --no-run --quiet 2>/dev/null
bin="$PWD/target/release/gearbox-sim"
bench=$(ls -t target/release/deps/dynamics-* | grep -v '\.d$' | head -1)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs); load before: $(cut -d' ' -f1-3 /proc/loadavg); commit $(git rev-parse --short HEAD)"

"$bench" --bench '^rhs$|^rk4_step$' --measurement-time 3 --warm-up-time 1 --noplot \
  > "$work/criterion.txt" 2>&1
python3 - "$work/criterion.txt" <<'EOF'
import re, sys
text = open(sys.argv[1]).read()
for name in ("rhs", "rk4_step"):
    m = re.search(r"^" + name + r"\s+time:\s+\[\S+ \S+ (\S+) (\S+)", text, re.M)
    if not m:
        sys.exit(f"no criterion median for {name} in the bench's output:\n{text}")
    target = " (target <= 1.0 us; limit kernel 0.83 us)" if name == "rk4_step" else ""
    print(f"criterion median {name}: {m.group(1)} {m.group(2)}{target}")
for line in text.splitlines():
    if line.startswith("interleaved"):
        print(line)
EOF

export ROS_DOMAIN_ID=202 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
for i in $(seq 1 "$runs"); do
  for rec in false true; do
    (cd "$work" && "$bin" run --set realtime_factor=0 --set record="$rec" --duration "$node_s" \
      --report-json "$work/node-$rec-$i.json" > "$work/node.log" 2>&1) \
      || { cat "$work/node.log"; exit 1; }
    rm -rf "$work/bags"
  done
done
(cd "$work" && "$bin" run --duration "$node_s" --report-json "$work/node-paced.json" \
  > "$work/node.log" 2>&1) || { cat "$work/node.log"; exit 1; }
for i in $(seq 1 "$runs"); do
  "$bin" simulate --no-bag --no-lyapunov --duration 3 --out "$work/sim-$i" > "$work/sim.log" 2>&1 \
    || { cat "$work/sim.log"; exit 1; }
done
python3 - "$work" "$runs" <<'EOF'
import json, statistics, sys
work, runs = sys.argv[1], int(sys.argv[2])
def show(label, values, target):
    med = statistics.median(values)
    ok = "met" if med >= target else "not reached"
    runs = ", ".join(f"{v:.2f}" for v in values)
    print(f"{label}: median {med:.2f} ({runs}); target >= {target:g}: {ok}")
for rec, label in (("false", "recorder off"), ("true", "recorder on")):
    factors, misses = [], 0
    for i in range(1, runs + 1):
        r = json.load(open(f"{work}/node-{rec}-{i}.json"))
        factors.append(r["simulated_s"] / r["wall_s"])
        misses += r.get("deadline_misses", 0)
    show(f"node compute factor, {label} ({misses} deadline misses)", factors, 5)
r = json.load(open(f"{work}/node-paced.json"))
print(f"simulation thread's compute factor paced at real time: {r['compute_realtime_factor']:.2f} "
      f"(unpaced runs above: simulated_s / wall_s; {r['deadline_misses']} deadline misses)")
rtf = [json.load(open(f"{work}/sim-{i}/summary.json"))["realtime_factor"] for i in range(1, runs + 1)]
show("simulate --no-bag --no-lyapunov model RTF", rtf, 8)
EOF
