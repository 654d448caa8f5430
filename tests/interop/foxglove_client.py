#!/usr/bin/env python3
"""foxglove_client.py — a client of the node's live Foxglove view, speaking the Foxglove
WebSocket protocol with the PyPI `websockets` package, as the Foxglove app and Lichtblick do: it
offers both names of the protocol, `foxglove.sdk.v1` (the Foxglove SDK's, and foxglove_bridge
3.x's) and `foxglove.websocket.v1` (the same messages under the ws-protocol name); it reads
serverInfo and the advertised channels, subscribes, and decodes each messageData frame's CDR
payload with the channel's own ros2msg schema (mcap-ros2-support's decoder generator), so
nothing about the node's messages is assumed here.

  foxglove_client.py URL --duration S [--topics T1,T2] [--samples-out NPZ]
                         [--abort-after S] [--stall]

  --abort-after S  drop the TCP connection without a close handshake after S seconds
                   (a client that vanishes mid-stream)
  --stall          subscribe, then never read (a client that stops reading)

Prints one JSON object: {"ok", "server_info", "channels": [...], "topics": {topic: {...}}}.
With --samples-out, the AccelerationBlock samples go to an NPZ in the layout of
ros_peer.py subscribe --samples-out, for check_node_samples.py.
"""

import argparse
import asyncio
import json
import struct
import sys
import time

import numpy as np
import websockets
from mcap_ros2._dynamic import generate_dynamic

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
OP_MESSAGE_DATA = 0x01


async def connect(url, timeout_s):
    """Connects, retrying while the server is not up yet (the node starts it first)."""
    end = time.monotonic() + timeout_s
    while True:
        try:
            return await websockets.connect(url, subprotocols=SUBPROTOCOLS, max_size=None,
                                            open_timeout=5)
        except (OSError, websockets.exceptions.InvalidHandshake):
            if time.monotonic() > end:
                raise
            await asyncio.sleep(0.1)


