"""The shipped test bags (bags/) decode message by message with rosbags' AnyReader and
mcap-ros2-support, and agree with `m2v bag info --json`."""
import json
from collections import Counter
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from conftest import ROOT


def ros2_messages(path):
    """Every message of an MCAP decoded by mcap-ros2-support (its DecoderFactory)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        yield from make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()

BAGS = [ROOT / "bags/suturing_B001_3fps.mcap", ROOT / "bags/suturing_C001_3fps"]


@pytest.mark.parametrize("bag", BAGS, ids=lambda p: p.name)
def test_shipped_bag_decodes_everywhere(bag, m2v):
    info = json.loads(m2v("bag", "info", str(bag), "--json"))
    want = {t["topic"]: t["count"] for t in info["topics"]}
    assert want["/stereo/left/image_raw"] == want["/stereo/right/image_raw"] == want["/jigsaws/gesture"] > 0

    seen = Counter()
    stamps = {}
    with AnyReader([bag]) as reader:
        for conn, t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            seen[conn.topic] += 1
            if conn.msgtype == "sensor_msgs/msg/Image":
                assert len(msg.data) == msg.step * msg.height and msg.encoding == "rgb8"
                stamps.setdefault(conn.topic, []).append((msg.header.stamp.sec, msg.header.stamp.nanosec))
            if conn.topic == "/jigsaws/gesture":
                assert msg.confidence == 1.0 and msg.gesture.startswith(("G", "IDLE"))
    assert dict(seen) == want
    # one stamp shared by the stereo pair
    assert stamps["/stereo/left/image_raw"] == stamps["/stereo/right/image_raw"]

    mcap_file = bag if bag.suffix == ".mcap" else next(bag.glob("*.mcap"))
    seen2 = Counter(m.channel.topic for m in ros2_messages(mcap_file))
    assert dict(seen2) == want


def _cdr_string(text):
    import struct
    b = text.encode() + b"\0"
    return b"\x00\x01\x00\x00" + struct.pack("<I", len(b)) + b


@pytest.mark.parametrize("repeat", [False, True], ids=["data-section-only", "repeated"])
def test_channels_declared_only_in_the_data_section_are_read(tmp_path, m2v, repeat):
    """A valid MCAP whose summary does not repeat channels and schemas (the mcap
    library's Writer(repeat_channels=False, repeat_schemas=False)) reads in full."""
    from mcap.writer import Writer

    path = tmp_path / "bare.mcap"
    with open(path, "wb") as f:
        w = Writer(f, repeat_channels=repeat, repeat_schemas=repeat, chunk_size=256)
        w.start(profile="ros2", library="test")
        sid = w.register_schema(name="std_msgs/msg/String", encoding="ros2msg", data=b"string data")
        cid = w.register_channel(topic="/chatter", message_encoding="cdr", schema_id=sid)
        for i in range(40):
            w.add_message(channel_id=cid, log_time=i * 1000, publish_time=i * 1000, sequence=i,
                          data=_cdr_string(f"hello {i}"))
        w.finish()
    info = json.loads(m2v("bag", "info", str(path), "--json"))
    assert info["message_count"] == 40
    assert [(t["topic"], t["type"], t["count"]) for t in info["topics"]] == [("/chatter", "std_msgs/msg/String", 40)]


def test_play_passes_any_cdr_type_through_to_cyclone(tmp_path):
    """A type the suite does not define (foo_msgs/msg/Bar) is played byte for byte: an
    independent DDS subscriber with that type decodes the values."""
    import os
    import subprocess
    import time
    from dataclasses import dataclass

    import ros_types  # noqa: F401  (loopback Cyclone configuration)
    from cyclonedds.core import Policy, Qos
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.idl import IdlStruct
    from cyclonedds.idl.types import float64, int32, sequence
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic
    from cyclonedds.util import duration
    from mcap.writer import Writer
    import struct

    from conftest import m2v_bin

    @dataclass
    class Bar(IdlStruct, typename="foo_msgs::msg::dds_::Bar_"):
        x: int32
        name: str
        values: sequence[float64]

    path = tmp_path / "alien.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        sid = w.register_schema(name="foo_msgs/msg/Bar", encoding="ros2msg",
                                data=b"int32 x\nstring name\nfloat64[] values")
        cid = w.register_channel(topic="/alien", message_encoding="cdr", schema_id=sid)
        for i in range(6):
            name = f"bar{i}".encode() + b"\0"
            body = struct.pack("<i", i * 7) + struct.pack("<I", len(name)) + name
            body += b"\0" * (-len(body) % 4)  # align the sequence length (from the body's start)
            body += struct.pack("<I", 2)
            body += b"\0" * (-len(body) % 8)  # align the float64s
            body += struct.pack("<2d", i * 0.5, -1.0)
            w.add_message(channel_id=cid, log_time=(i + 1) * 10**8, publish_time=(i + 1) * 10**8,
                          sequence=i, data=b"\x00\x01\x00\x00" + body)
        w.finish()
    domain = 93
    dp = DomainParticipant(domain)
    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.Volatile,
              Policy.History.KeepLast(100))
    reader = DataReader(dp, Topic(dp, "rt/alien", Bar, qos=qos), qos=qos)
    out = subprocess.run([str(m2v_bin()), "bag", "play", str(path), "--domain-id", str(domain),
                          "--wait-for-subscribers", "15", "--delay", "1"],
                         capture_output=True, text=True, timeout=60,
                         env=dict(os.environ, ROS_DOMAIN_ID=str(domain)))
    assert out.returncode == 0, out.stderr
    assert "passed through untouched" in out.stdout, out.stdout
    got, deadline = [], time.time() + 10
    while len(got) < 6 and time.time() < deadline:
        got.extend(reader.take(N=100))
        time.sleep(0.05)
    assert [(b.x, b.name, list(b.values)) for b in got] == \
        [(i * 7, f"bar{i}", [i * 0.5, -1.0]) for i in range(6)]


