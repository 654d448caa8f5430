#!/usr/bin/env python3
"""check_node_samples.py NPZ BAG — the blocks a Cyclone DDS subscriber received (NPZ written by
ros_peer.py subscribe --samples-out) against the node's own recording of what it published
(a rosbag2 MCAP bag, read with mcap + mcap-ros2-support). Prints one JSON object:
{"ok", "compared_blocks", "mismatched_blocks", "missing_in_bag", "topics"}."""

import glob
import json
import os
import sys

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def main(npz_path, bag, ns="/"):
    data = np.load(npz_path)
    files = sorted(glob.glob(os.path.join(bag, "*.mcap"))) if os.path.isdir(bag) else [bag]
    recorded = {}  # topic -> {first_sample_index: float32 samples}
    for f in files:
        with open(f, "rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            for _schema, channel, _message, msg in reader.iter_decoded_messages():
                # accel/<sensor> blocks (not accel/<sensor>/indicators).
                if _schema.name == "gearbox_msgs/msg/AccelerationBlock":
                    recorded.setdefault(channel.topic, {})[int(msg.first_sample_index)] = np.asarray(
                        msg.samples, dtype=np.float32)
    out = {"ok": True, "compared_blocks": 0, "mismatched_blocks": 0, "missing_in_bag": 0, "topics": {}}
    keys = sorted(k[: -len("__samples")] for k in data.files if k.endswith("__samples"))
    for key in keys:
        # accel_bearing1_radial -> <ns>/accel/bearing1_radial
        topic = ns.rstrip("/") + "/" + key.replace("_", "/", 1)
        samples = data[key + "__samples"]
        firsts = data[key + "__first_index"]
        lens = data[key + "__block_len"]
        bag_blocks = recorded.get(topic, {})
        pos = 0
        compared = mismatched = missing = 0
        for first, n in zip(firsts, lens):
            got = samples[pos: pos + n]
            pos += n
            want = bag_blocks.get(int(first))
            if want is None:
                missing += 1
                continue
            compared += 1
            if len(want) != len(got) or not np.array_equal(want.view(np.uint32), got.view(np.uint32)):
                mismatched += 1
        out["topics"][topic] = {"compared": compared, "mismatched": mismatched, "missing_in_bag": missing,
                                "recorded_blocks": len(bag_blocks)}
        out["compared_blocks"] += compared
        out["mismatched_blocks"] += mismatched
        out["missing_in_bag"] += missing
    if not keys:
        out["ok"] = False
        out["error"] = "no accel samples in " + npz_path
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], *sys.argv[3:4])  # [NAMESPACE], default /
