#!/usr/bin/env python3
"""ros_peer.py - a ROS 2 (Jazzy) stand-in over Eclipse Cyclone DDS (PyPI `cyclonedds==11.0.1`).

Used by gearbox-sim's integration tests to talk to its ros2-client node without a ROS 2 install:
it plays a ROS 2 subscriber, `ros2 param`, `ros2 node list` (via ros_discovery_info) and
`ros2 topic echo`.

    python ros_peer.py subscribe --ns /gearbox --topics accel/a,state --duration 10
    python ros_peer.py params --node /gearbox/sim --mapping enhanced get speed_rpm
    python ros_peer.py params --node /gearbox/sim --mapping cyclone set gain=2.0:double
    python ros_peer.py discovery --duration 3
    python ros_peer.py echo --topic /rosout --count 3 --timeout 10

Output contract: exactly ONE JSON object on stdout; logs go to stderr. Exit 0 on success;
on failure the JSON object has "ok": false and "error": "...", and the exit code is non-zero
(1 = failure such as no data / no reply, 2 = bad usage, 3 = timeout waiting for a match or reply).

Wire conventions (see NOTES.md): DDS topic `rt/<ns>/<topic>`, type `pkg::msg::dds_::Name_`,
services `rq/<node fqn>/<svc>Request` + `rr/<node fqn>/<svc>Reply`, types
`pkg::srv::dds_::Svc_Request_`/`_Response_`; every struct is @final so Cyclone uses XCDR1
(plain CDR), which is what rustdds speaks.
"""

import argparse
import json
import math
import os
import random
import sys
import time

# --------------------------------------------------------------------------------------------
# Loopback-only Cyclone config: must be in the environment before the DomainParticipant is made
# (Cyclone reads CYCLONEDDS_URI when the domain is first created).
# --------------------------------------------------------------------------------------------
LOOPBACK_CONFIG = """<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>
      <Peers><Peer address="127.0.0.1"/></Peers>
    </Discovery>
    <Tracing><Verbosity>warning</Verbosity><OutputFile>stderr</OutputFile></Tracing>
  </Domain>
</CycloneDDS>"""
if not os.environ.get("CYCLONEDDS_URI"):
    os.environ["CYCLONEDDS_URI"] = LOOPBACK_CONFIG

import numpy as np  # noqa: E402
from cyclonedds.core import Qos, Policy, WaitSet, ReadCondition, SampleState, ViewState, InstanceState  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.util import duration  # noqa: E402
from cyclonedds.idl import make_idl_struct  # noqa: E402
from cyclonedds.idl.annotations import final  # noqa: E402
from cyclonedds.idl import types as T  # noqa: E402


def log(*a):
    print("[ros_peer]", *a, file=sys.stderr, flush=True)


class PeerError(Exception):
    def __init__(self, msg, code=1):
        super().__init__(msg)
        self.code = code


