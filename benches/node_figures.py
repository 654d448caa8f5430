#!/usr/bin/env python3
"""node_figures.py — the ROS 2 node's figures, measured against a Cyclone DDS subscriber.

    .venv-interop/bin/python benches/node_figures.py [--duration 60] [--binary target/release/gearbox-sim]

Starts `gearbox-sim run --duration D` (defaults, real time, loopback only, its own ROS domain),
subscribes to every accelerometer topic with tests/interop/ros_peer.py (reliable reader) for
D - 8 s, and samples the node's CPU time and resident memory from /proc once a second. Prints
one JSON object:

- latency_ms: per topic p50 / p99 / max of (arrival at the Cyclone reader) - (the block's last
  sample due on the wall clock), from the peer;
- node: blocks published, deadline misses, dropped blocks, publish lateness p99 (the node's
  own report);
- cpu_percent: the node's CPU time over wall time (100 = one core), after the first 5 s;
- rss_mb: resident memory at 10 s, at the end, the maximum, and the least-squares slope in MB
  per minute after the first 10 s (flat memory: |slope| well under 1 MB/min).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
ACCEL = "accel/bearing1_radial,accel/bearing2_radial,accel/bearing3_radial,accel/bearing4_radial,accel/bearing1_axial"


def proc_sample(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    ticks = int(fields[11]) + int(fields[12])  # utime + stime
    rss_kb = 0
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                rss_kb = int(line.split()[1])
    return ticks / os.sysconf("SC_CLK_TCK"), rss_kb / 1024.0


def slope(points):
    if len(points) < 3:
        return None
    n = len(points)
    mx = sum(t for t, _ in points) / n
    my = sum(v for _, v in points) / n
    sxx = sum((t - mx) ** 2 for t, _ in points)
    sxy = sum((t - mx) * (v - my) for t, v in points)
    return sxy / sxx * 60.0 if sxx > 0 else None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=60.0, help="node run, simulated = wall seconds")
    ap.add_argument("--binary", default=os.path.join(ROOT, "target/release/gearbox-sim"))
    ap.add_argument("--domain", type=int, default=150)
    a = ap.parse_args()
    env = dict(os.environ, ROS_DOMAIN_ID=str(a.domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("CYCLONEDDS_URI", None)
    report = tempfile.NamedTemporaryFile(suffix=".json", delete=False).name
    node = subprocess.Popen([a.binary, "run", "--duration", str(a.duration), "--report-json", report],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    listen = max(a.duration - 8.0, 2.0)
    peer = subprocess.Popen([sys.executable, os.path.join(ROOT, "tests/interop/ros_peer.py"), "subscribe",
                             "--ns", "/", "--topics", ACCEL, "--duration", str(listen)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    samples = []
    while node.poll() is None:
        try:
            cpu, rss = proc_sample(node.pid)
            samples.append((time.monotonic() - t0, cpu, rss))
        except (FileNotFoundError, ProcessLookupError, IndexError):
            break
        time.sleep(1.0)
    peer_out, _ = peer.communicate()
    node_err = node.stderr.read()
    out = {"duration_s": a.duration, "binary": a.binary}
    try:
        sub = json.loads(peer_out)
        out["latency_ms"] = {t: v.get("latency_ms") for t, v in sub.get("topics", {}).items()}
        out["gaps"] = {t: v.get("gaps") for t, v in sub.get("topics", {}).items()}
    except json.JSONDecodeError:
        out["peer_error"] = peer_out[-500:]
    try:
        with open(report) as f:
            out["node"] = json.load(f)
    except (OSError, json.JSONDecodeError):
        out["node_error"] = node_err[-1000:]
    after = [s for s in samples if s[0] >= 5.0]
    if len(after) >= 2:
        out["cpu_percent"] = round(100.0 * (after[-1][1] - after[0][1]) / (after[-1][0] - after[0][0]), 1)
    steady = [(t, rss) for t, _, rss in samples if t >= 10.0]
    if steady:
        s = slope(steady)
        out["rss_mb"] = {"at_10s": round(steady[0][1], 1), "end": round(steady[-1][1], 1),
                         "max": round(max(r for _, r in steady), 1),
                         "slope_mb_per_min": None if s is None else round(s, 3)}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