async def main(a):
    ws = await connect(a.url, 20)
    out = {"ok": True, "subprotocol": ws.subprotocol, "channels": [], "topics": {}}
    channels = {}
    # serverInfo first, then the advertisements (the node advertises every topic at once).
    deadline = time.monotonic() + 3.0
    while time.monotonic() < deadline:
        try:
            raw = await asyncio.wait_for(ws.recv(), timeout=max(0.05, deadline - time.monotonic()))
        except asyncio.TimeoutError:
            break
        if isinstance(raw, bytes):
            continue
        msg = json.loads(raw)
        if msg.get("op") == "serverInfo":
            out["server_info"] = {k: msg.get(k) for k in ("name", "capabilities", "supportedEncodings")}
        elif msg.get("op") == "advertise":
            for c in msg["channels"]:
                channels[c["id"]] = c
            if "server_info" in out:
                # Advertisements come in one message per batch; wait briefly for more.
                deadline = min(deadline, time.monotonic() + 0.3)
    out["channels"] = [{k: c.get(k) for k in ("topic", "encoding", "schemaName", "schemaEncoding")}
                       for c in sorted(channels.values(), key=lambda c: c["topic"])]
    wanted = set(a.topics.split(",")) if a.topics else None
    subs = {}
    decoders = {}
    for i, c in enumerate(sorted(channels.values(), key=lambda c: c["topic"])):
        if wanted is not None and c["topic"] not in wanted:
            continue
        subs[i + 1] = c
        decoders[i + 1] = generate_dynamic(c["schemaName"], c["schema"])[c["schemaName"]]
    await ws.send(json.dumps({"op": "subscribe",
                              "subscriptions": [{"id": i, "channelId": c["id"]} for i, c in subs.items()]}))
    stats = {i: {"count": 0, "first_ns": None, "last_ns": None, "decode_errors": 0, "gaps": 0,
                 "nonfinite_blocks": 0, "next_index": None, "chunks": [], "firsts": [], "last": None}
             for i in subs}
    start = time.monotonic()
    if a.stall:
        await asyncio.sleep(a.duration)
        ws.transport.abort()
        out["stalled_s"] = a.duration
        print(json.dumps(out))
        return 0
    stop_at = start + (a.abort_after if a.abort_after is not None else a.duration)
    while True:
        left = stop_at - time.monotonic()
        if left <= 0:
            break
        try:
            raw = await asyncio.wait_for(ws.recv(), timeout=left)
        except asyncio.TimeoutError:
            break
        if not isinstance(raw, bytes) or raw[0] != OP_MESSAGE_DATA:
            continue
        sub_id, log_time = struct.unpack_from("<IQ", raw, 1)
        st = stats.get(sub_id)
        if st is None:
            continue
        now = time.monotonic_ns()
        st["count"] += 1
        st["first_ns"] = st["first_ns"] or now
        st["last_ns"] = now
        try:
            m = decoders[sub_id](raw[13:])
        except Exception:  # noqa: BLE001 — a payload the schema cannot decode is counted
            st["decode_errors"] += 1
            continue
        if subs[sub_id]["schemaName"] == "gearbox_msgs/msg/AccelerationBlock":
            x = np.asarray(m.samples, dtype=np.float32)
            if not np.all(np.isfinite(x)):
                st["nonfinite_blocks"] += 1
            first = int(m.first_sample_index)
            if st["next_index"] is not None and first != st["next_index"]:
                st["gaps"] += 1
            st["next_index"] = first + len(x)
            if a.samples_out:
                st["chunks"].append(x)
                st["firsts"].append(first)
            st["last"] = {"sensor_id": m.sensor_id, "sample_rate": m.sample_rate, "samples": len(x)}
        elif subs[sub_id]["schemaName"] == "gearbox_msgs/msg/VibrationIndicators":
            st["last"] = {"sensor_id": m.sensor_id, "rms": m.rms, "kurtosis": m.kurtosis,
                          "window_samples": m.window_samples}
        elif subs[sub_id]["schemaName"] == "std_msgs/msg/String":
            st["last"] = {"data": m.data[:2000]}
        elif subs[sub_id]["schemaName"] == "rcl_interfaces/msg/ParameterEvent":
            st["last"] = {"node": m.node, "changed": [p.name for p in m.changed_parameters]}
        elif subs[sub_id]["schemaName"] == "rcl_interfaces/msg/Log":
            st["last"] = {"name": m.name, "level": m.level, "msg": m.msg}
        elif subs[sub_id]["schemaName"] == "gearbox_msgs/msg/FaultState":
            st["last"] = {"faults": len(m.faults), "grade": m.gear_accuracy_grade}
        else:
            st["last"] = {"type": subs[sub_id]["schemaName"]}
    if a.abort_after is not None:
        ws.transport.abort()
        out["aborted_after_s"] = a.abort_after
    else:
        await ws.close()
    npz = {}
    for i, st in stats.items():
        topic = subs[i]["topic"]
        span = (st["last_ns"] - st["first_ns"]) * 1e-9 if st["count"] > 1 else 0.0
        out["topics"][topic] = {
            "type": subs[i]["schemaName"], "count": st["count"],
            "rate_hz": (st["count"] - 1) / span if span > 0 else 0.0,
            "decode_errors": st["decode_errors"], "gaps": st["gaps"],
            "nonfinite_blocks": st["nonfinite_blocks"], "last": st["last"],
        }
        if st["chunks"]:
            key = topic.lstrip("/").replace("/", "_")
            npz[key + "__samples"] = np.concatenate(st["chunks"]).astype(np.float32)
            npz[key + "__first_index"] = np.asarray(st["firsts"], dtype=np.uint64)
            npz[key + "__block_len"] = np.asarray([len(c) for c in st["chunks"]], dtype=np.uint32)
    if npz:
        np.savez(a.samples_out, **npz)
        out["samples_out"] = a.samples_out
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("url")
    p.add_argument("--duration", type=float, default=5.0)
    p.add_argument("--topics", default="")
    p.add_argument("--samples-out")
    p.add_argument("--abort-after", type=float)
    p.add_argument("--stall", action="store_true")
    sys.exit(asyncio.run(main(p.parse_args())))
