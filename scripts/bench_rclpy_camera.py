#!/usr/bin/env python3
"""A Fast DDS camera at endoscope sizes into the embedder: an rclpy (rmw_fastrtps_cpp) stereo
publisher of WxH frames at HZ, raw sensor_msgs/Image or image_transport's JPEG
`<topic>/compressed`, into the embedder (and segmenter) at the model's 3 Hz. It measures; it
does not pass or fail. Run with the rclpy venv that scripts/setup.sh makes:

    $M2V_CACHE/venv-ros/bin/python scripts/bench_rclpy_camera.py [--size 1920x1080] [--hz 30]
        [--seconds 20] [--cases raw:best_effort:best_effort,...] [--json OUT]

A case is TRANSPORT:CAMERA_QOS:READER_QOS: the camera's reliability and the embedder's
image subscriptions' (best_effort is their default; `m2v suite` asks reliable). Each case
starts its own embedder and segmenter (the binaries beside M2V_BIN, default this clone's
target/debug), on loopback only (a Fast DDS profile whitelisting 127.0.0.1).

Columns: pairs the camera published in the time and their rate; images DDS did not deliver
to the embedder (sent minus its received count, both cameras); embeddings received, per
second, and the pairs its 3 Hz rate gate admitted that never came out as embeddings (dropped
by its queue or lost); image -> embedding latency (receive time minus the pair's stamp, which
the camera sets to its wall clock when publishing) p50 / p99; the embedder's own counts
(received L/R, paired, skipped by the rate gate, admitted)."""
import argparse
import io
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "rclpy"))
from conftest import FASTDDS_PROFILE  # noqa: E402

DEFAULT_CASES = ",".join([
    "raw:reliable:best_effort", "raw:best_effort:best_effort", "raw:reliable:reliable",
    "compressed:reliable:best_effort", "compressed:best_effort:best_effort",
    "compressed:reliable:reliable"])


def quantile(xs, q):
    if not xs:
        return float("nan")
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * (len(xs) - 1) + 0.5))]


