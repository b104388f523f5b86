"""The suite beside a real ROS 2: ROS 2 Jazzy's rclpy over Fast DDS (rmw_fastrtps_cpp), from
the PyPI wheels scripts/setup.sh installs into $M2V_CACHE/venv-ros, with motion2vec_msgs
built by the real rosidl generators. Run by scripts/test.sh with that venv's python.

Everything stays on loopback: our nodes use only 127.0.0.1 by default, and Fast DDS gets a
profile whose only transport is UDPv4 whitelisted to 127.0.0.1, with 127.0.0.1 as its initial
peer (Fast DDS 2.14 reads FASTRTPS_DEFAULT_PROFILES_FILE). ROS_AUTOMATIC_DISCOVERY_RANGE is
left unset: with LOCALHOST, rmw_fastrtps adds its own transport, which announces the host's
other addresses too (seen with tshark; the profile alone keeps every datagram on lo)."""
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BAG = ROOT / "bags" / "suturing_B001_3fps.mcap"
MODEL = ROOT / "models" / "suturing-quick"
NODES = ("embedder", "segmenter", "pose")

FASTDDS_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="loopback" is_default_profile="true">
      <rtps>
        <userTransports><transport_id>udp_loopback</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
"""


def m2v_bin() -> Path:
    path = os.environ.get("M2V_BIN")
    if not path:
        pytest.fail("M2V_BIN is not set: run the suite through scripts/test.sh")
    return Path(path)


def loopback_env(domain: int, tmp: Path) -> dict:
    """The environment of every process of a test: one domain, loopback only."""
    profile = tmp / "fastdds_loopback.xml"
    if not profile.exists():
        profile.write_text(FASTDDS_PROFILE)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), FASTRTPS_DEFAULT_PROFILES_FILE=str(profile),
               FASTDDS_DEFAULT_PROFILES_FILE=str(profile), RMW_IMPLEMENTATION="rmw_fastrtps_cpp",
               RUST_LOG=os.environ.get("RUST_LOG", "info,rustdds=error,ros2_client=error"))
    env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
    return env


def use_domain(domain: int, tmp: Path):
    """This (pytest) process joins `domain` on loopback: rclpy reads the environment."""
    os.environ.update(loopback_env(domain, tmp))
    os.environ.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)


class Nodes:
    """The three node binaries as processes (logs in tmp), stopped with SIGINT."""

    def __init__(self, tmp: Path, domain: int, extra=None):
        self.tmp, self.procs, self.logs = tmp, {}, {}
        env = loopback_env(domain, tmp)
        extra = extra or {}
        for name in NODES:
            log = tmp / f"{name}.log"
            self.logs[name] = log
            args = [str(m2v_bin().parent / name), "--ros-args", "-p", f"model:={MODEL}",
                    *extra.get(name, [])]
            self.procs[name] = subprocess.Popen(args, stdout=subprocess.DEVNULL,
                                                stderr=open(log, "w"), env=env)
        deadline = time.time() + 120
        for name, p in self.procs.items():
            while "] ready:" not in self.log(name):
                assert p.poll() is None, f"{name} exited: {self.log(name)[-3000:]}"
                assert time.time() < deadline, f"{name} not ready: {self.log(name)[-3000:]}"
                time.sleep(0.2)

    def log(self, name):
        return self.logs[name].read_text()

    def alive(self):
        return {n: p.poll() is None for n, p in self.procs.items()}

    def stop(self):
        for p in self.procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        codes = {}
        for n, p in self.procs.items():
            try:
                codes[n] = p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                codes[n] = "killed"
        return codes


class Spinner:
    """rclpy nodes spun by a multi-threaded executor in a background thread."""

    def __init__(self, *nodes):
        import rclpy
        from rclpy.executors import MultiThreadedExecutor
        self.ex = MultiThreadedExecutor(num_threads=4)
        for n in nodes:
            self.ex.add_node(n)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self._stop = threading.Event()
        self.rclpy = rclpy
        self.thread.start()

    def _spin(self):
        while not self._stop.is_set() and self.rclpy.ok():
            self.ex.spin_once(timeout_sec=0.1)

    def stop(self):
        self._stop.set()
        self.thread.join(timeout=5)
        self.ex.shutdown(timeout_sec=2)


@pytest.fixture
def rclpy_ctx():
    import rclpy
    rclpy.init()
    yield rclpy
    if rclpy.ok():
        rclpy.shutdown()


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def wait_until(pred, timeout, what):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if pred():
            return
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")
