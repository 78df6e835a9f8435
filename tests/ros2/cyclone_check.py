#!/usr/bin/env python3
"""Check epuckd's ROS 2 node with an independent DDS implementation (Eclipse Cyclone DDS).

The ROS 2 message types are declared here as Cyclone IDL dataclasses under their DDS names
(`pkg::msg::dds_::Type_`), topics carry ROS 2's `rt/` prefix. Two phases on the simulator:

1. `--system teleop`: every topic arrives with the documented frames, units and ranges;
   a `cmd_vel` published here moves the robot (odometry grows), and it stops once no
   `cmd_vel` came for the timeout.
2. `--system sie`: the AIS topics (antigen, alpha, beta, P and C with labelled layouts).

Exit status 0 when every check passed; the last line is `N passed, 0 failed`.
Usage: cyclone_check.py EPUCKD_BINARY DOMAIN_ID
"""

import json
import math
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float32, float64, int32, sequence, uint8, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


def ros_type(pkg, name):
    return f"{pkg}::msg::dds_::{name}_"


@dataclass
class Time(IdlStruct, typename=ros_type("builtin_interfaces", "Time")):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename=ros_type("std_msgs", "Header")):
    stamp: Time
    frame_id: str


@dataclass
class Vector3(IdlStruct, typename=ros_type("geometry_msgs", "Vector3")):
    x: float64
    y: float64
    z: float64


@dataclass
class Point(IdlStruct, typename=ros_type("geometry_msgs", "Point")):
    x: float64
    y: float64
    z: float64


@dataclass
class Quaternion(IdlStruct, typename=ros_type("geometry_msgs", "Quaternion")):
    x: float64
    y: float64
    z: float64
    w: float64


@dataclass
class Pose(IdlStruct, typename=ros_type("geometry_msgs", "Pose")):
    position: Point
    orientation: Quaternion


@dataclass
class PoseWithCovariance(IdlStruct, typename=ros_type("geometry_msgs", "PoseWithCovariance")):
    pose: Pose
    covariance: array[float64, 36]


@dataclass
class Twist(IdlStruct, typename=ros_type("geometry_msgs", "Twist")):
    linear: Vector3
    angular: Vector3


@dataclass
class TwistWithCovariance(IdlStruct, typename=ros_type("geometry_msgs", "TwistWithCovariance")):
    twist: Twist
    covariance: array[float64, 36]


@dataclass
class Odometry(IdlStruct, typename=ros_type("nav_msgs", "Odometry")):
    header: Header
    child_frame_id: str
    pose: PoseWithCovariance
    twist: TwistWithCovariance


@dataclass
class Transform(IdlStruct, typename=ros_type("geometry_msgs", "Transform")):
    translation: Vector3
    rotation: Quaternion


@dataclass
class TransformStamped(IdlStruct, typename=ros_type("geometry_msgs", "TransformStamped")):
    header: Header
    child_frame_id: str
    transform: Transform


@dataclass
class TFMessage(IdlStruct, typename=ros_type("tf2_msgs", "TFMessage")):
    transforms: sequence[TransformStamped]


@dataclass
class Range(IdlStruct, typename=ros_type("sensor_msgs", "Range")):
    header: Header
    radiation_type: uint8
    field_of_view: float32
    min_range: float32
    max_range: float32
    range: float32


@dataclass
class Illuminance(IdlStruct, typename=ros_type("sensor_msgs", "Illuminance")):
    header: Header
    illuminance: float64
    variance: float64


@dataclass
class Image(IdlStruct, typename=ros_type("sensor_msgs", "Image")):
    header: Header
    height: uint32
    width: uint32
    encoding: str
    is_bigendian: uint8
    step: uint32
    data: sequence[uint8]


@dataclass
class RegionOfInterest(IdlStruct, typename=ros_type("sensor_msgs", "RegionOfInterest")):
    x_offset: uint32
    y_offset: uint32
    height: uint32
    width: uint32
    do_rectify: bool


@dataclass
class CameraInfo(IdlStruct, typename=ros_type("sensor_msgs", "CameraInfo")):
    header: Header
    height: uint32
    width: uint32
    distortion_model: str
    d: sequence[float64]
    k: array[float64, 9]
    r: array[float64, 9]
    p: array[float64, 12]
    binning_x: uint32
    binning_y: uint32
    roi: RegionOfInterest


@dataclass
class Int32(IdlStruct, typename=ros_type("std_msgs", "Int32")):
    data: int32


@dataclass
class String(IdlStruct, typename=ros_type("std_msgs", "String")):
    data: str


