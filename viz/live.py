#!/usr/bin/env python3
"""Live plots for users with ROS 2 (rclpy): the segment ribbon, the embedding trajectory
and the decoded tool-tip paths, redrawn once a second while the suite runs.

    source /opt/ros/<distro>/setup.bash   # and the built motion2vec_msgs package
    python3 viz/live.py [--save DIR]      # --save writes the PNGs on exit (Ctrl-C)
    MPLBACKEND=Agg python3 viz/live.py --save DIR   # no window: only the PNGs, on exit

Without a ROS install: `scripts/setup.sh` builds motion2vec_msgs into the rclpy venv
($M2V_CACHE/venv-ros, docs/suite.md), and `$M2V_CACHE/venv-ros/bin/python viz/live.py` runs.
With --save it also writes summary.json (frames, embeddings, accuracy against
/jigsaws/gesture, position RMSE per arm: plots.run_summary, as from_bag.py).

The drawing is viz/plots.py, the same code from_bag.py runs on a recording (tested here
without ROS 2); this file only subscribes."""
import argparse
import json
import os
import sys
from pathlib import Path

import rclpy
import rclpy.executors
from geometry_msgs.msg import PoseStamped
from motion2vec_msgs.msg import Embedding, Segment
from rclpy.node import Node

sys.path.insert(0, str(Path(__file__).resolve().parent))
import plots  # noqa: E402


class Viz(Node):
    def __init__(self):
        super().__init__("motion2vec_viz")
        self.truth, self.pred, self.emb = {}, {}, {}
        self.decoded = {"PSM1": {}, "PSM2": {}}
        self.measured = {"PSM1": {}, "PSM2": {}}
        stamp = lambda m: m.header.stamp.sec * 10**9 + m.header.stamp.nanosec  # noqa: E731
        self.create_subscription(Segment, "/motion2vec/segment",
                                 lambda m: self.pred.__setitem__(stamp(m), m.gesture), 100)
        self.create_subscription(Segment, "/jigsaws/gesture",
                                 lambda m: self.truth.__setitem__(stamp(m), m.gesture), 100)
        self.create_subscription(Embedding, "/motion2vec/embedding",
                                 lambda m: self.emb.__setitem__(stamp(m), list(m.vector)), 100)
        for arm in ("PSM1", "PSM2"):
            p = lambda m: [m.pose.position.x, m.pose.position.y, m.pose.position.z]  # noqa: E731
            self.create_subscription(PoseStamped, f"/{arm}/servo_cp",
                                     lambda m, a=arm: self.decoded[a].__setitem__(stamp(m), p(m)), 100)
            self.create_subscription(PoseStamped, f"/{arm}/measured_cp",
                                     lambda m, a=arm: self.measured[a].__setitem__(stamp(m), p(m)), 100)

    def series(self):
        """The plots' inputs, as from_bag.py makes them from a recording: one entry per
        labelled frame, the decoded and measured paths on the stamps both have."""
        stamps = sorted(self.pred)
        pred = [self.pred[s] for s in stamps]
        truth = [self.truth.get(s, "IDLE") for s in stamps]
        vectors = [self.emb[s] for s in stamps if s in self.emb]
        decoded, measured = {}, {}
        for arm in ("PSM1", "PSM2"):
            d, t = self.decoded[arm], self.measured[arm]
            common = [s for s in stamps if s in d and s in t]
            decoded[arm] = [d[s] for s in common]
            measured[arm] = [t[s] for s in common]
        return truth, pred, vectors, decoded, measured

    def truth_or_none(self):
        """Per labelled frame (in series() order) its ground truth, None where none came."""
        return [self.truth.get(s) for s in sorted(self.pred)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--save", help="write the PNGs and summary.json into this directory on exit")
    args = ap.parse_args()
    import matplotlib
    matplotlib.use(os.environ.get("MPLBACKEND") or "TkAgg")
    import matplotlib.pyplot as plt
    interactive = matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo")
    rclpy.init()
    node = Viz()
    if interactive:
        plt.ion()
    fig = plt.figure(figsize=(12, 8))
    ribbon = fig.add_subplot(3, 1, 1)
    traj = fig.add_subplot(3, 3, 4)
    arms = [fig.add_subplot(3, 3, 5), fig.add_subplot(3, 3, 6)]
    print(f"live.py: subscribed as /{node.get_name()}; Ctrl-C ends it", file=sys.stderr, flush=True)
    try:
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=1.0)
            if not interactive:
                continue  # nothing to show: the PNGs come at the end
            truth, pred, vectors, decoded, measured = node.series()
            if pred:
                for ax in (ribbon, traj, *arms):
                    ax.clear()
                plots.segment_ribbon(ribbon, truth, pred)
                plots.embedding_trajectory(traj, vectors, pred[:len(vectors)])
                plots.tool_tip_paths(arms, decoded, measured)
                fig.canvas.draw_idle()
                plt.pause(0.01)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        if args.save:
            truth, pred, vectors, decoded, measured = node.series()
            paths = plots.save_all(args.save, truth, pred, vectors, decoded, measured)
            summary = dict(plots.run_summary(pred, node.truth_or_none(), vectors, decoded, measured),
                           plots={k: str(v) for k, v in paths.items()})
            (Path(args.save) / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
            print(json.dumps(summary), file=sys.stderr)
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    main()
