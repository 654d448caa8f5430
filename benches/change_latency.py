#!/usr/bin/env python3
"""change_latency.py — how long a live parameter change takes to show in the node's stream.

    .venv-interop/bin/python benches/change_latency.py [--sets 4] [--binary target/release/gearbox-sim]

Starts `gearbox-sim run` (defaults, real time, loopback only, its own ROS domain), subscribes to
`state` (gearbox_msgs/GearboxState, one per block) with tests/interop/ros_peer.py, and sets
`speed_rpm` through the parameter services every 4 s, alternating 5000 and 5818 r/min. For
each set, the latency is the header stamp of the first state whose mesh frequency (z1 times the
driven pinion speed, which ramps at 500 r/min/s) has left the one before the set minus the wall-clock time the answered request was written (the peer's `sent_epoch_s`). The
node's stamps are the wall clock at the block's end, so the latency is the simulation's
lookahead over the wall clock when the change arrived, plus up to one block.
Prints one JSON object: every set's latency and the node's own report.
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
PEER = os.path.join(ROOT, "tests", "interop", "ros_peer.py")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sets", type=int, default=4, help="speed sets, 4 s apart")
    ap.add_argument("--binary", default=os.path.join(ROOT, "target/release/gearbox-sim"))
    ap.add_argument("--domain", type=int, default=152)
    a = ap.parse_args()

    env = dict(os.environ, ROS_DOMAIN_ID=str(a.domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("CYCLONEDDS_URI", None)
    listen_s = 6.0 + 4.0 * a.sets
    run_s = listen_s + 8.0
    work = tempfile.mkdtemp(prefix="change-latency-")
    report = os.path.join(work, "report.json")
    node = subprocess.Popen(
        [a.binary, "run", "--duration", str(run_s), "--report-json", report],
        env=env, stdout=subprocess.DEVNULL, stderr=open(os.path.join(work, "node.log"), "w"))
    listener = subprocess.Popen(
        [sys.executable, PEER, "subscribe", "--ns", "/", "--topics", "state",
         "--duration", str(listen_s), "--max-points", "100000"],
        env=env, stdout=subprocess.PIPE, text=True)
    time.sleep(5.0)
    sets = []
    for i in range(a.sets):
        rpm = 5000.0 if i % 2 == 0 else 5818.0
        out = subprocess.run(
            [sys.executable, PEER, "params", "--node", "/gearbox_sim", "--require-success",
             "set", f"speed_rpm={rpm}:double"],
            env=env, capture_output=True, text=True)
        if out.returncode != 0:
            sys.exit(f"set {rpm} failed: {out.stdout}{out.stderr}")
        sent = json.loads(out.stdout)["sent_epoch_s"]
        sets.append((sent, rpm))
        time.sleep(max(0.0, 4.0 - (time.time() - sent)))
    stdout, _ = listener.communicate(timeout=listen_s + 60)
    node.wait(timeout=run_s + 60)
    s = json.loads(stdout)
    rows = s["topics"]["state"]["series"]  # [stamp, pinion_speed_rpm, wear_cycles, f_m]
    latencies = []
    for sent, rpm in sets:
        before = [r for r in rows if r[0] <= sent]
        after = [r for r in rows if r[0] > sent]
        if not before or not after:
            sys.exit(f"the state series ({rows[0][0] if rows else None} … {rows[-1][0] if rows else None}, {len(rows)} rows) does not cover the set at {sent}")
        # The state's pinion speed is the shaft's instantaneous speed, torsional vibration
        # included (±15 r/min block to block at defaults); its mesh frequency is z1 times the
        # driven (ramped) speed: the change is the first block whose mesh frequency moved.
        f0 = before[-1][3]
        moved = next((r for r in after if abs(r[3] - f0) > 1e-9 * f0), None)
        if moved is None:
            sys.exit(f"the mesh frequency never left {f0} Hz after the set to {rpm} r/min")
        latencies.append({"set_rpm": rpm, "latency_s": round(moved[0] - sent, 4)})
    r = json.load(open(report))
    if os.environ.get("CHANGE_LATENCY_SERIES"):
        json.dump(rows, open(os.environ["CHANGE_LATENCY_SERIES"], "w"))
    print(json.dumps({
        "sets": latencies,
        "node": {k: r[k] for k in ("blocks_published", "deadline_misses", "dropped_blocks",
                                   "min_block_lead_s", "compute_realtime_factor")},
    }, indent=1))


if __name__ == "__main__":
    main()