@dataclass
class MultiArrayDimension(IdlStruct, typename=ros_type("std_msgs", "MultiArrayDimension")):
    label: str
    size: uint32
    stride: uint32


@dataclass
class MultiArrayLayout(IdlStruct, typename=ros_type("std_msgs", "MultiArrayLayout")):
    dim: sequence[MultiArrayDimension]
    data_offset: uint32


@dataclass
class Float32MultiArray(IdlStruct, typename=ros_type("std_msgs", "Float32MultiArray")):
    layout: MultiArrayLayout
    data: sequence[float32]


@dataclass
class KeyValue(IdlStruct, typename=ros_type("diagnostic_msgs", "KeyValue")):
    key: str
    value: str


@dataclass
class DiagnosticStatus(IdlStruct, typename=ros_type("diagnostic_msgs", "DiagnosticStatus")):
    level: uint8
    name: str
    message: str
    hardware_id: str
    values: sequence[KeyValue]


@dataclass
class DiagnosticArray(IdlStruct, typename=ros_type("diagnostic_msgs", "DiagnosticArray")):
    header: Header
    status: sequence[DiagnosticStatus]


@dataclass
class Clock(IdlStruct, typename=ros_type("rosgraph_msgs", "Clock")):
    clock: Time


# ROS 2's wire format is classic CDR (XCDR1): say so on both sides.
CDR1 = Policy.DataRepresentation(use_cdrv0_representation=True)
BEST_EFFORT = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(50), CDR1)
LATCHED = Qos(
    Policy.Reliability.Reliable(duration(seconds=1)),
    Policy.Durability.TransientLocal,
    Policy.History.KeepLast(10),
    CDR1,
)
RELIABLE_OUT = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(1), CDR1)

PASSED = 0
FAILED = 0


def check(cond, what):
    global PASSED, FAILED
    if cond:
        PASSED += 1
        print(f"ok: {what}", flush=True)
    else:
        FAILED += 1
        print(f"FAILED: {what}", flush=True)


class Node:
    """The subscriber side: one reader per topic, samples collected by polling."""

    def __init__(self, domain):
        self.dp = DomainParticipant(domain)
        self.readers = {}
        self.samples = {}

    def sub(self, topic, ty, qos=BEST_EFFORT):
        t = Topic(self.dp, "rt/" + topic, ty)
        self.readers[topic] = (DataReader(self.dp, t, qos=qos), ty)
        self.samples[topic] = []

    def poll(self):
        for name, (r, ty) in self.readers.items():
            for s in r.take(N=100):
                # Disposal notices at the writer's end carry no data.
                if isinstance(s, ty):
                    self.samples[name].append(s)

    def wait_for(self, topics, timeout_s, proc):
        t_end = time.monotonic() + timeout_s
        while time.monotonic() < t_end:
            self.poll()
            if all(self.samples[t] for t in topics):
                return True
            if proc.poll() is not None:
                return False
            time.sleep(0.05)
        return False

    def clear(self):
        self.poll()
        for k in self.samples:
            self.samples[k] = []


def start_epuckd(binary, system, tmp):
    env = dict(os.environ)
    env["RUST_LOG"] = env.get("RUST_LOG", "info")
    log = open(os.path.join(tmp, f"epuckd-{system}.log"), "w")
    args = [
        binary,
        "--transport", "sim",
        "--world", "pen",
        "--system", system,
        "--ros2",
        "--seed", "7",
    ]
    return subprocess.Popen(args, env=env, stdout=log, stderr=subprocess.STDOUT), log


def stop_epuckd(proc, node=None, timeout_s=60):
    proc.send_signal(signal.SIGTERM)
    t_end = time.monotonic() + timeout_s
    while proc.poll() is None and time.monotonic() < t_end:
        if node:
            node.poll()
        time.sleep(0.05)
    if proc.poll() is None:
        proc.kill()
        proc.wait()
        return None
    return proc.returncode


def header_ok(h, frame):
    return h.frame_id == frame and h.stamp.sec >= 0 and 0 <= h.stamp.nanosec < 1_000_000_000


def stamp_s(h):
    return h.stamp.sec + h.stamp.nanosec * 1e-9


