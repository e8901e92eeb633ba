"""A ROS 2 subscriber made of Eclipse Cyclone DDS (PyPI `cyclonedds`) and nothing else: it declares the
ROS 2 message types as IDL structs under their DDS names (`pkg::msg::dds_::Name_`), subscribes to the
topics radartrack publishes with the QoS a ROS 2 node uses by default, and prints what it received as
one JSON line on standard output (float64 values as their bit patterns, so nothing is lost in JSON).

Readers and their QoS (what rclcpp/rclpy give a subscription):
- `<ns>/phase/twist`, `<ns>/doppler/twist`, `/diagnostics`: ROS 2 default, reliable, keep last 10, volatile.
- `<ns>/points`: the sensor-data profile, best effort, keep last 5, volatile.
- `<ns>/points` again with the default (reliable) profile: a best-effort writer never matches it, so it
  should receive nothing; reported as `points_reliable`.

Stops when every wanted count is reached, after --leave-after twists (a subscriber that leaves early),
after --idle seconds without a message once something came, or at --timeout.

Run with CYCLONEDDS_URI restricting Cyclone to the loopback interface (the test sets it).
"""

import argparse
import json
import struct
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float64, int32, sequence, uint8, uint32
from cyclonedds.sub import DataReader, InvalidSample
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3
    angular: Vector3


@dataclass
class TwistWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    twist: Twist
    covariance: array[float64, 36]


@dataclass
class TwistWithCovarianceStamped(
    IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovarianceStamped_"
):
    header: Header
    twist: TwistWithCovariance


@dataclass
class PointField(IdlStruct, typename="sensor_msgs::msg::dds_::PointField_"):
    name: str
    offset: uint32
    datatype: uint8
    count: uint32


@dataclass
class PointCloud2(IdlStruct, typename="sensor_msgs::msg::dds_::PointCloud2_"):
    header: Header
    height: uint32
    width: uint32
    fields: sequence[PointField]
    is_bigendian: bool
    point_step: uint32
    row_step: uint32
    data: sequence[uint8]
    is_dense: bool


@dataclass
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str
    value: str


@dataclass
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    level: uint8
    name: str
    message: str
    hardware_id: str
    values: sequence[KeyValue]


@dataclass
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: Header
    status: sequence[DiagnosticStatus]


# rmw_qos_profile_default and rmw_qos_profile_sensor_data.
ROS_DEFAULT = Qos(
    Policy.Reliability.Reliable(duration(milliseconds=100)),
    Policy.History.KeepLast(10),
    Policy.Durability.Volatile,
)
SENSOR_DATA = Qos(
    Policy.Reliability.BestEffort,
    Policy.History.KeepLast(5),
    Policy.Durability.Volatile,
)


def stamp(h):
    return {"sec": h.stamp.sec, "nanosec": h.stamp.nanosec, "frame_id": h.frame_id}


def bits(values):
    """float64 values as their IEEE-754 bit patterns (integers), so JSON carries them exactly."""
    return [struct.unpack("<Q", struct.pack("<d", v))[0] for v in values]


def twist_json(m):
    t = m.twist.twist
    return {
        **stamp(m.header),
        "linear": bits([t.linear.x, t.linear.y, t.linear.z]),
        "angular": bits([t.angular.x, t.angular.y, t.angular.z]),
        "covariance": bits(m.twist.covariance),
    }


def cloud_json(m):
    return {
        **stamp(m.header),
        "height": m.height,
        "width": m.width,
        "fields": [[f.name, f.offset, f.datatype, f.count] for f in m.fields],
        "is_bigendian": m.is_bigendian,
        "point_step": m.point_step,
        "row_step": m.row_step,
        "data": bytes(m.data).hex(),
        "is_dense": m.is_dense,
    }


def diagnostics_json(m):
    return {
        **stamp(m.header),
        "status": [
            {
                "level": s.level,
                "name": s.name,
                "message": s.message,
                "hardware_id": s.hardware_id,
                "values": {kv.key: kv.value for kv in s.values},
            }
            for s in m.status
        ],
    }


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--domain", type=int, required=True)
    p.add_argument("--namespace", default="/radartrack")
    p.add_argument("--twists", type=int, default=0, help="wanted on each twist topic")
    p.add_argument("--points", type=int, default=0)
    p.add_argument("--diagnostics", type=int, default=0)
    p.add_argument("--leave-after", type=int, default=0, help="leave after this many twists")
    p.add_argument("--idle", type=float, default=0.0)
    p.add_argument("--timeout", type=float, default=60.0)
    a = p.parse_args()

    ns = a.namespace.rstrip("/")
    dp = DomainParticipant(a.domain)
    readers = {
        "phase": (DataReader(dp, Topic(dp, f"rt{ns}/phase/twist", TwistWithCovarianceStamped), qos=ROS_DEFAULT), twist_json),
        "doppler": (DataReader(dp, Topic(dp, f"rt{ns}/doppler/twist", TwistWithCovarianceStamped), qos=ROS_DEFAULT), twist_json),
        "points": (DataReader(dp, Topic(dp, f"rt{ns}/points", PointCloud2), qos=SENSOR_DATA), cloud_json),
        "diagnostics": (DataReader(dp, Topic(dp, "rt/diagnostics", DiagnosticArray), qos=ROS_DEFAULT), diagnostics_json),
    }
    points_topic = readers["points"][0].topic
    reliable_points = DataReader(dp, points_topic, qos=ROS_DEFAULT)
    got = {k: [] for k in readers}
    points_reliable = 0
    matched = {k: 0 for k in readers}
    wanted = {"phase": a.twists, "doppler": a.twists, "points": a.points, "diagnostics": a.diagnostics}
    start = time.monotonic()
    last_message = None
    reason = "timeout"
    while time.monotonic() - start < a.timeout:
        fresh = False
        for k, (r, conv) in readers.items():
            matched[k] = max(matched[k], r.get_subscription_matched_status().current_count)
            for m in r.take(N=64):
                # A writer that goes away shows as an invalid sample (its instance's state), not data.
                if not isinstance(m, InvalidSample):
                    got[k].append(conv(m))
                    fresh = True
        points_reliable += sum(
            1 for m in reliable_points.take(N=64) if not isinstance(m, InvalidSample)
        )
        now = time.monotonic()
        if fresh:
            last_message = now
        if a.leave_after and len(got["phase"]) + len(got["doppler"]) >= a.leave_after:
            reason = "left"
            break
        if any(wanted.values()) and all(len(got[k]) >= n for k, n in wanted.items()):
            reason = "complete"
            break
        if a.idle and last_message is not None and now - last_message > a.idle:
            reason = "idle"
            break
        time.sleep(0.01)
    out = {
        "reason": reason,
        **got,
        "points_reliable": points_reliable,
        "points_reliable_matched": reliable_points.get_subscription_matched_status().current_count,
        "matched": matched,
    }
    print(json.dumps(out))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