# --------------------------------------------------------------------------------------------
# Message table: "pkg/msg/Name" or "pkg/srv/Name_Request" -> ordered (field, type) list.
# Types: bool, byte, uint8, int32, uint32, int64, uint64, float32, float64, string,
# a table name, "X[]" (unbounded or bounded sequence; bounds do not change XCDR1), "X[N]" array.
# Keep the exact ROS 2 field order: CDR has no field names, order IS the wire format.
# To add a field to a gearbox message, append it here in the same position as in the .msg.
# --------------------------------------------------------------------------------------------
MESSAGES = {
    "builtin_interfaces/msg/Time": [("sec", "int32"), ("nanosec", "uint32")],
    "std_msgs/msg/Header": [("stamp", "builtin_interfaces/msg/Time"), ("frame_id", "string")],
    "std_msgs/msg/String": [("data", "string")],
    "gearbox_msgs/msg/AccelerationBlock": [
        ("header", "std_msgs/msg/Header"), ("sensor_id", "string"), ("sample_rate", "float64"),
        ("first_sample_index", "uint64"), ("unit", "string"), ("sensitivity", "float64"),
        ("samples", "float32[]")],
    "gearbox_msgs/msg/TachoPulses": [
        ("header", "std_msgs/msg/Header"), ("shaft", "string"), ("pulses_per_rev", "uint32"),
        ("pulse_times", "builtin_interfaces/msg/Time[]")],
    "gearbox_msgs/msg/GearboxState": [
        ("header", "std_msgs/msg/Header"), ("pinion_speed_rpm", "float64"),
        ("wheel_speed_rpm", "float64"), ("wear_cycles", "float64"), ("mesh_frequency_hz", "float64"),
        ("mesh_stiffness_n_per_m", "float64"), ("dynamic_transmission_error_m", "float64"),
        ("mesh_force_n", "float64"), ("friction_coefficient", "float64"), ("motion", "string"),
        ("period", "uint32")],
    "gearbox_msgs/msg/FaultSize": [("name", "string"), ("value", "float64"), ("unit", "string")],
    "gearbox_msgs/msg/Fault": [
        ("kind", "string"), ("component", "string"), ("index", "int32"),
        ("sizes", "gearbox_msgs/msg/FaultSize[]")],
    "gearbox_msgs/msg/FaultState": [
        ("header", "std_msgs/msg/Header"), ("gear_accuracy_grade", "uint8"),
        ("manufacturing_seed", "uint64"), ("pinion_single_pitch_deviation_m", "float64"),
        ("pinion_cumulative_pitch_deviation_m", "float64"),
        ("wheel_single_pitch_deviation_m", "float64"),
        ("wheel_cumulative_pitch_deviation_m", "float64"),
        ("faults", "gearbox_msgs/msg/Fault[]")],
    "gearbox_msgs/msg/VibrationIndicators": [
        ("header", "std_msgs/msg/Header"), ("sensor_id", "string"), ("first_sample_index", "uint64"),
        ("window_samples", "uint32"), ("window_s", "float64"), ("unit", "string"),
        ("rms", "float64"), ("peak", "float64"), ("crest_factor", "float64"), ("kurtosis", "float64"),
        ("pinion_shaft_frequency_hz", "float64"), ("mesh_frequency_hz", "float64"),
        ("mesh_amplitude", "float64"), ("mesh2_amplitude", "float64"),
        ("sideband_energy_ratio_pinion", "float64"), ("sideband_energy_ratio_wheel", "float64"),
        ("envelope_band_low_hz", "float64"), ("envelope_band_high_hz", "float64"),
        ("envelope_line_names", "string[]"), ("envelope_line_frequencies_hz", "float64[]"),
        ("envelope_line_amplitudes", "float64[]")],
    "diagnostic_msgs/msg/KeyValue": [("key", "string"), ("value", "string")],
    "diagnostic_msgs/msg/DiagnosticStatus": [
        ("level", "byte"), ("name", "string"), ("message", "string"), ("hardware_id", "string"),
        ("values", "diagnostic_msgs/msg/KeyValue[]")],
    "diagnostic_msgs/msg/DiagnosticArray": [
        ("header", "std_msgs/msg/Header"), ("status", "diagnostic_msgs/msg/DiagnosticStatus[]")],
    "rosgraph_msgs/msg/Clock": [("clock", "builtin_interfaces/msg/Time")],
    "rcl_interfaces/msg/Log": [
        ("stamp", "builtin_interfaces/msg/Time"), ("level", "uint8"), ("name", "string"),
        ("msg", "string"), ("file", "string"), ("function", "string"), ("line", "uint32")],
    # Jazzy (Iron+) Gid: uint8[16] data. ros2-client 0.12.1 (feature jazzy) serializes its
    # Gid([u8; 16]) the same way (fixed array, no length prefix).
    "rmw_dds_common/msg/Gid": [("data", "uint8[16]")],
    "rmw_dds_common/msg/NodeEntitiesInfo": [
        ("node_namespace", "string"), ("node_name", "string"),
        ("reader_gid_seq", "rmw_dds_common/msg/Gid[]"), ("writer_gid_seq", "rmw_dds_common/msg/Gid[]")],
    "rmw_dds_common/msg/ParticipantEntitiesInfo": [
        ("gid", "rmw_dds_common/msg/Gid"), ("node_entities_info_seq", "rmw_dds_common/msg/NodeEntitiesInfo[]")],
    # rcl_interfaces (Jazzy)
    "rcl_interfaces/msg/ParameterValue": [
        ("type", "uint8"), ("bool_value", "bool"), ("integer_value", "int64"), ("double_value", "float64"),
        ("string_value", "string"), ("byte_array_value", "byte[]"), ("bool_array_value", "bool[]"),
        ("integer_array_value", "int64[]"), ("double_array_value", "float64[]"),
        ("string_array_value", "string[]")],
    "rcl_interfaces/msg/Parameter": [("name", "string"), ("value", "rcl_interfaces/msg/ParameterValue")],
    "rcl_interfaces/msg/SetParametersResult": [("successful", "bool"), ("reason", "string")],
    "rcl_interfaces/msg/FloatingPointRange": [("from_value", "float64"), ("to_value", "float64"), ("step", "float64")],
    "rcl_interfaces/msg/IntegerRange": [("from_value", "int64"), ("to_value", "int64"), ("step", "uint64")],
    "rcl_interfaces/msg/ParameterDescriptor": [
        ("name", "string"), ("type", "uint8"), ("description", "string"),
        ("additional_constraints", "string"), ("read_only", "bool"), ("dynamic_typing", "bool"),
        ("floating_point_range", "rcl_interfaces/msg/FloatingPointRange[]"),
        ("integer_range", "rcl_interfaces/msg/IntegerRange[]")],
    "rcl_interfaces/msg/ListParametersResult": [("names", "string[]"), ("prefixes", "string[]")],
    "rcl_interfaces/srv/GetParameters_Request": [("names", "string[]")],
    "rcl_interfaces/srv/GetParameters_Response": [("values", "rcl_interfaces/msg/ParameterValue[]")],
    "rcl_interfaces/srv/SetParameters_Request": [("parameters", "rcl_interfaces/msg/Parameter[]")],
    "rcl_interfaces/srv/SetParameters_Response": [("results", "rcl_interfaces/msg/SetParametersResult[]")],
    "rcl_interfaces/srv/SetParametersAtomically_Request": [("parameters", "rcl_interfaces/msg/Parameter[]")],
    "rcl_interfaces/srv/ListParameters_Request": [("prefixes", "string[]"), ("depth", "uint64")],
    "rcl_interfaces/srv/ListParameters_Response": [("result", "rcl_interfaces/msg/ListParametersResult")],
    "rcl_interfaces/srv/DescribeParameters_Request": [("names", "string[]")],
    "rcl_interfaces/srv/DescribeParameters_Response": [("descriptors", "rcl_interfaces/msg/ParameterDescriptor[]")],
    "rcl_interfaces/srv/GetParameterTypes_Request": [("names", "string[]")],
    "rcl_interfaces/srv/GetParameterTypes_Response": [("types", "uint8[]")],
}

# rmw_cyclonedds_cpp prefixes every request and reply with this (native little-endian) header.
CYCLONE_HEADER = [("client_guid", "uint64"), ("sequence_number", "int64")]

_PRIMS = {
    "bool": bool, "byte": T.byte, "uint8": T.uint8, "int8": T.int8, "int16": T.int16, "uint16": T.uint16,
    "int32": T.int32, "uint32": T.uint32, "int64": T.int64, "uint64": T.uint64,
    "float32": T.float32, "float64": T.float64, "string": str,
}
_CLASSES = {}


