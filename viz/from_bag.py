#!/usr/bin/env python3
"""The suite's plots from a recorded bag (`m2v suite BAG --record OUT`), read with rosbags:

    viz/from_bag.py OUT.mcap PLOTS_DIR

writes ribbon.png, embedding.png, tool_tips.png and summary.json (frame accuracy against
/jigsaws/gesture, position RMSE per arm against /PSM*/measured_cp) into PLOTS_DIR."""
import json
import sys
from pathlib import Path

from rosbags.highlevel import AnyReader

sys.path.insert(0, str(Path(__file__).resolve().parent))
import plots  # noqa: E402

TOPICS = ["/motion2vec/segment", "/motion2vec/embedding", "/jigsaws/gesture",
          "/PSM1/servo_cp", "/PSM2/servo_cp", "/PSM1/measured_cp", "/PSM2/measured_cp"]


def stamp_ns(msg):
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def read(bag):
    """{topic: {stamp_ns: message}}."""
    out = {t: {} for t in TOPICS}
    with AnyReader([Path(bag)]) as reader:
        conns = [c for c in reader.connections if c.topic in out]
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            out[conn.topic][stamp_ns(msg)] = msg
    return out


def main(bag, out_dir):
    m = read(bag)
    stamps = sorted(m["/motion2vec/segment"])
    predicted = [m["/motion2vec/segment"][s].gesture for s in stamps]
    truth_by = m["/jigsaws/gesture"]
    truth = [truth_by[s].gesture if s in truth_by else "IDLE" for s in stamps]
    emb = m["/motion2vec/embedding"]
    vectors = [list(emb[s].vector) for s in stamps if s in emb]
    pos = lambda msg: [msg.pose.position.x, msg.pose.position.y, msg.pose.position.z]  # noqa: E731
    decoded, truth_paths = {}, {}
    for arm in ("PSM1", "PSM2"):
        d, t = m[f"/{arm}/servo_cp"], m[f"/{arm}/measured_cp"]
        common = [s for s in stamps if s in d and s in t]
        decoded[arm] = [pos(d[s]) for s in common]
        truth_paths[arm] = [pos(t[s]) for s in common]
    paths = plots.save_all(out_dir, truth, predicted, vectors, decoded, truth_paths)
    scored_truth = [truth_by[s].gesture if s in truth_by else None for s in stamps]
    summary = dict(plots.run_summary(predicted, scored_truth, vectors, decoded, truth_paths),
                   plots={k: str(v) for k, v in paths.items()})
    (Path(out_dir) / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps(summary, indent=2))
    return summary


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
