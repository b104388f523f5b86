#!/usr/bin/env python3
"""The rosbags side of `m2v bag bench` (run by it, in the same run).

    bench_rosbags.py WORKDIR SOURCE_NONE.mcap FILE_zstd.mcap FILE_lz4.mcap FILE_none.mcap

Takes the frames from the uncompressed bag m2v wrote, serialises and writes them with
rosbags' Writer (MCAP, zstd chunks and none: rosbags cannot write lz4), and reads the three
bags m2v wrote with AnyReader, deserialising every Image. Prints JSON of seconds.
"""
import json
import sys
import time
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore


def frames(src):
    """The Image messages (deserialised, outside the timing: both sides time serialise + write)."""
    out = []
    with AnyReader([Path(src)]) as r:
        for conn, t, raw in r.messages():
            out.append((t, r.deserialize(raw, conn.msgtype)))
    return out


def write(path, msgs, compress):
    ts = get_typestore(Stores.ROS2_HUMBLE)
    t0 = time.perf_counter()
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    if compress:
        w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with w:
        conn = w.add_connection("/stereo/left/image_raw", "sensor_msgs/msg/Image", typestore=ts)
        for t, msg in msgs:
            w.write(conn, t, ts.serialize_cdr(msg, "sensor_msgs/msg/Image"))
    return time.perf_counter() - t0


def read(path):
    t0 = time.perf_counter()
    n = 0
    with AnyReader([Path(path)]) as r:
        for conn, t, raw in r.messages():
            n += len(r.deserialize(raw, conn.msgtype).data)
    return time.perf_counter() - t0, n


def main():
    work, src, zst, lz4, none = sys.argv[1:6]
    msgs = frames(src)
    res = {
        "write_zstd_s": write(Path(work) / "rosbags_zstd", msgs, True),
        "write_none_s": write(Path(work) / "rosbags_none", msgs, False),
    }
    for name, path in (("zstd", zst), ("lz4", lz4), ("none", none)):
        secs, n = read(path)
        res[f"read_{name}_s"] = secs
        res[f"read_{name}_bytes"] = n
    print(json.dumps(res))


if __name__ == "__main__":
    main()
