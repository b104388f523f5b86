#!/usr/bin/env python3
"""Our stand-in for `ros2 topic echo`: an independent DDS (Eclipse Cyclone DDS)
subscribing with the ROS 2 naming rules (topic rt/<name>, type pkg::msg::dds_::Type_).

    dds_echo.py DOMAIN COUNT TIMEOUT_S TOPIC:TYPE [TOPIC:TYPE ...]

TYPE is motion2vec_msgs/msg/Segment or std_msgs/msg/String. Loopback only. Prints
"ready" once subscribed, then one JSON line per sample, and exits after COUNT samples
in all (or the timeout, exit 1).
"""
import json
import os
import sys
import time
from dataclasses import asdict, dataclass

os.environ["CYCLONEDDS_URI"] = (
    "<CycloneDDS><Domain id='any'><General><Interfaces><NetworkInterface name='lo'/></Interfaces>"
    "</General><Discovery><ParticipantIndex>auto</ParticipantIndex><Peers><Peer address='127.0.0.1'/>"
    "</Peers></Discovery></Domain></CycloneDDS>"
)

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.idl.types import float32, int32, sequence, uint32, uint64  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class Segment(IdlStruct, typename="motion2vec_msgs::msg::dds_::Segment_"):
    header: Header
    frame_index: uint64
    label_index: int32
    surgeme: str
    gesture: str
    confidence: float32
    probabilities: sequence[float32]
    future_frames: uint32


@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str


TYPES = {"motion2vec_msgs/msg/Segment": Segment, "std_msgs/msg/String": String}


def main():
    domain, count, timeout = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
    dp = DomainParticipant(domain)
    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.Volatile,
              Policy.History.KeepLast(100))
    readers = []
    for spec in sys.argv[4:]:
        name, typename = spec.split(":")
        topic = Topic(dp, "rt" + name, TYPES[typename], qos=qos)
        readers.append((name, DataReader(dp, topic, qos=qos)))
    print("ready", flush=True)
    got, deadline = 0, time.time() + timeout
    while got < count and time.time() < deadline:
        for name, reader in readers:
            for sample in reader.take(N=100):
                print(json.dumps({"topic": name, "msg": asdict(sample)}), flush=True)
                got += 1
        time.sleep(0.005)
    sys.exit(0 if got >= count else 1)


if __name__ == "__main__":
    main()
