"""The suite as a ROS 2 user meets it, with rclpy over Fast DDS beside `m2v suite` on the
shipped bag: every output topic heard with real generated types (motion2vec_msgs built by
rosidl), the labels equal to `m2v predict --policy online` on the same bag, the graph's
node names and topic types, every node's parameters asked 50 times while the bag plays with
no frame lost (the embedder and pose nodes used to die of it: rustdds' DATA_FRAG bug,
patches/README.md), and viz/live.py drawing its plots from the same run."""
import csv
import json
import signal
import subprocess
import sys
import threading
import time

from conftest import (BAG, MODEL, ROOT, Spinner, loopback_env, m2v_bin, stamp_ns,
                      use_domain, wait_until)
from ros2_params import ParamClient, from_value

DOMAIN = 111
FRAMES = 94
QUERIES = 50
# the bag's ground truth, from the player: like `ros2 bag play`, it starts once its own
# subscribers (the suite's) are matched, and a late-matching peer may miss the first samples
TRUTH = "/jigsaws/gesture"
OUTPUTS = {
    "/motion2vec/embedding": ("motion2vec_msgs.msg", "Embedding"),
    "/motion2vec/segment": ("motion2vec_msgs.msg", "Segment"),
    "/motion2vec/segment_name": ("std_msgs.msg", "String"),
    "/jigsaws/gesture": ("motion2vec_msgs.msg", "Segment"),
    "/joint_states": ("sensor_msgs.msg", "JointState"),
    "/PSM1/servo_cp": ("geometry_msgs.msg", "PoseStamped"),
    "/PSM2/servo_cp": ("geometry_msgs.msg", "PoseStamped"),
    "/PSM1/servo_jp": ("sensor_msgs.msg", "JointState"),
    "/PSM2/servo_jp": ("sensor_msgs.msg", "JointState"),
    "/PSM1/jaw/servo_jp": ("sensor_msgs.msg", "JointState"),
    "/PSM2/jaw/servo_jp": ("sensor_msgs.msg", "JointState"),
}
NODE_TYPES = {
    "/motion2vec/embedding": "motion2vec_msgs/msg/Embedding",
    "/motion2vec/segment": "motion2vec_msgs/msg/Segment",
    "/motion2vec/segment_name": "std_msgs/msg/String",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/PSM1/servo_cp": "geometry_msgs/msg/PoseStamped",
    "/stereo/left/image_raw": "sensor_msgs/msg/Image",
}


def msg_type(module, name):
    import importlib
    return getattr(importlib.import_module(module), name)


def query_parameters(node, remote, stop, out):
    """list, get and describe `remote`'s parameters QUERIES times, as `ros2 param` does."""
    c = ParamClient(node, remote)
    try:
        c.wait()
        names = c.list()
        for _ in range(QUERIES):
            assert c.list() == names
            values = c.get(names)
            assert len(values) == len(names)
            assert len(c.describe(names)) == len(names)
            out["answered"] += 1
            if stop.is_set():
                break
        out["names"] = names
        out["values"] = {n: from_value(v) for n, v in zip(names, values)}
    except Exception as e:  # reported by the test, with the node's name
        out["error"] = f"{type(e).__name__}: {e}"