def frames(w, h, n, compressed):
    """n distinct stereo frames (an endoscope-like gradient with noise), raw or JPEG."""
    import numpy as np
    from PIL import Image as Pil
    rng = np.random.default_rng(7)
    yy, xx = np.mgrid[0:h, 0:w]
    out = []
    for k in range(n):
        pair = []
        for side in (0, 1):
            base = np.stack([(xx * 255 // w + 20 * k) % 256, (yy * 255 // h) % 256,
                             np.full_like(xx, 90 + 30 * side)], axis=-1).astype(np.uint8)
            img = np.clip(base.astype(np.int16) + rng.integers(-12, 12, base.shape), 0, 255).astype(np.uint8)
            if compressed:
                buf = io.BytesIO()
                Pil.fromarray(img).save(buf, format="JPEG", quality=90)
                pair.append(buf.getvalue())
            else:
                pair.append(img.tobytes())
        out.append(pair)
    return out


def run_case(args, transport, camera_qos, reader_qos, domain, tmp):
    import rclpy
    from motion2vec_msgs.msg import Embedding
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import CompressedImage, Image

    w, h = args.size
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
    bindir = Path(args.bin).parent
    counts = tmp / f"counts-{domain}.json"
    emb_args = ["-p", f"image_transport:={transport}", "-p", f"counts_file:={counts}"]
    if reader_qos == "reliable":
        for side in ("left", "right"):
            t = f"/stereo/{side}/image_raw" + ("/compressed" if transport == "compressed" else "")
            emb_args += ["-p", f"qos_overrides.{t}.subscription.reliability:=reliable"]
    procs = []
    for name, extra in (("segmenter", []), ("embedder", emb_args)):
        log = open(tmp / f"{name}-{domain}.log", "w")
        procs.append(subprocess.Popen([str(bindir / name), "--ros-args", *extra], env=env,
                                      stdout=subprocess.DEVNULL, stderr=log))
    for name, p in zip(("segmenter", "embedder"), procs):
        deadline = time.time() + 120
        while "] ready:" not in (tmp / f"{name}-{domain}.log").read_text():
            if p.poll() is not None or time.time() > deadline:
                sys.exit(f"{name} did not start: {(tmp / f'{name}-{domain}.log').read_text()[-2000:]}")
            time.sleep(0.2)

    os.environ["ROS_DOMAIN_ID"] = str(domain)
    rclpy.init()
    node = rclpy.create_node("m2v_bench_camera")
    rel = ReliabilityPolicy.RELIABLE if camera_qos == "reliable" else ReliabilityPolicy.BEST_EFFORT
    qos = QoSProfile(depth=5 if camera_qos == "best_effort" else 10, reliability=rel)
    ty = CompressedImage if transport == "compressed" else Image
    suffix = "/compressed" if transport == "compressed" else ""
    pubs = [node.create_publisher(ty, f"/stereo/{s}/image_raw{suffix}", qos) for s in ("left", "right")]
    got = []
    node.create_subscription(Embedding, "/motion2vec/embedding",
                             lambda m: got.append((time.time_ns(), m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)),
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    ex = MultiThreadedExecutor(num_threads=2)
    ex.add_node(node)
    stop = threading.Event()
    spin = threading.Thread(target=lambda: [ex.spin_once(timeout_sec=0.05) for _ in iter(stop.is_set, True)],
                            daemon=True)
    spin.start()
    deadline = time.time() + 30
    while not all(p.get_subscription_count() > 0 for p in pubs) and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(1.0)
    msgs = []
    for pair in frames(w, h, 8, transport == "compressed"):
        ms = []
        for side, data in zip(("left", "right"), pair):
            if transport == "compressed":
                m = CompressedImage(format="rgb8; jpeg compressed bgr8", data=data)
            else:
                m = Image(height=h, width=w, encoding="rgb8", is_bigendian=0, step=w * 3, data=data)
            m.header.frame_id = f"camera_{side}_optical"
            ms.append(m)
        msgs.append(ms)
    sent_stamps = []
    period = 1.0 / args.hz
    t0 = time.time()
    k = 0
    while time.time() - t0 < args.seconds:
        now = time.time_ns()
        for m in msgs[k % len(msgs)]:
            m.header.stamp.sec, m.header.stamp.nanosec = now // 10**9, now % 10**9
        for p, m in zip(pubs, msgs[k % len(msgs)]):
            p.publish(m)
        sent_stamps.append(now)
        k += 1
        wait = t0 + k * period - time.time()
        if wait > 0:
            time.sleep(wait)
    elapsed = time.time() - t0
    time.sleep(3.0)  # the last embeddings
    stop.set()
    spin.join(timeout=5)
    node.destroy_node()
    rclpy.shutdown()
    for p in procs:
        p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            p.kill()
    c = json.loads(counts.read_text()) if counts.exists() else {}
    lat = [(r - s) / 1e6 for r, s in got]
    it = c.get("intake", {})
    received = it.get("received") or [0, 0]
    return {
        "transport": transport, "camera_qos": camera_qos, "reader_qos": reader_qos,
        "size": f"{w}x{h}", "offered_hz": args.hz, "pairs_sent": len(sent_stamps),
        "sent_hz": len(sent_stamps) / elapsed,
        "images_not_delivered": 2 * len(sent_stamps) - sum(received), "embeddings": len(got),
        "embeddings_per_s": len(got) / elapsed,
        "admitted_not_embedded": (it.get("admitted") or 0) - len(got),
        "p50_ms": quantile(lat, 0.5), "p99_ms": quantile(lat, 0.99),
        "embedder": {"received": it.get("received"), "paired": it.get("paired"),
                     "skipped_by_rate": it.get("skipped_by_rate"), "admitted": it.get("admitted"),
                     "dropped_by_queue": c.get("dropped_by_queue"), "faults": c.get("faults")},
    }


def table(rows):
    out = ["| transport | camera QoS | embedder QoS | size | pairs sent (Hz) | images not delivered | embeddings (/s) | admitted, not embedded | image->embedding p50 / p99 ms | embedder: received L/R, paired, skipped by rate, admitted |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        e = r["embedder"]
        rec = "/".join(map(str, e["received"] or ["-", "-"]))
        out.append(f"| {r['transport']} | {r['camera_qos']} | {r['reader_qos']} | {r['size']} | "
                   f"{r['pairs_sent']} ({r['sent_hz']:.1f}) | {r['images_not_delivered']} | {r['embeddings']} "
                   f"({r['embeddings_per_s']:.2f}) | {r['admitted_not_embedded']} | {r['p50_ms']:.0f} / {r['p99_ms']:.0f} | "
                   f"{rec}, {e['paired']}, {e['skipped_by_rate']}, {e['admitted']} |")
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="1920x1080", type=lambda s: tuple(int(v) for v in s.split("x")))
    ap.add_argument("--hz", type=float, default=30.0)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--cases", default=DEFAULT_CASES)
    ap.add_argument("--domain", type=int, default=120)
    ap.add_argument("--bin", default=os.environ.get("M2V_BIN", str(ROOT / "target" / "debug" / "m2v")))
    ap.add_argument("--json", help="also write the rows as JSON here (never overwritten)")
    args = ap.parse_args()
    if args.json and Path(args.json).exists():
        sys.exit(f"{args.json} exists: refusing to overwrite it")
    with tempfile.TemporaryDirectory(prefix="m2v-rclpy-bench-") as d:
        tmp = Path(d)
        profile = tmp / "fastdds_loopback.xml"
        profile.write_text(FASTDDS_PROFILE)
        os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = os.environ["FASTDDS_DEFAULT_PROFILES_FILE"] = str(profile)
        os.environ.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
        rows = []
        for i, case in enumerate(args.cases.split(",")):
            transport, cam, reader = case.split(":")
            print(f"bench: {case} at {args.size[0]}x{args.size[1]} {args.hz} Hz for {args.seconds} s",
                  file=sys.stderr, flush=True)
            rows.append(run_case(args, transport, cam, reader, args.domain + i, tmp))
            print(table(rows[-1:]).splitlines()[-1], file=sys.stderr, flush=True)
    print(table(rows))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