def teleop_phase(binary, domain, tmp):
    node = Node(domain)
    for i in range(8):
        node.sub(f"ps{i}", Range)
        node.sub(f"ls{i}", Illuminance)
    node.sub("image_raw", Image)
    node.sub("camera_info", CameraInfo)
    node.sub("odom", Odometry)
    node.sub("tf", TFMessage)
    node.sub("tf_static", TFMessage, LATCHED)
    node.sub("run", String, LATCHED)
    node.sub("diagnostics", DiagnosticArray)
    node.sub("clock", Clock)
    node.sub("ais/antigen", Int32)
    cmd = DataWriter(node.dp, Topic(node.dp, "rt/cmd_vel", Twist), qos=RELIABLE_OUT)

    proc, log = start_epuckd(binary, "teleop", tmp)
    try:
        wanted = [f"ps{i}" for i in range(8)] + [f"ls{i}" for i in range(8)] + [
            "image_raw", "camera_info", "odom", "tf", "tf_static", "run", "diagnostics", "clock",
        ]
        got = node.wait_for(wanted, 120, proc)
        missing = [t for t in wanted if not node.samples[t]]
        check(got, f"teleop: every topic arrives (missing: {missing})")
        if not got:
            return

        # Range: infrared, frame psN, SI units, REP-117 +inf or a value in range.
        for i in range(8):
            r = node.samples[f"ps{i}"][-1]
            rng_ok = math.isinf(r.range) and r.range > 0 or r.min_range <= r.range <= r.max_range
            check(
                header_ok(r.header, f"ps{i}") and r.radiation_type == 1
                and math.isclose(r.max_range, 0.07, rel_tol=1e-6) and r.min_range == 0.0
                and 0 < r.field_of_view < 1 and rng_ok,
                f"ps{i}: Range frame/type/limits/value ({r.header.frame_id}, {r.range})",
            )
        ls = node.samples["ls0"][-1]
        check(header_ok(ls.header, "ps0") and 0 <= ls.illuminance <= 4095 and not math.isnan(ls.illuminance),
              f"ls0: Illuminance raw ambient 0..4095 in frame ps0 ({ls.illuminance})")
        img = node.samples["image_raw"][-1]
        check(header_ok(img.header, "camera") and img.encoding == "rgb8" and (img.width, img.height) == (15, 3)
              and img.step == 45 and len(img.data) == 135 and img.is_bigendian == 0,
              f"image_raw: rgb8 15x3 in frame camera ({img.width}x{img.height} {img.encoding})")
        ci = node.samples["camera_info"][-1]
        check(header_ok(ci.header, "camera") and (ci.width, ci.height) == (15, 3) and ci.k[0] > 0
              and ci.k[8] == 1.0 and math.isclose(ci.k[2], 7.5) and ci.distortion_model == "plumb_bob",
              f"camera_info: pinhole for 15x3 (fx={ci.k[0]:.2f})")
        st = node.samples["tf_static"][-1]
        children = sorted(t.child_frame_id for t in st.transforms)
        check(children == sorted([f"ps{i}" for i in range(8)] + ["camera"])
              and all(t.header.frame_id == "base_link" for t in st.transforms),
              f"tf_static: base_link -> ps0..7, camera ({children})")
        ps2 = next(t for t in st.transforms if t.child_frame_id == "ps2")
        q = ps2.transform.rotation
        yaw = 2 * math.atan2(q.z, q.w)
        check(math.isclose(yaw, -math.pi / 2, abs_tol=1e-6) and ps2.transform.translation.y < 0,
              f"tf_static: ps2 faces right (yaw {yaw:.3f})")
        tf = node.samples["tf"][-1]
        check(len(tf.transforms) == 1 and tf.transforms[0].header.frame_id == "odom"
              and tf.transforms[0].child_frame_id == "base_link", "tf: odom -> base_link")
        od = node.samples["odom"][-1]
        check(header_ok(od.header, "odom") and od.child_frame_id == "base_link", "odom: odom -> base_link")
        check(abs(od.twist.twist.linear.x) < 1e-9 and abs(od.twist.twist.angular.z) < 1e-9,
              f"odom: robot stands still at start (v={od.twist.twist.linear.x})")
        runs = [json.loads(s.data) for s in node.samples["run"]]
        check(any(r.get("event") == "run_start" and r.get("run") == 1 for r in runs), f"run: run_start line ({runs})")
        diag = node.samples["diagnostics"][-1]
        keys = {kv.key for s in diag.status for kv in s.values}
        check(diag.status and diag.status[0].hardware_id == "sim:pen"
              and {"latency_ms", "link_faults", "missed_ticks"} <= keys, f"diagnostics: link figures ({sorted(keys)})")
        clocks = [stamp_s(Header(stamp=c.clock, frame_id="")) for c in node.samples["clock"]]
        check(all(b >= a for a, b in zip(clocks, clocks[1:])), "clock: simulated time is monotonic")
        check(not node.samples["ais/antigen"], "teleop: no AIS topics")

        # Drive: 0.05 m/s forward while turning slowly, 10 Hz for 2.5 s.
        node.clear()
        x0 = od.pose.pose.position.x
        y0 = od.pose.pose.position.y
        t_end = time.monotonic() + 2.5
        while time.monotonic() < t_end:
            cmd.write(Twist(linear=Vector3(0.05, 0.0, 0.0), angular=Vector3(0.0, 0.0, 0.2)))
            node.poll()
            time.sleep(0.1)
        node.poll()
        moving = [o for o in node.samples["odom"] if o.twist.twist.linear.x > 0.02]
        check(len(moving) >= 3, f"cmd_vel: the robot moves ({len(moving)} odom samples above 2 cm/s)")
        if moving:
            # Each twist is one cycle's distance over that cycle's stamp difference: the
            # stamps jitter with the machine's load, so the median is compared, loosely.
            v = statistics.median(o.twist.twist.linear.x for o in moving)
            w = statistics.median(o.twist.twist.angular.z for o in moving)
            check(math.isclose(v, 0.05, rel_tol=0.2) and math.isclose(w, 0.2, rel_tol=0.25),
                  f"odom twist follows cmd_vel (median v={v:.4f} m/s, w={w:.4f} rad/s)")
        last = node.samples["odom"][-1] if node.samples["odom"] else od
        dist = math.hypot(last.pose.pose.position.x - x0, last.pose.pose.position.y - y0)
        check(dist > 0.05, f"odom: the pose advanced {dist:.3f} m")

        # Silence: after the 0.5 s timeout the robot stops.
        time.sleep(1.5)
        node.clear()
        time.sleep(1.0)
        node.poll()
        after = node.samples["odom"]
        check(after and all(abs(o.twist.twist.linear.x) < 1e-9 and abs(o.twist.twist.angular.z) < 1e-9 for o in after),
              f"cmd_vel timeout: the robot stopped ({len(after)} odom samples, all still)")
    finally:
        rc = stop_epuckd(proc, node)
        log.close()
    check(rc == 0, f"teleop: epuckd exits 0 on SIGTERM (status {rc})")
    runs = [json.loads(s.data) for s in node.samples["run"]]
    check(any(r.get("event") == "run_end" for r in runs), "run: run_end line at shutdown")