def dds_type_name(ros_name):
    """builtin_interfaces/msg/Time -> builtin_interfaces::msg::dds_::Time_"""
    pkg, kind, name = ros_name.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def _field_type(spec):
    if spec.endswith("]"):
        base, _, n = spec[:-1].partition("[")
        bt = _field_type(base)
        if n == "" or n.startswith("<="):
            return T.sequence[bt]
        return T.array[bt, int(n)]
    if spec in _PRIMS:
        return _PRIMS[spec]
    return idl_class(spec)


def idl_class(ros_name, cyclone_header=False):
    """The (cached) @final IdlStruct for a table entry; cyclone_header=True prepends the
    rmw_cyclonedds request header (same DDS type name, different Python class)."""
    key = (ros_name, cyclone_header)
    if key not in _CLASSES:
        fields = (CYCLONE_HEADER if cyclone_header else []) + MESSAGES[ros_name]
        cls_name = ros_name.replace("/", "_") + ("_cyclone" if cyclone_header else "")
        cls = make_idl_struct(cls_name, dds_type_name(ros_name), {f: _field_type(t) for f, t in fields})
        _CLASSES[key] = final(cls)  # @final => XCDR1, as rustdds requires
    return _CLASSES[key]


def to_jsonable(obj):
    if hasattr(obj, "__dataclass_fields__"):
        return {k: to_jsonable(getattr(obj, k)) for k in obj.__dataclass_fields__ if k != "sample_info"}
    if isinstance(obj, (bytes, bytearray)):
        return list(obj)
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(x) for x in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return repr(obj)
    return obj


def stamp_s(t):
    return t.sec + t.nanosec * 1e-9


def stamp_ns(t):
    return t.sec * 1_000_000_000 + t.nanosec


# --------------------------------------------------------------------------------------------
# DDS helpers
# --------------------------------------------------------------------------------------------
def domain_id():
    try:
        return int(os.environ.get("ROS_DOMAIN_ID", "0"))
    except ValueError:
        raise PeerError("ROS_DOMAIN_ID must be an integer", 2)


def make_qos(reliability="reliable", durability="volatile", depth=10):
    rel = (Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100))
           if reliability == "reliable" else Policy.Reliability.BestEffort)
    dur = Policy.Durability.TransientLocal if durability == "transient_local" else Policy.Durability.Volatile
    hist = Policy.History.KeepAll if depth <= 0 else Policy.History.KeepLast(depth)
    # XCDR1 only: matches what rustdds offers/accepts.
    return Qos(rel, dur, hist, Policy.DataRepresentation(use_cdrv0_representation=True))


def ros_topic_name(ns, topic):
    """`accel/a` in `/gearbox` -> `rt/gearbox/accel/a`; absolute `/diagnostics` -> `rt/diagnostics`."""
    if topic.startswith("/"):
        full = topic
    else:
        ns = "/" + ns.strip("/") if ns.strip("/") else ""
        full = f"{ns}/{topic}"
    return "rt" + full, full


def type_for_topic(topic):
    t = topic.lstrip("/")
    base = t.split("/")[-1]
    if base == "indicators":
        return "gearbox_msgs/msg/VibrationIndicators"
    if t.startswith("accel/") or "/accel/" in topic:
        return "gearbox_msgs/msg/AccelerationBlock"
    if t.startswith("tacho/") or "/tacho/" in topic:
        return "gearbox_msgs/msg/TachoPulses"
    if base == "state":
        return "gearbox_msgs/msg/GearboxState"
    if base == "faults":
        return "gearbox_msgs/msg/FaultState"
    if base == "gearbox_description":
        return "std_msgs/msg/String"
    if base == "diagnostics":
        return "diagnostic_msgs/msg/DiagnosticArray"
    if base == "clock":
        return "rosgraph_msgs/msg/Clock"
    if base == "rosout":
        return "rcl_interfaces/msg/Log"
    raise PeerError(f"cannot infer the message type of topic {topic!r}; use TOPIC=pkg/msg/Type", 2)


def wait_matched(entities, timeout, what):
    """Wait until every reader has a matched publication / every writer a matched subscription."""
    deadline = time.monotonic() + timeout
    while True:
        pending = [name for name, e in entities
                   if not (e.get_matched_publications() if isinstance(e, DataReader) else e.get_matched_subscriptions())]
        if not pending:
            return
        if time.monotonic() > deadline:
            raise PeerError(f"timeout after {timeout}s waiting for {what} to match: {', '.join(pending)}", 3)
        time.sleep(0.05)


# --------------------------------------------------------------------------------------------
# subscribe
# --------------------------------------------------------------------------------------------
def pct(a, q):
    return float(np.percentile(a, q)) if len(a) else None


def latency_stats(lat_ms):
    if not lat_ms:
        return None
    a = np.asarray(lat_ms)
    return {"p50": round(pct(a, 50), 3), "p99": round(pct(a, 99), 3), "max": round(float(a.max()), 3),
            "min": round(float(a.min()), 3), "mean": round(float(a.mean()), 3)}


def decimate(rows, max_points):
    if len(rows) <= max_points:
        return rows
    idx = np.linspace(0, len(rows) - 1, max_points).round().astype(int)
    return [rows[i] for i in idx]


def strongest_line(samples, fs, lo, hi):
    x = np.asarray(samples, dtype=np.float64)
    n = len(x)
    if n < 16 or not fs:
        return None
    x = x - x.mean()
    w = np.hanning(n)
    spec = np.abs(np.fft.rfft(x * w))
    freqs = np.fft.rfftfreq(n, 1.0 / fs)
    band = np.where((freqs >= lo) & (freqs <= hi))[0]
    if len(band) == 0:
        return None
    k = int(band[np.argmax(spec[band])])
    f_interp = float(freqs[k])
    if 0 < k < len(spec) - 1:  # parabolic interpolation on log magnitude
        a, b, c = (np.log(spec[k - 1] + 1e-300), np.log(spec[k] + 1e-300), np.log(spec[k + 1] + 1e-300))
        denom = a - 2 * b + c
        if denom != 0:
            f_interp = float(freqs[k] + 0.5 * (a - c) / denom * (fs / n))
    amp = float(2.0 * spec[k] / w.sum())
    return {"peak_hz": round(float(freqs[k]), 4), "peak_hz_interp": round(f_interp, 4),
            "amplitude": amp, "resolution_hz": fs / n, "n_samples": n, "band": [lo, hi]}


