#!/usr/bin/env python3
"""Golden CDR fixtures for motion2vec-msgs, serialised by rosbags (an independent implementation).

    python msgs/tests/golden/make_fixtures.py [OUT_DIR]     # default: this directory

Writes values.json (the field values of every case) and <case>.cdr (rosbags'
little-endian CDR with the 00 01 00 00 header) for each case. The Rust test
`msgs/tests/golden.rs` decodes values.json into our structs, encodes them and
compares byte for byte; `tests/python/test_golden.py` reruns this script and
checks the committed fixtures are what rosbags writes today.

The custom types are registered from our own msgs/msg/*.msg through rosbags'
msg parser, so this also checks that those files parse.
"""
import json
import sys
from pathlib import Path

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

HERE = Path(__file__).resolve().parent
MSG_DIR = HERE.parent.parent / "msg"


def typestore():
    ts = get_typestore(Stores.ROS2_HUMBLE)
    types = {}
    for path in sorted(MSG_DIR.glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"motion2vec_msgs/msg/{path.stem}"))
    ts.register(types)
    return ts


def t(sec, nanosec):
    return {"sec": sec, "nanosec": nanosec}


def h(sec, nanosec, frame_id):
    return {"stamp": t(sec, nanosec), "frame_id": frame_id}


# (case name, ROS type, field values). f32 values are exact binary fractions so
# JSON carries them without rounding.
CASES = [
    ("time_basic", "builtin_interfaces/msg/Time", t(1_700_000_000, 123_456_789)),
    ("time_edge", "builtin_interfaces/msg/Time", t(-1, 999_999_999)),
    ("header_basic", "std_msgs/msg/Header", h(12, 500, "camera_left_optical")),
    ("header_edge", "std_msgs/msg/Header", h(0, 0, "")),
    ("string_basic", "std_msgs/msg/String", {"data": "PUSH-N-T"}),
    ("string_edge", "std_msgs/msg/String", {"data": "nadel \u00fcberf\u00fchrt \u2192 G4"}),
    ("clock_basic", "rosgraph_msgs/msg/Clock", {"clock": t(1_700_000_123, 5)}),
    ("image_basic", "sensor_msgs/msg/Image", {
        "header": h(3, 33_333_333, "left"), "height": 2, "width": 3, "encoding": "rgb8",
        "is_bigendian": 0, "step": 9, "data": list(range(0, 18 * 13, 13))}),
    ("image_edge", "sensor_msgs/msg/Image", {
        "header": h(0, 1, "r"), "height": 1, "width": 5, "encoding": "mono8",
        "is_bigendian": 0, "step": 5, "data": [255, 0, 7, 128, 1]}),
    ("compressed_image_basic", "sensor_msgs/msg/CompressedImage", {
        "header": h(3, 33_333_333, "camera_left_optical"), "format": "rgb8; jpeg compressed bgr8",
        "data": [255, 216, 255, 224, 0, 16, 74, 70, 73, 70, 0, 255, 217]}),
    ("compressed_image_edge", "sensor_msgs/msg/CompressedImage", {
        "header": h(0, 0, ""), "format": "", "data": []}),
    ("joint_state_basic", "sensor_msgs/msg/JointState", {
        "header": h(7, 250_000_000, ""),
        "name": ["PSM1_outer_yaw", "PSM1_outer_pitch", "PSM1_outer_insertion"],
        "position": [0.1, -0.25, 0.123456789012345], "velocity": [1e-9, 2.5, -3.0],
        "effort": []}),
    ("joint_state_edge", "sensor_msgs/msg/JointState", {
        "header": h(1, 2, "x"), "name": [], "position": [], "velocity": [], "effort": []}),
    ("point_basic", "geometry_msgs/msg/Point", {"x": 0.01, "y": -0.02, "z": 0.1234}),
    ("quaternion_basic", "geometry_msgs/msg/Quaternion",
     {"x": 0.0, "y": 0.7071067811865476, "z": 0.0, "w": 0.7071067811865476}),
    ("pose_basic", "geometry_msgs/msg/Pose", {
        "position": {"x": 1.0, "y": 2.0, "z": 3.0},
        "orientation": {"x": 0.5, "y": 0.5, "z": 0.5, "w": 0.5}}),
    ("pose_stamped_basic", "geometry_msgs/msg/PoseStamped", {
        "header": h(100, 0, "PSM1_base"),
        "pose": {"position": {"x": -0.05, "y": 0.002, "z": -0.12},
                 "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}}),
    ("embedding_basic", "motion2vec_msgs/msg/Embedding", {
        "header": h(42, 333_333_333, "left"), "frame_index": 126, "model_id": "a1b2c3d4",
        "vector": [0.5, -0.5, 0.5, -0.5, 0.0, 0.25, -0.125, 0.0625]}),
    ("embedding_edge", "motion2vec_msgs/msg/Embedding", {
        "header": h(0, 0, ""), "frame_index": 18_446_744_073_709_551_615, "model_id": "",
        "vector": []}),
    ("segment_basic", "motion2vec_msgs/msg/Segment", {
        "header": h(42, 333_333_333, "left"), "frame_index": 126, "label_index": 3,
        "surgeme": "PUSH-N-T", "gesture": "G3", "confidence": 0.75,
        "probabilities": [0.0, 0.0625, 0.0625, 0.75, 0.125], "future_frames": 63}),
    ("segment_edge", "motion2vec_msgs/msg/Segment", {
        "header": h(5, 0, ""), "frame_index": 0, "label_index": -1, "surgeme": "IDLE",
        "gesture": "IDLE", "confidence": 1.0, "probabilities": [], "future_frames": 0}),
]

ARRAY_DTYPES = {"data": np.uint8, "position": np.float64, "velocity": np.float64,
                "effort": np.float64, "vector": np.float32, "probabilities": np.float32}


def build(ts, typename, values):
    kwargs = {}
    for name, (nodetype, desc) in ts.get_msgdef(typename).fields:
        v = values[name]
        if isinstance(v, dict):
            # a nested message: desc is its full type name
            kwargs[name] = build(ts, desc, v)
        elif name in ARRAY_DTYPES and isinstance(v, list):
            kwargs[name] = np.array(v, dtype=ARRAY_DTYPES[name])
        else:
            kwargs[name] = v
    return ts.types[typename](**kwargs)


def main():
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else HERE
    out.mkdir(parents=True, exist_ok=True)
    ts = typestore()
    values = {}
    for case, typename, fields in CASES:
        msg = build(ts, typename, fields)
        raw = bytes(ts.serialize_cdr(msg, typename))
        assert raw[:4] == b"\x00\x01\x00\x00", raw[:4]
        back = ts.deserialize_cdr(raw, typename)
        assert bytes(ts.serialize_cdr(back, typename)) == raw
        (out / f"{case}.cdr").write_bytes(raw)
        values[case] = {"type": typename, "fields": fields}
    (out / "values.json").write_text(json.dumps(values, indent=1, sort_keys=True) + "\n")
    print(f"wrote {len(CASES)} cases to {out}")


if __name__ == "__main__":
    main()
