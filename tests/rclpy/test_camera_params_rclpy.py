"""rclpy as the camera and as `ros2 param`: stereo pairs from rclpy publishers (Fast DDS), raw
`sensor_msgs/Image` and image_transport's `compressed` JPEG, RELIABLE and BEST_EFFORT (the
sensor-data QoS of camera drivers), into the embedder's default subscriptions, which match
both; a RELIABLE subscription beside a BEST_EFFORT camera logs the mismatch once, naming the
topic and the policy; list, get, set and describe on every node, a dynamic `look_ahead` set
taking effect on the next label, refused sets answering with the validator's reason."""
import io
import time

import pytest

from conftest import Nodes, Spinner, stamp_ns, use_domain, wait_until
from ros2_params import ParamClient, from_value

W, H = 640, 480
PAIRS = 9
PERIOD_NS = 333_333_333  # the model's 3 fps: every pair is embedded


def camera_qos(reliable: bool):
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    if reliable:
        return QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    return qos_profile_sensor_data  # BEST_EFFORT, KEEP_LAST 5


class Camera:
    """An rclpy stereo camera: raw rgb8 images or JPEG through `<topic>/compressed`."""

    def __init__(self, node, compressed: bool, reliable: bool):
        from sensor_msgs.msg import CompressedImage, Image
        self.node, self.compressed = node, compressed
        suffix = "/compressed" if compressed else ""
        ty = CompressedImage if compressed else Image
        qos = camera_qos(reliable)
        self.pubs = [node.create_publisher(ty, f"/stereo/{side}/image_raw{suffix}", qos)
                     for side in ("left", "right")]

    def wait_matched(self, timeout=30):
        wait_until(lambda: all(p.get_subscription_count() > 0 for p in self.pubs), timeout,
                   "the embedder to subscribe to the camera")
        time.sleep(0.5)

    def publish(self, k: int):
        from PIL import Image as Pil
        from sensor_msgs.msg import CompressedImage, Image
        ns = k * PERIOD_NS
        for side, pub in zip(("left", "right"), self.pubs):
            rgb = bytes(((x * 7 + k * 13 + (side == "right")) % 251) for x in range(256)) * (W * H * 3 // 256)
            if self.compressed:
                buf = io.BytesIO()
                Pil.frombytes("RGB", (W, H), rgb).save(buf, format="JPEG", quality=90)
                msg = CompressedImage(format="rgb8; jpeg compressed bgr8", data=buf.getvalue())
            else:
                msg = Image(height=H, width=W, encoding="rgb8", is_bigendian=0, step=W * 3, data=rgb)
            msg.header.stamp.sec, msg.header.stamp.nanosec = ns // 10**9, ns % 10**9
            msg.header.frame_id = f"camera_{side}_optical"
            pub.publish(msg)

    def destroy(self):
        for p in self.pubs:
            self.node.destroy_publisher(p)


def outputs(node):
    from motion2vec_msgs.msg import Embedding, Segment
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
    got = {"emb": [], "seg": []}
    node.create_subscription(Embedding, "/motion2vec/embedding", got["emb"].append, qos)
    node.create_subscription(Segment, "/motion2vec/segment", got["seg"].append, qos)
    return got


@pytest.mark.parametrize("transport", ["raw", "compressed"])
def test_rclpy_cameras_reliable_and_best_effort_drive_the_suite(tmp_path, rclpy_ctx, transport):
    import rclpy
    domain = 112 if transport == "raw" else 113
    use_domain(domain, tmp_path)
    rclpy.shutdown()
    rclpy.init()
    nodes = Nodes(tmp_path, domain, {"embedder": ["-p", f"image_transport:={transport}"],
                                     "segmenter": ["-p", "flush_after_s:=0.5"]})
    node = rclpy.create_node("m2v_rclpy_camera")
    got = outputs(node)
    spinner = Spinner(node)
    try:
        k = 0
        for reliable in (True, False):
            cam = Camera(node, transport == "compressed", reliable)
            cam.wait_matched()
            before = len(got["emb"])
            for _ in range(PAIRS):
                cam.publish(k)
                k += 1
                time.sleep(0.34)
            kind = "RELIABLE" if reliable else "BEST_EFFORT"
            wait_until(lambda: len(got["emb"]) >= before + PAIRS and len(got["seg"]) >= before + PAIRS,
                       30, f"{PAIRS} embeddings and labels from a {kind} {transport} camera "
                           f"(have {len(got['emb']) - before}):\n{nodes.log('embedder')[-2000:]}")
            cam.destroy()
    finally:
        spinner.stop()
        codes = nodes.stop()
    assert codes == {"embedder": 0, "segmenter": 0, "pose": 0}, codes
    assert [stamp_ns(e) for e in got["emb"]] == [i * PERIOD_NS for i in range(2 * PAIRS)]
    assert sorted(s.frame_index for s in got["seg"]) == list(range(2 * PAIRS))
    log = nodes.log("embedder")
    assert f"({transport})" in log
    assert "incompatible" not in log and "never matches" not in log


def test_a_reliable_subscription_names_the_best_effort_camera_it_cannot_hear(tmp_path, rclpy_ctx):
    import rclpy
    domain = 114
    use_domain(domain, tmp_path)
    rclpy.shutdown()
    rclpy.init()
    reliable = []
    for side in ("left", "right"):
        reliable += ["-p", f"qos_overrides./stereo/{side}/image_raw.subscription.reliability:=reliable"]
    nodes = Nodes(tmp_path, domain, {"embedder": reliable})
    node = rclpy.create_node("m2v_rclpy_camera")
    got = outputs(node)
    spinner = Spinner(node)
    try:
        cam = Camera(node, False, reliable=False)
        warned = "publisher offers RELIABILITY BEST_EFFORT but this subscription requests RELIABLE"
        wait_until(lambda: nodes.log("embedder").count(warned) >= 2, 30,
                   f"the embedder's warning:\n{nodes.log('embedder')[-2000:]}")
        for k in range(4):
            cam.publish(k)
            time.sleep(0.34)
        time.sleep(3)  # longer than the QoS watch's period: a second warning would show
    finally:
        spinner.stop()
        codes = nodes.stop()
    log = nodes.log("embedder")
    assert got["emb"] == [], "a RELIABLE reader heard a BEST_EFFORT writer"
    for side in ("left", "right"):
        line = [ln for ln in log.splitlines() if warned in ln and f"/stereo/{side}/image_raw:" in ln]
        assert len(line) == 1, log[-3000:]
        assert f"qos_overrides./stereo/{side}/image_raw.subscription.reliability:=best_effort" in line[0]
    assert codes["embedder"] == 0, codes


def test_every_nodes_parameters_list_get_set_describe_and_a_dynamic_set_takes_effect(
        tmp_path, rclpy_ctx):
    import rclpy
    from rcl_interfaces.msg import ParameterType
    domain = 115
    use_domain(domain, tmp_path)
    rclpy.shutdown()
    rclpy.init()
    nodes = Nodes(tmp_path, domain, {"segmenter": ["-p", "flush_after_s:=30.0"]})
    node = rclpy.create_node("m2v_rclpy_param")
    got = outputs(node)
    spinner = Spinner(node)
    helps = {}
    try:
        clients = {n: ParamClient(node, f"/motion2vec/{n}") for n in ("embedder", "segmenter", "pose")}
        for n, c in clients.items():
            c.wait()
            names = c.list()
            values = {k: from_value(v) for k, v in zip(names, c.get(names))}
            descs = {d.name: d for d in c.describe(names)}
            helps[n] = (names, values, descs)
            # every declared parameter is read-only but the dynamic ones; refusals name why
            for name, d in descs.items():
                if name == "use_sim_time":
                    continue
                assert d.description and "not implemented" not in d.description, (n, name)
                if d.read_only:
                    ok, reason = c.set(name, values[name])
                    assert not ok and "read-only at run time" in reason, (n, name, reason)
        names, values, descs = helps["segmenter"]
        la = descs["look_ahead"]
        assert not la.read_only and la.type == ParameterType.PARAMETER_INTEGER
        assert (la.integer_range[0].from_value, la.integer_range[0].to_value) == (0, 63)
        assert "one of: mean, left, right" in helps["embedder"][2]["fusion"].additional_constraints
        assert helps["embedder"][2]["slop_s"].floating_point_range[0].to_value == 1.0
        assert helps["embedder"][1]["qos_overrides./stereo/left/image_raw.subscription.reliability"] == "best_effort"
        seg = clients["segmenter"]
        ok, reason = seg.set("look_ahead", 64)
        assert not ok and "64" in reason and "63" in reason, reason
        ok, reason = seg.set("look_ahead", "four")
        assert not ok and reason, reason
        ok, reason = seg.set("nope", 1)
        assert not ok and reason, reason

        # labels causal first, then look_ahead 4 from the next label on
        cam = Camera(node, False, reliable=True)
        cam.wait_matched()
        for k in range(5):
            cam.publish(k)
            time.sleep(0.34)
        wait_until(lambda: len(got["seg"]) >= 5, 30, "5 causal labels")
        ok, reason = seg.set("look_ahead", 4)
        assert ok, reason
        assert from_value(seg.get(["look_ahead"])[0]) == 4
        for k in range(5, 15):
            cam.publish(k)
            time.sleep(0.34)
        wait_until(lambda: len(got["seg"]) >= 10, 30, "labels after the set")
    finally:
        spinner.stop()
        codes = nodes.stop()
    assert codes == {"embedder": 0, "segmenter": 0, "pose": 0}, codes
    segs = sorted(got["seg"], key=lambda s: s.frame_index)
    assert [s.future_frames for s in segs[:5]] == [0] * 5
    # the set flushes the stream: the frames after it wait for 4 future frames each
    after = segs[5:]
    assert after and all(s.future_frames == 4 for s in after), [s.future_frames for s in after]