class TopicStats:
    def __init__(self, topic, full, ros_type):
        self.topic, self.full, self.ros_type = topic, full, ros_type
        self.arrivals = []
        self.count = 0
        # accel
        self.first_index = None
        self.last_index = None
        self.expected_next = None
        self.gaps = 0
        self.missing_samples = 0
        self.backwards = 0
        self.block_lens = set()
        self.sample_rates = set()
        self.units = set()
        self.sensor_ids = set()
        self.frame_ids = set()
        self.nonfinite_blocks = 0
        self.lat_ms = []
        self.chunks = []
        self.chunk_index = []
        self.chunk_arrival = []
        # state / generic
        self.last = None
        self.series = []


def cmd_subscribe(a):
    topics = [t.strip() for t in a.topics.split(",") if t.strip()]
    if not topics:
        raise PeerError("--topics is empty", 2)
    band = None
    if a.spectrum:
        try:
            lo, hi = (float(v) for v in a.band.split(":"))
            band = (lo, hi)
        except Exception:
            raise PeerError("--band must be LO:HI in Hz", 2)
    dp = DomainParticipant(domain_id())
    qos = make_qos(a.reliability, a.durability, a.depth)
    readers, stats, ws = [], {}, WaitSet(dp)
    for spec in topics:
        spec, _, rel = spec.partition("@")  # per-topic reliability override: /clock@best_effort
        if rel and rel not in ("reliable", "best_effort"):
            raise PeerError(f"bad reliability {rel!r} in topic spec (reliable|best_effort)", 2)
        topic, _, tname = spec.partition("=")
        ros_type = tname or type_for_topic(topic)
        if ros_type not in MESSAGES:
            raise PeerError(f"unknown message type {ros_type}", 2)
        dds_name, full = ros_topic_name(a.ns, topic)
        tq = make_qos(rel, a.durability, a.depth) if rel else qos
        tp = Topic(dp, dds_name, idl_class(ros_type), qos=tq)
        rd = DataReader(dp, tp, qos=tq)
        cond = ReadCondition(rd, SampleState.Any | ViewState.Any | InstanceState.Any)
        ws.attach(cond)
        readers.append((topic, rd))
        stats[topic] = TopicStats(topic, full, ros_type)
        log(f"subscribed {dds_name} [{dds_type_name(ros_type)}] {rel or a.reliability}")
    if a.wait_match > 0:
        wait_matched(readers, a.wait_match, "publishers")
        log("all topics matched")
    t_start = time.time()
    t_end = time.monotonic() + a.duration
    spectrum_from_ns = int((t_start + a.spectrum_after) * 1e9)
    while True:
        remaining = t_end - time.monotonic()
        if remaining <= 0:
            break
        ws.wait(duration(seconds=min(remaining, 0.2)))
        arrival = time.time_ns()  # as close to arrival as Python gets (before deserialization)
        for topic, rd in readers:
            st = stats[topic]
            for s in rd.take(N=256):
                if not hasattr(s, "sample_info") or not s.sample_info.valid_data:
                    continue
                handle_sample(st, s, arrival, a, band, spectrum_from_ns)
    elapsed = time.time() - t_start
    out = {"ok": True, "ns": a.ns, "duration_s": round(elapsed, 3), "reliability": a.reliability, "topics": {}}
    npz = {}
    failures = []
    for topic in stats:
        st = stats[topic]
        r = {"dds_topic": ros_topic_name(a.ns, topic)[0], "type": st.ros_type, "count": st.count}
        if st.count >= 2:
            span = (st.arrivals[-1] - st.arrivals[0]) / 1e9
            r["rate_hz"] = round((st.count - 1) / span, 3) if span > 0 else None
        else:
            r["rate_hz"] = None
        if st.count == 0:
            failures.append(topic)
        if st.ros_type == "gearbox_msgs/msg/AccelerationBlock":
            total = sum(len(c) for c in st.chunks) if st.chunks else 0
            r.update({
                "first_sample_index": {"first": st.first_index, "last": st.last_index},
                "gaps": st.gaps, "missing_samples": st.missing_samples, "backwards": st.backwards,
                "samples_per_block": sorted(st.block_lens), "sample_rate": sorted(st.sample_rates),
                "units": sorted(st.units), "sensor_ids": sorted(st.sensor_ids), "frame_ids": sorted(st.frame_ids),
                "decode_ok": st.count > 0 and st.nonfinite_blocks == 0, "nonfinite_blocks": st.nonfinite_blocks,
                "samples_received": total,
                "latency_ms": latency_stats(st.lat_ms),
            })
            if a.spectrum:
                fs = next(iter(st.sample_rates)) if len(st.sample_rates) == 1 else None
                sel = [c for c, t in zip(st.chunks, st.chunk_arrival) if t >= spectrum_from_ns]
                r["spectrum"] = strongest_line(np.concatenate(sel), fs, *band) if sel and fs else None
            if a.samples_out and st.chunks:
                key = topic.replace("/", "_")
                npz[key + "__samples"] = np.concatenate(st.chunks).astype(np.float32)
                npz[key + "__first_index"] = np.asarray(st.chunk_index, dtype=np.uint64)
                npz[key + "__block_len"] = np.asarray([len(c) for c in st.chunks], dtype=np.uint32)
                npz[key + "__arrival_ns"] = np.asarray(st.chunk_arrival, dtype=np.int64)
        elif st.ros_type == "gearbox_msgs/msg/GearboxState":
            r["last"] = to_jsonable(st.last)
            r["series_columns"] = ["stamp", "pinion_speed_rpm", "wear_cycles", "mesh_frequency_hz"]
            r["series"] = decimate(st.series, a.max_points)
        elif st.ros_type == "gearbox_msgs/msg/TachoPulses":
            r["last"] = to_jsonable(st.last)
            r["pulses_total"] = sum(n for n in st.series)
        elif st.ros_type == "gearbox_msgs/msg/FaultState":
            r["last"] = to_jsonable(st.last)
            r["series_columns"] = ["stamp", "faults [kind, component, index]"]
            r["series"] = st.series
        else:
            r["last"] = to_jsonable(st.last)
        out["topics"][topic] = r
    if npz:
        np.savez(a.samples_out, **npz)
        out["samples_out"] = a.samples_out
    if failures and not a.allow_empty:
        out["ok"] = False
        out["error"] = f"no messages received on: {', '.join(failures)}"
    return out