def test_record_discovers_a_foreign_type_and_splits_for_rosbags(tmp_path):
    """`m2v bag record -o OUT /alien --max-bag-duration 1`, with no type given: the type
    is taken from the DDS graph (a Cyclone publisher of foo_msgs/msg/Bar, a type we do not
    define), its samples are stored byte for byte with the definition found under
    AMENT_PREFIX_PATH, in several storage files that rosbags reads as one bag, and
    `m2v bag info` counts as one."""
    import os
    import signal
    import subprocess
    import time
    from dataclasses import dataclass

    import ros_types  # noqa: F401  (loopback Cyclone configuration)
    from cyclonedds.core import Policy, Qos
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.idl import IdlStruct
    from cyclonedds.idl.types import float64, int32, sequence
    from cyclonedds.pub import DataWriter
    from cyclonedds.topic import Topic
    from cyclonedds.util import duration

    from conftest import m2v_bin

    @dataclass
    class Bar(IdlStruct, typename="foo_msgs::msg::dds_::Bar_"):
        x: int32
        name: str
        values: sequence[float64]

    prefix = tmp_path / "install"
    (prefix / "share/foo_msgs/msg").mkdir(parents=True)
    (prefix / "share/foo_msgs/msg/Bar.msg").write_text(
        "# a type of somebody else's package\nint32 x\nstring name\nfloat64[] values\n")
    domain = 94
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), AMENT_PREFIX_PATH=str(prefix))
    out = tmp_path / "rec"
    rec = subprocess.Popen([str(m2v_bin()), "bag", "record", "-o", str(out), "/alien",
                            "--max-bag-duration", "1", "--domain-id", str(domain)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    dp = DomainParticipant(domain)
    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.Volatile,
              Policy.History.KeepLast(100))
    writer = DataWriter(dp, Topic(dp, "rt/alien", Bar, qos=qos), qos=qos)
    deadline = time.time() + 30
    while not writer.get_matched_subscriptions() and time.time() < deadline:
        time.sleep(0.05)
    assert writer.get_matched_subscriptions(), "the recorder never subscribed to /alien"
    time.sleep(0.3)  # a reader misses the first sample right after matching
    n = 36
    for i in range(n):
        writer.write(Bar(x=i * 7, name=f"bar{i}", values=[i * 0.5, -1.0]))
        time.sleep(0.1)
    time.sleep(1.0)
    rec.send_signal(signal.SIGINT)
    stdout, stderr = rec.communicate(timeout=30)
    assert rec.returncode == 0, stderr
    assert "passed through as CDR" in stdout, stdout

    files = sorted(p.name for p in out.glob("*.mcap"))
    assert len(files) >= 3 and "rec_0.mcap" in files and "rec_1.mcap" in files, files
    with AnyReader([out]) as reader:
        assert {c.msgtype for c in reader.connections} == {"foo_msgs/msg/Bar"}
        got = [reader.deserialize(raw, c.msgtype)
               for c, _, raw in reader.messages(connections=reader.connections)]
    assert [(m.x, m.name, list(m.values)) for m in got] == \
        [(i * 7, f"bar{i}", [i * 0.5, -1.0]) for i in range(n)]
    info = json.loads(subprocess.run([str(m2v_bin()), "bag", "info", str(out), "--json"],
                                     check=True, capture_output=True, text=True).stdout)
    assert info["message_count"] == n and len(info["files"]) == len(files), info