def test_rclpy_hears_every_output_asks_every_parameter_and_live_py_plots_the_run(
        tmp_path, rclpy_ctx):
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    use_domain(DOMAIN, tmp_path)
    rclpy.shutdown()
    rclpy.init()  # with this test's domain
    probe = rclpy.create_node("m2v_rclpy_probe")
    qos = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE)
    got = {t: [] for t in OUTPUTS}
    for topic, (module, name) in OUTPUTS.items():
        probe.create_subscription(msg_type(module, name), topic,
                                  lambda m, t=topic: got[t].append(m), qos)
    spinner = Spinner(probe)
    env = loopback_env(DOMAIN, tmp_path)
    live_dir = tmp_path / "live"
    live = subprocess.Popen([sys.executable, str(ROOT / "viz" / "live.py"), "--save", str(live_dir)],
                            env=dict(env, MPLBACKEND="Agg"), stderr=open(tmp_path / "live.log", "w"))
    summary_json = tmp_path / "summary.json"
    suite = subprocess.Popen(
        [str(m2v_bin()), "suite", str(BAG), "--rate", "1.5", "--no-echo", "--domain-id", str(DOMAIN),
         "--params-file", str(ROOT / "launch_scripts" / "suite_params.yaml"),
         "--json", str(summary_json), "--logs", str(tmp_path / "logs")],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    stop = threading.Event()
    answers = {n: {"answered": 0} for n in ("embedder", "segmenter", "pose")}
    threads = []
    try:
        # the graph as `ros2 node list` / `ros2 topic list -t` show it
        def nodes():
            return {f"{ns.rstrip('/')}/{n}" for n, ns in probe.get_node_names_and_namespaces()}
        want = {"/motion2vec/embedder", "/motion2vec/segmenter", "/motion2vec/pose"}
        wait_until(lambda: want <= nodes(), 60, f"{want} in the ROS graph (saw {nodes()})")
        for n in answers:
            t = threading.Thread(target=query_parameters,
                                 args=(probe, f"/motion2vec/{n}", stop, answers[n]), daemon=True)
            t.start()
            threads.append(t)
        wait_until(lambda: all(NODE_TYPES[t] in dict(probe.get_topic_names_and_types()).get(t, [])
                               for t in NODE_TYPES), 30, "the suite's topics and types")
        topics = dict(probe.get_topic_names_and_types())
        played_during_queries = len(got["/jigsaws/gesture"])
        out, _ = suite.communicate(timeout=240)
        for t in threads:
            t.join(timeout=60)
        wait_until(lambda: all(len(v) >= FRAMES for k, v in got.items() if k != TRUTH), 20,
                   f"every output ({ {k: len(v) for k, v in got.items()} })")
    finally:
        stop.set()
        if suite.poll() is None:
            suite.kill()
        live.send_signal(signal.SIGINT)
        live_code = live.wait(timeout=60)
        spinner.stop()
    assert suite.returncode == 0, out[-4000:]
    assert "(every frame labelled)" in out, out[-4000:]
    summary = json.loads(summary_json.read_text())
    assert summary["segments"] == FRAMES

    # the parameters, asked while the bag played, all answered; no node died of it
    for n, a in answers.items():
        assert "error" not in a, f"{n}: {a.get('error')}\n{(tmp_path / 'logs' / f'{n}.log').read_text()[-3000:]}"
        assert a["answered"] == QUERIES, (n, a["answered"])
    assert played_during_queries < FRAMES, "the queries started after the bag had played"
    assert answers["segmenter"]["values"]["look_ahead"] == 0
    assert answers["embedder"]["values"]["image_transport"] == "raw"
    assert answers["embedder"]["values"]["qos_overrides./stereo/left/image_raw.subscription.reliability"] == "reliable"
    assert answers["pose"]["values"]["frame_id"] == "ECM_tip"
    assert "use_sim_time" in answers["pose"]["names"]

    # the graph: names and types
    for t, ty in NODE_TYPES.items():
        assert ty in topics[t], (t, topics.get(t))

    # every output topic, once per frame, with the generated types' fields
    counts = {k: len(v) for k, v in got.items()}
    assert all(n == FRAMES for k, n in counts.items() if k != TRUTH), counts
    assert FRAMES - 5 <= counts[TRUTH] <= FRAMES, counts
    segs = sorted(got["/motion2vec/segment"], key=lambda s: s.frame_index)
    assert [s.frame_index for s in segs] == list(range(FRAMES))
    assert all(len(s.probabilities) == 11 and s.future_frames == 0 for s in segs)
    emb = got["/motion2vec/embedding"]
    assert all(len(e.vector) == 32 and e.model_id for e in emb)
    assert [n.data for n in got["/motion2vec/segment_name"]] == [s.surgeme for s in segs]
    js = got["/joint_states"][0]
    assert len(js.name) == 14 and js.name[0] == "PSM1_outer_yaw"
    assert got["/PSM1/servo_cp"][0].header.frame_id == "ECM_tip"
    assert list(got["/PSM2/jaw/servo_jp"][0].name) == ["jaw"]

    # the labels are m2v predict's, online, on the same bag
    pred = tmp_path / "pred"
    subprocess.run([str(m2v_bin()), "predict", "--model", str(MODEL), "--bag", str(BAG),
                    "--policy", "online", "--out", str(pred)], check=True, capture_output=True)
    rows = list(csv.DictReader(open(pred / f"{BAG.stem}.csv")))
    assert [r["gesture"] for r in rows] == [s.gesture for s in segs]
    truth = {stamp_ns(g): g.gesture for g in got[TRUTH]}
    scored = [truth[stamp_ns(s)] == s.gesture for s in segs if stamp_ns(s) in truth]
    heard_accuracy = sum(scored) / len(scored)
    if counts[TRUTH] == FRAMES:
        assert abs(heard_accuracy - summary["accuracy"]) < 1e-12

    # viz/live.py heard the same run and drew it
    live_log = (tmp_path / "live.log").read_text()
    assert live_code == 0, live_log[-3000:]
    live_summary = json.loads((live_dir / "summary.json").read_text())
    assert live_summary["frames"] == FRAMES and live_summary["embeddings"] == FRAMES, live_summary
    assert abs(live_summary["accuracy"] - heard_accuracy) < 0.03, (live_summary, heard_accuracy)
    assert set(live_summary["position_rmse_cm"]) == {"PSM1", "PSM2"}
    assert all(0 < v < 5 for v in live_summary["position_rmse_cm"].values())
    for name in ("ribbon.png", "embedding.png", "tool_tips.png"):
        png = (live_dir / name).read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000, name
    from PIL import Image
    ribbon = Image.open(live_dir / "ribbon.png").convert("RGB")
    colours = {c for _, c in ribbon.getcolors(maxcolors=1 << 20)} if ribbon.getcolors(1 << 20) else set()
    assert len(colours) > 8, "the ribbon has the gestures' colours"