def handle_sample(st, s, arrival, a, band, spectrum_from_ns):
    st.count += 1
    st.arrivals.append(arrival)
    if st.ros_type == "gearbox_msgs/msg/AccelerationBlock":
        n = len(s.samples)
        idx = int(s.first_sample_index)
        if st.first_index is None:
            st.first_index = idx
        elif idx != st.expected_next:
            st.gaps += 1
            if idx > st.expected_next:
                st.missing_samples += idx - st.expected_next
            else:
                st.backwards += 1
        st.last_index = idx
        st.expected_next = idx + n
        st.block_lens.add(n)
        st.sample_rates.add(float(s.sample_rate))
        st.units.add(s.unit)
        st.sensor_ids.add(s.sensor_id)
        st.frame_ids.add(s.header.frame_id)
        arr = np.asarray(s.samples, dtype=np.float32)
        if not np.all(np.isfinite(arr)):
            st.nonfinite_blocks += 1
        if s.sample_rate > 0 and n > 0:
            due_ns = stamp_ns(s.header.stamp) + (n - 1) / s.sample_rate * 1e9
            st.lat_ms.append((arrival - due_ns) / 1e6)
        if a.samples_out or band is not None:
            st.chunks.append(arr)
            st.chunk_index.append(idx)
            st.chunk_arrival.append(arrival)
    elif st.ros_type == "gearbox_msgs/msg/GearboxState":
        st.series.append([round(stamp_s(s.header.stamp), 6), s.pinion_speed_rpm, s.wear_cycles, s.mesh_frequency_hz])
    elif st.ros_type == "gearbox_msgs/msg/TachoPulses":
        st.series.append(len(s.pulse_times))
    elif st.ros_type == "gearbox_msgs/msg/FaultState":
        st.series.append([round(stamp_s(s.header.stamp), 6),
                          [[f.kind, f.component, int(f.index)] for f in s.faults]])
    st.last = s


# --------------------------------------------------------------------------------------------
# params (rcl_interfaces services)
# --------------------------------------------------------------------------------------------
PTYPES = {0: "not_set", 1: "bool", 2: "integer", 3: "double", 4: "string", 5: "byte_array",
          6: "bool_array", 7: "integer_array", 8: "double_array", 9: "string_array"}
PV_FIELD = {1: "bool_value", 2: "integer_value", 3: "double_value", 4: "string_value",
            5: "byte_array_value", 6: "bool_array_value", 7: "integer_array_value",
            8: "double_array_value", 9: "string_array_value"}


def make_pvalue(ptype, value):
    PV = idl_class("rcl_interfaces/msg/ParameterValue")
    kw = dict(type=0, bool_value=False, integer_value=0, double_value=0.0, string_value="",
              byte_array_value=[], bool_array_value=[], integer_array_value=[], double_array_value=[],
              string_array_value=[])
    kw["type"] = ptype
    if ptype:
        kw[PV_FIELD[ptype]] = value
    return PV(**kw)


def parse_assignment(text):
    """NAME=VALUE[:double|int|integer|bool|string]  -> (name, type_id, value).
    Without a suffix the value is typed like `ros2 param set` (YAML-ish): an integer literal is
    INTEGER (2), a float literal DOUBLE (3), true/false BOOL (1), a JSON list an array, else STRING."""
    if "=" not in text:
        raise PeerError(f"set expects NAME=VALUE, got {text!r}", 2)
    name, _, raw = text.partition("=")
    suffix = None
    head, sep, tail = raw.rpartition(":")
    if sep and tail in ("double", "float", "int", "integer", "bool", "string", "str"):
        raw, suffix = head, tail
    try:
        if suffix in ("double", "float"):
            return name, 3, float(raw)
        if suffix in ("int", "integer"):
            return name, 2, int(raw)
        if suffix == "bool":
            if raw.lower() not in ("true", "false", "1", "0"):
                raise ValueError(raw)
            return name, 1, raw.lower() in ("true", "1")
        if suffix in ("string", "str"):
            return name, 4, raw
    except ValueError:
        raise PeerError(f"cannot parse {raw!r} as {suffix}", 2)
    low = raw.lower()
    if low in ("true", "false"):
        return name, 1, low == "true"
    try:
        return name, 2, int(raw)
    except ValueError:
        pass
    try:
        return name, 3, float(raw)
    except ValueError:
        pass
    if raw.startswith("["):
        try:
            lst = json.loads(raw)
        except ValueError:
            raise PeerError(f"cannot parse list {raw!r} (use JSON syntax)", 2)
        if all(isinstance(x, bool) for x in lst):
            return name, 6, lst
        if all(isinstance(x, int) and not isinstance(x, bool) for x in lst):
            return name, 7, lst
        if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in lst):
            return name, 8, [float(x) for x in lst]
        if all(isinstance(x, str) for x in lst):
            return name, 9, lst
        raise PeerError(f"mixed-type list {raw!r}", 2)
    return name, 4, raw


