#!/usr/bin/env python3
"""Live plots for users with ROS 2 (rclpy): the segment ribbon, the embedding trajectory
and the decoded tool-tip paths, redrawn once a second while the suite runs.

    source /opt/ros/<distro>/setup.bash   # and the built motion2vec_msgs package
    python3 viz/live.py [--save DIR]      # --save writes the PNGs on exit (Ctrl-C)

The drawing is viz/plots.py, the same code from_bag.py runs on a recording (tested here
without ROS 2); this file only subscribes."""
import argparse
import sys
from pathlib import Path

import rclpy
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
        stamps = sorted(self.pred)
        pred = [self.pred[s] for s in stamps]
        truth = [self.truth.get(s, "IDLE") for s in stamps]
        vectors = [self.emb[s] for s in stamps if s in self.emb]
        decoded = {a: [v[s] for s in sorted(v)] for a, v in self.decoded.items()}
        measured = {a: [v[s] for s in sorted(v)] for a, v in self.measured.items()}
        return truth, pred, vectors, decoded, measured


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--save", help="write the PNGs into this directory on exit")
    args = ap.parse_args()
    import matplotlib
    matplotlib.use("TkAgg")
    import matplotlib.pyplot as plt
    rclpy.init()
    node = Viz()
    plt.ion()
    fig = plt.figure(figsize=(12, 8))
    ribbon = fig.add_subplot(3, 1, 1)
    traj = fig.add_subplot(3, 3, 4)
    arms = [fig.add_subplot(3, 3, 5), fig.add_subplot(3, 3, 6)]
    try:
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=1.0)
            truth, pred, vectors, decoded, measured = node.series()
            if pred:
                plots.segment_ribbon(ribbon, truth, pred)
                plots.embedding_trajectory(traj, vectors, pred[:len(vectors)])
                plots.tool_tip_paths(arms, decoded, measured)
                fig.canvas.draw_idle()
                plt.pause(0.01)
    except KeyboardInterrupt:
        pass
    finally:
        if args.save:
            truth, pred, vectors, decoded, measured = node.series()
            plots.save_all(args.save, truth, pred, vectors, decoded, measured)
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    main()
