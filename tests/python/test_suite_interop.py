"""The online suite against an independent DDS (Eclipse Cyclone DDS, PyPI `cyclonedds`),
on loopback with the ROS 2 naming rules: a Cyclone publisher of stereo images drives the
embedder, as a camera driver would, and Cyclone subscribers receive every embedding,
segment, segment name and pose message the three nodes publish. The same with the images
as image_transport's `compressed` topics, JPEG encoded by Pillow (libjpeg), the embedder
started with `image_transport:=compressed`."""
import io
import math
import os
import subprocess
import time
from pathlib import Path

import pytest

import ros_types as T
from conftest import ROOT, m2v_bin

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

DOMAIN = 91
FRAMES = 12
QOS = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.Volatile,
          Policy.History.KeepLast(10))
READ_QOS = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.Volatile,
               Policy.History.KeepLast(200))


def start_nodes(logs: Path, embedder_args=()):
    bindir = m2v_bin().parent
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN))
    model = ROOT / "models" / "suturing-quick"
    procs = []
    for name, extra in [("segmenter", ["-p", "flush_after_s:=0.5"]), ("pose", []),
                        ("embedder", list(embedder_args))]:
        log = open(logs / f"{name}.log", "w")
        procs.append((name, logs / f"{name}.log", subprocess.Popen(
            [str(bindir / name), "--ros-args", "-p", f"model:={model}", *extra],
            stdout=subprocess.DEVNULL, stderr=log, env=env)))
    deadline = time.time() + 90
    for name, log, p in procs:
        while "] ready:" not in log.read_text():
            assert p.poll() is None, f"{name} exited: {log.read_text()[-2000:]}"
            assert time.time() < deadline, f"{name} not ready: {log.read_text()[-2000:]}"
            time.sleep(0.2)
    return procs


def stop_nodes(procs):
    for _, _, p in procs:
        p.send_signal(2)
    codes = {}
    for name, _, p in procs:
        try:
            codes[name] = p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            codes[name] = "killed"
    return codes