def ais_phase(binary, domain, tmp):
    node = Node(domain)
    for t in ("ais/antigen", "ais/alpha", "ais/beta"):
        node.sub(t, Int32)
    node.sub("ais/p", Float32MultiArray)
    node.sub("ais/c", Float32MultiArray)
    node.sub("ps0", Range)
    proc, log = start_epuckd(binary, "sie", tmp)
    try:
        wanted = ["ais/antigen", "ais/alpha", "ais/beta", "ais/p", "ais/c", "ps0"]
        got = node.wait_for(wanted, 120, proc)
        check(got, f"sie: AIS topics arrive (missing: {[t for t in wanted if not node.samples[t]]})")
        if not got:
            return
        sets = node.samples["ais/p"][-1].layout.dim[0].size
        antigens = node.samples["ais/p"][-1].layout.dim[1].size
        a = [m.data for m in node.samples["ais/antigen"]]
        check(all(0 <= x < antigens for x in a), f"ais/antigen within the {antigens} antigens ({sorted(set(a))})")
        for t in ("ais/alpha", "ais/beta"):
            v = [m.data for m in node.samples[t]]
            check(all(0 <= x < sets for x in v), f"{t} is one of the {sets} set indices ({sorted(set(v))})")
        for t in ("ais/p", "ais/c"):
            m = node.samples[t][-1]
            dims = m.layout.dim
            ok = (len(dims) == 2 and dims[0].label == "set" and dims[1].label == "antigen"
                  and dims[0].stride == dims[0].size * dims[1].size and dims[1].stride == dims[1].size
                  and len(m.data) == dims[0].stride and all(math.isfinite(x) for x in m.data))
            check(ok, f"{t}: layout set x antigen ({[(d.label, d.size, d.stride) for d in dims]}, {len(m.data)} values)")
    finally:
        rc = stop_epuckd(proc, node)
        log.close()
    check(rc == 0, f"sie: epuckd exits 0 on SIGTERM (status {rc})")


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    binary, domain = sys.argv[1], int(sys.argv[2])
    with tempfile.TemporaryDirectory() as tmp:
        try:
            teleop_phase(binary, domain, tmp)
            ais_phase(binary, domain, tmp)
        finally:
            if FAILED:
                for f in sorted(os.listdir(tmp)):
                    print(f"--- {f} (last lines)")
                    with open(os.path.join(tmp, f)) as fh:
                        print("".join(fh.readlines()[-30:]))
    print(f"{PASSED} passed, {FAILED} failed")
    return 1 if FAILED else 0


if __name__ == "__main__":
    sys.exit(main())