def pvalue_json(v):
    t = int(v.type)
    val = getattr(v, PV_FIELD[t]) if t in PV_FIELD else None
    return {"type_id": t, "type": PTYPES.get(t, "unknown"), "value": to_jsonable(val)}


def descriptor_json(d):
    return {"name": d.name, "type_id": int(d.type), "type": PTYPES.get(int(d.type), "unknown"),
            "description": d.description, "additional_constraints": d.additional_constraints,
            "read_only": bool(d.read_only), "dynamic_typing": bool(d.dynamic_typing),
            "floating_point_range": [to_jsonable(r) for r in d.floating_point_range],
            "integer_range": [to_jsonable(r) for r in d.integer_range]}


SERVICES = {"get": ("get_parameters", "GetParameters"), "set": ("set_parameters", "SetParameters"),
            "list": ("list_parameters", "ListParameters"), "describe": ("describe_parameters", "DescribeParameters"),
            "types": ("get_parameter_types", "GetParameterTypes")}


def cmd_params(a):
    node = "/" + a.node.strip("/")
    if a.op not in SERVICES:
        raise PeerError(f"unknown params operation {a.op!r}", 2)
    svc, srv_type = SERVICES[a.op]
    if a.op in ("get", "describe", "types", "set") and not a.args:
        raise PeerError(f"params {a.op} needs at least one argument", 2)
    cyclone = a.mapping == "cyclone"
    req_ros, rep_ros = f"rcl_interfaces/srv/{srv_type}_Request", f"rcl_interfaces/srv/{srv_type}_Response"
    Req, Rep = idl_class(req_ros, cyclone), idl_class(rep_ros, cyclone)
    body = {}
    assignments = []
    if a.op == "set":
        P = idl_class("rcl_interfaces/msg/Parameter")
        assignments = [parse_assignment(x) for x in a.args]
        body["parameters"] = [P(name=n, value=make_pvalue(t, v)) for n, t, v in assignments]
    elif a.op == "list":
        body["prefixes"] = list(a.args)
        body["depth"] = 0  # DEPTH_RECURSIVE
    else:
        body["names"] = list(a.args)

    dp = DomainParticipant(domain_id())
    # ros2-client's parameter servers: QosProfile::publisher_default().history(KeepLast 1):
    # reliable, volatile, keep-last 1. Same for our client (a deeper reader history is harmless).
    wq = make_qos("reliable", "volatile", 1)
    rq = make_qos("reliable", "volatile", 10)
    rq_name, rr_name = f"rq{node}/{svc}Request", f"rr{node}/{svc}Reply"
    wr = DataWriter(dp, Topic(dp, rq_name, Req, qos=wq), qos=wq)
    rd = DataReader(dp, Topic(dp, rr_name, Rep, qos=rq), qos=rq)
    log(f"service client {rq_name} / {rr_name} [{dds_type_name(req_ros)}] mapping={a.mapping}")
    t0 = time.monotonic()
    wait_matched([(rq_name, wr), (rr_name, rd)], a.timeout, f"service {node}/{svc}")
    # The server side may finish matching our endpoints a little after we see it: give it a moment,
    # otherwise a volatile reply can be sent before our reader is known and be lost.
    time.sleep(0.3)
    guid = random.getrandbits(63)
    seq = 0
    reply = None
    attempts = 0
    deadline = t0 + a.timeout
    ws = WaitSet(dp)
    ws.attach(ReadCondition(rd, SampleState.Any | ViewState.Any | InstanceState.Any))
    while reply is None and time.monotonic() < deadline:
        attempts += 1
        seq += 1
        kw = dict(body)
        if cyclone:
            kw.update(client_guid=guid, sequence_number=seq)
        sent_epoch = time.time()
        wr.write(Req(**kw))
        sent = time.monotonic()
        attempt_end = min(deadline, sent + max(1.0, a.timeout / 4))
        while reply is None and time.monotonic() < attempt_end:
            ws.wait(duration(milliseconds=100))
            for s in rd.take(N=16):
                if not getattr(s, "sample_info", None) or not s.sample_info.valid_data:
                    continue
                if cyclone:
                    # ros2-client echoes the 16-byte header byte-for-byte: match guid + seq.
                    if s.client_guid == guid and s.sequence_number == seq:
                        reply = s
                    else:
                        log(f"ignoring reply for guid={s.client_guid:#x} seq={s.sequence_number}")
                else:
                    # Enhanced mapping correlates through related_sample_identity (inline QoS), which the
                    # Python API does not expose: take the first reply after our request (one client).
                    reply = s
        if reply is None:
            log(f"no reply to attempt {attempts}, retrying" if time.monotonic() < deadline else "no reply")
    if reply is None:
        raise PeerError(f"timeout after {a.timeout}s: no reply from {node}/{svc} ({a.mapping} mapping, "
                        f"{attempts} request(s) sent; a server speaking the other mapping never answers)", 3)
    out = {"ok": True, "node": node, "service": svc, "mapping": a.mapping, "attempts": attempts,
           "rtt_ms": round((time.monotonic() - sent) * 1000, 3),
           # Wall-clock time the answered request was written, s since the epoch (as the node's
           # stamps): the reference of a change's latency in the stream.
           "sent_epoch_s": sent_epoch}
    if cyclone:
        out["cyclone_header"] = {"client_guid": reply.client_guid, "sequence_number": reply.sequence_number}
    if a.op == "get":
        out["values"] = [dict(name=n, **pvalue_json(v)) for n, v in zip(a.args, reply.values)]
        out["values_raw_count"] = len(reply.values)
    elif a.op == "set":
        out["results"] = [{"name": n, "sent_type": PTYPES[t], "successful": bool(r.successful), "reason": r.reason}
                          for (n, t, _), r in zip(assignments, reply.results)]
        out["all_successful"] = all(r["successful"] for r in out["results"]) and len(reply.results) == len(assignments)
        if a.require_success and not out["all_successful"]:
            out["ok"] = False
            out["error"] = "set rejected: " + "; ".join(f"{r['name']}: {r['reason']}" for r in out["results"]
                                                       if not r["successful"])
    elif a.op == "list":
        out["names"] = list(reply.result.names)
        out["prefixes"] = list(reply.result.prefixes)
    elif a.op == "describe":
        out["descriptors"] = [descriptor_json(d) for d in reply.descriptors]
    elif a.op == "types":
        out["types"] = [{"name": n, "type_id": int(t), "type": PTYPES.get(int(t), "unknown")}
                        for n, t in zip(a.args, reply.types)]
    return out


