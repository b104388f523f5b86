#!/usr/bin/env python3
"""Independent Zenoh peer (eclipse-zenoh) for tools/transport-bench: listens on
tcp/127.0.0.1:17611 (the port the bench's own subscriber would take; run it instead of
that subscriber), takes every sample under 0/stereo/left/image_raw/** and decodes it as
sensor_msgs/msg/Image with rosbags' CDR. Prints counts, the first error, the key seen.

    python zenoh_peer.py SECONDS"""
import zenoh, time, json, sys
from rosbags.typesys import Stores, get_typestore
ts = get_typestore(Stores.ROS2_HUMBLE)
conf = zenoh.Config()
conf.insert_json5("mode", '"peer"')
conf.insert_json5("scouting/multicast/enabled", "false")
conf.insert_json5("listen/endpoints", '["tcp/127.0.0.1:17611"]')
s = zenoh.open(conf)
out = {"n": 0, "ok": 0, "err": None, "len": None}
def cb(sample):
    out["n"] += 1
    out["key"] = str(sample.key_expr)
    b = bytes(sample.payload.to_bytes())
    out["len"] = len(b)
    try:
        m = ts.deserialize_cdr(b, "sensor_msgs/msg/Image")
        out["ok"] += 1; out["shape"] = [m.width, m.height, len(m.data), m.encoding]
    except Exception as e:
        out["err"] = repr(e)[:200]; out["head"] = b[:48].hex()
sub = s.declare_subscriber("0/stereo/left/image_raw/**", cb)
time.sleep(float(sys.argv[1]))
print(json.dumps(out)); s.close()
