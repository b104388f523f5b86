#!/usr/bin/env python3
"""Bags between us and the independent readers/writers (run by tests/tests/bag_interop.rs).

    bag_interop.py check BAG VALUES.json   # decode every message with rosbags AnyReader
                                           # and mcap-ros2-support; compare with the values
    bag_interop.py write OUT_DIR VALUES.json  # write a rosbag2 MCAP bag with rosbags' Writer

Topics are /golden/<case>; each message's fields must equal values.json's case.
Prints one JSON line with per-reader counts.
"""
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "msgs/tests/golden"))
import make_fixtures  # noqa: E402  (the golden typestore and message builder)


def ros2_messages(path):
    """Every message of an MCAP decoded by mcap-ros2-support (its DecoderFactory)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        yield from make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()


def plain(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (bytes, bytearray, memoryview)):
        return list(bytes(obj))
    if isinstance(obj, (list, tuple)):
        return [plain(x) for x in obj]
    if hasattr(obj, "__dataclass_fields__"):
        return {k: plain(getattr(obj, k)) for k in obj.__dataclass_fields__ if k != "__msgtype__"}
    if hasattr(obj, "__slots__"):
        return {k: plain(getattr(obj, k)) for k in obj.__slots__}
    return obj


def same(a, b):
    if isinstance(a, float) or isinstance(b, float):
        return math.isclose(float(a), float(b), rel_tol=0, abs_tol=0) or float(a) == float(b)
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return a == b


def check(bag, values):
    from rosbags.highlevel import AnyReader

    counts = {"rosbags": 0, "mcap_ros2": 0}
    with AnyReader([Path(bag)]) as reader:
        for conn, _t, raw in reader.messages():
            case = conn.topic.removeprefix("/golden/")
            if case not in values:
                continue
            got = plain(reader.deserialize(raw, conn.msgtype))
            if conn.msgtype != values[case]["type"] or not same(got, values[case]["fields"]):
                sys.exit(f"rosbags: {conn.topic}: {got} != {values[case]['fields']}")
            counts["rosbags"] += 1
    mcap_file = Path(bag)
    if mcap_file.is_dir():
        mcap_file = next(mcap_file.glob("*.mcap"))
    for m in ros2_messages(mcap_file):
        case = m.channel.topic.removeprefix("/golden/")
        if case not in values:
            continue
        got = plain(m.decoded_message)
        if not same(got, values[case]["fields"]):
            sys.exit(f"mcap-ros2-support: {m.channel.topic}: {got} != {values[case]['fields']}")
        counts["mcap_ros2"] += 1
    print(json.dumps(counts))


def write(out, values):
    from rosbags.rosbag2 import StoragePlugin, Writer

    ts = make_fixtures.typestore()
    n = 0
    with Writer(Path(out), version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for k in range(3):
            for case, v in sorted(values.items()):
                if case not in conns:
                    conns[case] = w.add_connection(f"/golden/{case}", v["type"], typestore=ts)
                msg = make_fixtures.build(ts, v["type"], v["fields"])
                w.write(conns[case], 1_000_000_000 + 1000 * n, bytes(ts.serialize_cdr(msg, v["type"])))
                n += 1
    print(json.dumps({"written": n}))


if __name__ == "__main__":
    cmd, path, values_path = sys.argv[1:4]
    vals = json.loads(Path(values_path).read_text())
    {"check": check, "write": write}[cmd](path, vals)