def test_cyclone_camera_drives_the_suite_and_cyclone_receives_every_output(tmp_path):
    procs = start_nodes(tmp_path)
    try:
        dp = DomainParticipant(DOMAIN)
        writers = [DataWriter(dp, Topic(dp, f"rt/stereo/{side}/image_raw", T.Image, qos=QOS), qos=QOS)
                   for side in ("left", "right")]
        outputs = {
            "/motion2vec/embedding": T.Embedding,
            "/motion2vec/segment": T.Segment,
            "/motion2vec/segment_name": T.String,
            "/PSM1/servo_cp": T.PoseStamped,
            "/PSM2/servo_cp": T.PoseStamped,
            "/PSM1/servo_jp": T.JointState,
            "/PSM2/servo_jp": T.JointState,
            "/PSM1/jaw/servo_jp": T.JointState,
            "/PSM2/jaw/servo_jp": T.JointState,
            "/joint_states": T.JointState,
        }
        readers = {name: DataReader(dp, Topic(dp, "rt" + name, ty, qos=READ_QOS), qos=READ_QOS)
                   for name, ty in outputs.items()}
        # discovery both ways, then the writers wait as Cyclone readers need
        time.sleep(3.0)
        w, h = 160, 120
        for k in range(FRAMES):
            ns = k * 333_333_333
            stamp = T.Time(sec=ns // 10**9, nanosec=ns % 10**9)
            for side, wr in zip(("left", "right"), writers):
                data = [(x * 7 + k * 13 + (side == "right")) % 251 for x in range(w * h * 3)]
                wr.write(T.Image(header=T.Header(stamp=stamp, frame_id=f"camera_{side}_optical"),
                                 height=h, width=w, encoding="rgb8", is_bigendian=0,
                                 step=w * 3, data=data))
            time.sleep(0.25)
        got = {name: [] for name in outputs}
        deadline = time.time() + 30
        while time.time() < deadline and any(len(v) < FRAMES for v in got.values()):
            for name, r in readers.items():
                got[name].extend(r.take(N=100))
            time.sleep(0.05)
    finally:
        codes = stop_nodes(procs)
    logs = "\n".join(p.read_text()[-1500:] for _, p, _ in procs)
    counts = {name: len(v) for name, v in got.items()}
    assert all(n == FRAMES for n in counts.values()), f"{counts}\n{logs}"
    assert codes == {"segmenter": 0, "pose": 0, "embedder": 0}, codes

    emb = got["/motion2vec/embedding"]
    assert [e.frame_index for e in emb] == list(range(FRAMES))
    for e in emb:
        assert len(e.vector) == 32
        assert abs(math.sqrt(sum(x * x for x in e.vector)) - 1) < 1e-4
        assert e.header.frame_id == "camera_left_optical"
    stamps = [e.header.stamp.sec * 10**9 + e.header.stamp.nanosec for e in emb]
    assert stamps == [k * 333_333_333 for k in range(FRAMES)]
    segs = got["/motion2vec/segment"]
    assert sorted(s.frame_index for s in segs) == list(range(FRAMES))
    for s in segs:
        assert len(s.probabilities) == 11 and 0 <= s.confidence <= 1
        assert s.gesture in {"IDLE", "G1", "G2", "G3", "G4", "G5", "G6", "G8", "G9", "G10", "G11"}
    names = [n.data for n in got["/motion2vec/segment_name"]]
    assert names == [s.surgeme for s in sorted(segs, key=lambda s: s.frame_index)]
    js = got["/joint_states"][0]
    assert len(js.name) == 14 and js.name[0] == "PSM1_outer_yaw"
    assert got["/PSM1/servo_cp"][0].header.frame_id == "ECM_tip"
    assert got["/PSM2/jaw/servo_jp"][0].name == ["jaw"]


def test_cyclone_jpeg_camera_through_image_transport_compressed_drives_the_embedder(tmp_path):
    from PIL import Image as PilImage

    procs = start_nodes(tmp_path, ["-p", "image_transport:=compressed"])
    try:
        dp = DomainParticipant(DOMAIN)
        writers = [DataWriter(dp, Topic(dp, f"rt/stereo/{side}/image_raw/compressed",
                                        T.CompressedImage, qos=QOS), qos=QOS)
                   for side in ("left", "right")]
        reader = DataReader(dp, Topic(dp, "rt/motion2vec/embedding", T.Embedding, qos=READ_QOS),
                            qos=READ_QOS)
        time.sleep(3.0)
        w, h = 320, 240
        for k in range(FRAMES):
            ns = k * 333_333_333
            stamp = T.Time(sec=ns // 10**9, nanosec=ns % 10**9)
            for side, wr in zip(("left", "right"), writers):
                img = PilImage.new("RGB", (w, h), (120 + 5 * k, 80, 60 if side == "left" else 70))
                buf = io.BytesIO()
                img.save(buf, format="JPEG", quality=90)
                wr.write(T.CompressedImage(
                    header=T.Header(stamp=stamp, frame_id=f"camera_{side}_optical"),
                    format="rgb8; jpeg compressed bgr8", data=list(buf.getvalue())))
            time.sleep(0.25)
        got = []
        deadline = time.time() + 30
        while time.time() < deadline and len(got) < FRAMES:
            got.extend(reader.take(N=100))
            time.sleep(0.05)
    finally:
        codes = stop_nodes(procs)
    log = (tmp_path / "embedder.log").read_text()
    assert len(got) == FRAMES, f"{len(got)} embeddings\n{log[-2000:]}"
    assert codes["embedder"] == 0, codes
    assert "(compressed)" in log, log[-2000:]
    stamps = [e.header.stamp.sec * 10**9 + e.header.stamp.nanosec for e in got]
    assert stamps == [k * 333_333_333 for k in range(FRAMES)]
    assert all(abs(math.sqrt(sum(x * x for x in e.vector)) - 1) < 1e-4 for e in got)
