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
from dataclasses import asdict

# loopback only, whatever the caller's environment says (ros_types sets it when unset)
os.environ.pop("CYCLONEDDS_URI", None)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from ros_types import Segment, String  # noqa: E402

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402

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