def cmd_junk(a):
    """Malformed requests to every parameter service of a node (what a buggy or hostile client
    on the network sends). Cyclone only writes what its own type serialises, so each kind of
    junk is a struct of its own under the services' DDS type names, from a participant of its
    own: random bytes (a byte sequence), a request cut short (a sequence count with nothing
    after it, up to 2^32 - 1: also an allocation bomb for a naive decoder), and the wrong types
    (a string, a double where a sequence belongs). Counts what was sent."""
    node = "/" + a.node.strip("/")
    rng = random.Random(a.seed)
    services = dict(SERVICES, atomic=("set_parameters_atomically", "SetParametersAtomically"))
    kinds = {
        "random": ({"data": T.sequence[T.uint8]},
                   lambda: dict(data=[rng.getrandbits(8) for _ in range(rng.randrange(0, 96))])),
        "truncated": ({"count": T.uint32},
                      lambda: dict(count=rng.choice([1, 2, 7, 1000, 0xFFFFFFFF, rng.getrandbits(32)]))),
        "wrong_string": ({"s": str}, lambda: dict(s="speed_rpm" * rng.randrange(1, 4))),
        "wrong_double": ({"x": T.float64}, lambda: dict(x=rng.choice([float("nan"), 1e308, -0.0, 3000.0]))),
    }
    wq = make_qos("reliable", "volatile", max(a.count, 1))
    sent = {}
    for kind, (fields, make) in kinds.items():
        dp = DomainParticipant(domain_id())
        writers = []
        for op, (svc, srv) in services.items():
            tname = dds_type_name(f"rcl_interfaces/srv/{srv}_Request")
            cls = final(make_idl_struct(f"Junk_{kind}_{op}", tname, fields))
            rq_name = f"rq{node}/{svc}Request"
            writers.append((rq_name, cls, DataWriter(dp, Topic(dp, rq_name, cls, qos=wq), qos=wq)))
        wait_matched([(n, w) for n, _, w in writers], a.timeout, f"services of {node} ({kind})")
        time.sleep(0.3)
        for _ in range(a.count):
            for _, cls, wr in writers:
                wr.write(cls(**make()))
                sent[kind] = sent.get(kind, 0) + 1
            time.sleep(a.interval)
        time.sleep(0.5)
        del writers, dp
    return {"ok": True, "node": node, "mapping": a.mapping, "services": len(services), "sent": sent,
            "total": sum(sent.values())}


# --------------------------------------------------------------------------------------------
# discovery
# --------------------------------------------------------------------------------------------
def gid_hex(g):
    return bytes(g.data).hex()


def cmd_discovery(a):
    dp = DomainParticipant(domain_id())
    ros = "rmw_dds_common/msg/ParticipantEntitiesInfo"
    # ros2-client publishes it reliable + transient-local, keep-last 1: a transient-local reader
    # gets each participant's current value on match. Keyless topic => keep all in our cache.
    qos = make_qos("reliable", "transient_local", 0)
    rd = DataReader(dp, Topic(dp, "ros_discovery_info", idl_class(ros), qos=qos), qos=qos)
    participants = {}
    end = time.monotonic() + a.duration
    while time.monotonic() < end:
        for s in rd.take(N=64):
            if getattr(s, "sample_info", None) and s.sample_info.valid_data:
                participants[gid_hex(s.gid)] = s
        time.sleep(0.05)
    nodes = []
    for pg, s in sorted(participants.items()):
        for n in s.node_entities_info_seq:
            ns = n.node_namespace
            fqn = (ns.rstrip("/") + "/" + n.node_name) if ns != "/" else "/" + n.node_name
            nodes.append({"namespace": ns, "name": n.node_name, "fqn": fqn, "participant_gid": pg,
                          "reader_gids": len(n.reader_gid_seq), "writer_gids": len(n.writer_gid_seq)})
    out = {"ok": True, "participants": len(participants), "nodes": nodes,
           "node_names": sorted(n["fqn"] for n in nodes)}
    if a.expect:
        missing = [e for e in a.expect.split(",") if e and e not in out["node_names"]]
        if missing:
            out["ok"] = False
            out["error"] = f"expected node(s) not seen: {', '.join(missing)}"
    return out


# --------------------------------------------------------------------------------------------
# echo
# --------------------------------------------------------------------------------------------
def cmd_echo(a):
    if a.after_file:
        end = time.monotonic() + 120
        while not os.path.exists(a.after_file):
            if time.monotonic() > end:
                raise PeerError(f"{a.after_file} did not appear within 120 s", 3)
            time.sleep(0.05)
    ros_type = a.type or type_for_topic(a.topic)
    dds_name, full = ros_topic_name(a.ns, a.topic)
    reliability = a.reliability or ("best_effort" if full == "/clock" else "reliable")
    durability = a.durability or ("transient_local" if full == "/rosout" else "volatile")
    dp = DomainParticipant(domain_id())
    qos = make_qos(reliability, durability, a.depth or max(a.count, 10))
    rd = DataReader(dp, Topic(dp, dds_name, idl_class(ros_type), qos=qos), qos=qos)
    ws = WaitSet(dp)
    ws.attach(ReadCondition(rd, SampleState.Any | ViewState.Any | InstanceState.Any))
    msgs = []
    end = time.monotonic() + a.timeout
    while len(msgs) < a.count and time.monotonic() < end:
        ws.wait(duration(milliseconds=100))
        for s in rd.take(N=a.count - len(msgs)):
            if getattr(s, "sample_info", None) and s.sample_info.valid_data:
                msgs.append(to_jsonable(s))
    # What the matched writers announced in discovery (DCPSPublication): topic and type names,
    # as a ROS 2 subscriber's middleware sees them.
    writers = []
    for h in rd.get_matched_publications():
        ep = rd.get_matched_publication_data(h)
        if ep is not None:
            writers.append({"topic_name": ep.topic_name, "type_name": ep.type_name})
    out = {"ok": len(msgs) >= a.count, "topic": full, "dds_topic": dds_name, "type": ros_type,
           "dds_type": dds_type_name(ros_type), "matched_writers": writers,
           "reliability": reliability, "durability": durability, "count": len(msgs), "messages": msgs}
    if not out["ok"]:
        out["error"] = f"timeout after {a.timeout}s: got {len(msgs)} of {a.count} message(s) on {full}"
        out["exit_code"] = 3
    return out


# --------------------------------------------------------------------------------------------
def build_parser():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sp = p.add_subparsers(dest="cmd", required=True)

    s = sp.add_parser("subscribe", help="subscribe to gearbox topics and report statistics")
    s.add_argument("--ns", default="/gearbox")
    s.add_argument("--topics", required=True,
                   help="comma-separated TOPIC[=pkg/msg/Type][@reliable|@best_effort]; relative to --ns unless "
                        "starting with /; the type is inferred from the name unless given")
    s.add_argument("--duration", type=float, default=10.0)
    s.add_argument("--reliability", choices=["reliable", "best_effort"], default="reliable")
    s.add_argument("--durability", choices=["volatile", "transient_local"], default="volatile")
    s.add_argument("--depth", type=int, default=100, help="reader history depth (0 = keep all)")
    s.add_argument("--wait-match", type=float, default=10.0,
                   help="seconds to wait for every topic to have a publisher before timing starts (0 = do not wait)")
    s.add_argument("--samples-out", help="save accel samples + first indices to this .npz")
    s.add_argument("--spectrum", action="store_true")
    s.add_argument("--band", default="0:1e9", help="LO:HI Hz for --spectrum")
    s.add_argument("--spectrum-after", type=float, default=0.0,
                   help="use only blocks arriving this many seconds after the measurement started")
    s.add_argument("--max-points", type=int, default=200, help="decimate the state series to this many rows")
    s.add_argument("--allow-empty", action="store_true", help="do not fail when a topic got no message")

    q = sp.add_parser("params", help="rcl_interfaces parameter services, like `ros2 param`")
    q.add_argument("--node", required=True, help="node FQN, e.g. /gearbox/sim")
    q.add_argument("--mapping", choices=["enhanced", "cyclone"], default="enhanced",
                   help="enhanced = rmw_fastrtps_cpp (plain payload), cyclone = rmw_cyclonedds_cpp (16-byte header)")
    q.add_argument("--timeout", type=float, default=10.0)
    q.add_argument("--require-success", action="store_true",
                   help="set: exit 1 unless every parameter was accepted (default: report only)")
    q.add_argument("op", choices=list(SERVICES))
    q.add_argument("args", nargs="*")

    j = sp.add_parser("junk", help="malformed requests to every parameter service of a node")
    j.add_argument("--node", required=True)
    j.add_argument("--mapping", choices=["enhanced", "cyclone"], default="enhanced")
    j.add_argument("--count", type=int, default=60, help="rounds (each sends one request to every service)")
    j.add_argument("--interval", type=float, default=0.02, help="s between rounds")
    j.add_argument("--seed", type=int, default=1)
    j.add_argument("--timeout", type=float, default=10.0)

    d = sp.add_parser("discovery", help="nodes announced on ros_discovery_info")
    d.add_argument("--duration", type=float, default=3.0)
    d.add_argument("--expect", default="", help="comma-separated node FQNs that must be seen")

    e = sp.add_parser("echo", help="first N messages of a topic as JSON")
    e.add_argument("--topic", required=True)
    e.add_argument("--ns", default="/")
    e.add_argument("--type", help="pkg/msg/Type (default: inferred from the topic)")
    e.add_argument("--count", type=int, default=1)
    e.add_argument("--timeout", type=float, default=10.0)
    e.add_argument("--reliability", choices=["reliable", "best_effort"])
    e.add_argument("--durability", choices=["volatile", "transient_local"])
    e.add_argument("--depth", type=int, help="keep-last depth of the reader (default max(count, 10))")
    e.add_argument("--after-file", help="start (already imported) and create the reader only once this "
                   "file exists: a late subscriber whose Python start-up does not load the machine then")
    return p


def main(argv=None):
    parser = build_parser()
    try:
        a = parser.parse_args(argv)
    except SystemExit as e:
        if e.code:
            print(json.dumps({"ok": False, "error": "bad command line (see stderr)"}))
        raise
    try:
        out = {"subscribe": cmd_subscribe, "params": cmd_params, "junk": cmd_junk, "discovery": cmd_discovery,
               "echo": cmd_echo}[a.cmd](a)
        code = 0 if out.get("ok") else out.pop("exit_code", 1)
    except PeerError as e:
        out, code = {"ok": False, "error": str(e)}, e.code
    except Exception as e:  # DDS errors etc.: still one JSON object
        out, code = {"ok": False, "error": f"{type(e).__name__}: {e}"}, 1
    out["command"] = a.cmd
    if not out.get("ok"):
        log("ERROR:", out.get("error"))
    print(json.dumps(out))
    sys.stdout.flush()
    return code


if __name__ == "__main__":
    sys.exit(main())
