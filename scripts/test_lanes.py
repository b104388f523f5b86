#!/usr/bin/env python3
"""Runs the workspace's test binaries in two lanes side by side, after cargo built them.

`cargo test --workspace` runs its ~40 test binaries one after another, and most of the
DDS ones spend their time waiting (on discovery, on a bag played at its own rate, on
nodes in other processes), so on a 2-core machine the cores sat idle half of CI. Here
the binaries that join DDS run one at a time in the `dds` lane, followed by the
`--dds-cmd` commands (the Python interop checks, which join DDS too), while every other
binary runs in the `cpu` lane, followed by the `--cpu-cmd` commands (doc tests), the
slowest known first; once the dds lane is through, it takes cpu jobs too. Two DDS tests
never overlap (each picks its domain id on its own), exactly as under
`cargo test`.

Each binary runs as cargo runs it: in its package's directory, with CARGO_MANIFEST_DIR,
CARGO_PKG_NAME and CARGO_CRATE_NAME set, and the `[env]` of the workspace's
.cargo/config.toml (which scripts/setup.sh writes: LIBTORCH, M2V_PYTHON, ...) applied as
cargo applies it (libtorch itself is found through the rpath written there). A failing binary does not stop its
lane: every failure is reported, then the exit status is 1. At the end: each job's
seconds, slowest first.

    scripts/test_lanes.py [--dds-cmd CMD]... [--cpu-cmd CMD]... [-- CARGO_TEST_ARGS]
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import tomllib
from pathlib import Path

# Test targets (package, target) whose tests open DDS participants or start processes that
# do: they run one at a time. Every other target runs in the cpu lane.
DDS_TARGETS = {
    ("m2v", "cli_bags"),
    ("m2v", "cyclone_interop"),
    ("m2v", "dds_round_trip"),
    ("m2v", "suite"),
    ("m2v-nodes", "nodes"),
}

# cpu jobs known to be slow (seconds on a 2-core machine), started first
SLOW_FIRST = [" experiment", " cli_data", " bad_flags", " train", " cli_learn", " seqmodel"]

print_lock = threading.Lock()


def say(text: str) -> None:
    with print_lock:
        sys.stderr.write(text)
        sys.stderr.flush()


class Job:
    def __init__(self, lane: str, name: str, argv, cwd=None, env=None, shell=False):
        self.lane, self.name, self.argv = lane, name, argv
        self.cwd, self.env, self.shell = cwd, env, shell
        self.seconds, self.ok = 0.0, False

    def run(self) -> None:
        t0 = time.monotonic()
        with tempfile.TemporaryFile(mode="w+b") as log:
            try:
                rc = subprocess.call(self.argv, cwd=self.cwd, env=self.env, shell=self.shell,
                                     stdout=log, stderr=subprocess.STDOUT,
                                     executable="/bin/bash" if self.shell else None)
            except OSError as e:
                log.write(f"cannot start {self.argv}: {e}\n".encode())
                rc = 127
            self.seconds = time.monotonic() - t0
            self.ok = rc == 0
            log.seek(0)
            out = log.read().decode(errors="replace")
        if self.ok:
            # what cargo test shows of a passing binary: its result lines
            shown = "".join(f"  {line}\n" for line in out.splitlines()
                            if line.startswith("test result:") or " passed" in line)
        else:
            shown = out if out.endswith("\n") else out + "\n"
        verdict = "ok" if self.ok else f"FAILED (exit {rc})"
        say(f"== [{self.lane}] {self.name}: {verdict} in {self.seconds:.0f}s\n{shown}")


def cargo_config_env(workspace: Path) -> dict:
    """The `[env]` of `workspace`/.cargo/config.toml, as cargo applies it to what it runs:
    a variable already set wins unless `force`; `relative` paths are under the workspace."""
    cfg = workspace / ".cargo" / "config.toml"
    if not cfg.is_file():
        return {}
    try:
        table = tomllib.loads(cfg.read_text()).get("env", {})
    except tomllib.TOMLDecodeError as e:
        sys.exit(f"test_lanes: {cfg}: {e}")
    out = {}
    for key, v in table.items():
        if isinstance(v, dict):
            value, force, relative = str(v.get("value", "")), v.get("force", False), v.get("relative", False)
        else:
            value, force, relative = str(v), False, False
        if relative:
            value = str(workspace / value)
        if force or key not in os.environ:
            out[key] = value
    return out


def test_binaries(cargo_args):
    """Builds every test binary (`cargo test --no-run`) and lists them from cargo's JSON."""
    cmd = ["cargo", "test", "--workspace", "--no-run", "--message-format=json-render-diagnostics",
           *cargo_args]
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, text=True)
    if proc.returncode != 0:
        sys.exit(f"test_lanes: `{' '.join(cmd)}` failed (exit {proc.returncode})")
    found = []
    for line in proc.stdout.splitlines():
        try:
            msg = json.loads(line)
        except json.JSONDecodeError:
            continue
        if msg.get("reason") != "compiler-artifact" or not msg.get("executable"):
            continue
        if not msg.get("profile", {}).get("test"):
            continue
        target = msg["target"]
        package = msg["package_id"]
        # package ids: "path+file:///dir#name@version" or "name version (path)"
        name = package.split("#", 1)[1].split("@", 1)[0] if "#" in package \
            else package.split(" ", 1)[0]
        found.append((name, target["name"], target["kind"][0], msg["executable"],
                      Path(msg["manifest_path"]).parent))
    return found


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dds-cmd", action="append", default=[],
                    help="a shell command run in the dds lane after its test binaries")
    ap.add_argument("--cpu-cmd", action="append", default=[],
                    help="a shell command run in the cpu lane after its test binaries")
    ap.add_argument("cargo_args", nargs="*", help="more arguments for cargo test --no-run")
    args = ap.parse_args()
    if shutil.which("cargo") is None:
        sys.exit("test_lanes: no cargo on PATH")

    t0 = time.monotonic()
    binaries = test_binaries(args.cargo_args)
    say(f"== test_lanes: {len(binaries)} test binaries built in {time.monotonic() - t0:.0f}s\n")
    known = {(p, t) for p, t, *_ in binaries}
    for missing in sorted(DDS_TARGETS - known):
        say(f"test_lanes: no test target {missing[1]} in {missing[0]} (DDS_TARGETS is stale)\n")

    workspace = Path(__file__).resolve().parent.parent
    config_env = cargo_config_env(workspace)
    lanes = {"dds": [], "cpu": []}
    for package, target, kind, exe, manifest_dir in sorted(binaries):
        env = dict(os.environ, **config_env, CARGO=shutil.which("cargo"),
                   CARGO_MANIFEST_DIR=str(manifest_dir),
                   CARGO_PKG_NAME=package, CARGO_CRATE_NAME=target.replace("-", "_"))
        lane = "dds" if (package, target) in DDS_TARGETS else "cpu"
        lanes[lane].append(Job(lane, f"{package} {kind} {target}", [exe], cwd=manifest_dir,
                               env=env))
    for cmd in args.dds_cmd:
        lanes["dds"].append(Job("dds", cmd, cmd, shell=True))
    for cmd in args.cpu_cmd:
        lanes["cpu"].append(Job("cpu", cmd, cmd, shell=True))

    # the slowest cpu jobs first, so that the end of the run is not one long job alone;
    # the dds lane, once its own jobs are done, takes cpu jobs too (from the queue's back)
    lanes["cpu"].sort(key=lambda j: next((i for i, n in enumerate(SLOW_FIRST) if j.name.endswith(n)),
                                         len(SLOW_FIRST)))
    queue = list(lanes["cpu"])
    queue_lock = threading.Lock()

    def take(front: bool):
        with queue_lock:
            return queue.pop(0 if front else -1) if queue else None

    def cpu_worker():
        while (j := take(True)) is not None:
            j.run()

    def dds_worker():
        for j in lanes["dds"]:
            j.run()
        while (j := take(False)) is not None:
            j.run()

    threads = [threading.Thread(target=dds_worker), threading.Thread(target=cpu_worker)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()

    jobs = [j for js in lanes.values() for j in js]
    failed = [j for j in jobs if not j.ok]
    say("\n== test_lanes: seconds per job, slowest first\n")
    for j in sorted(jobs, key=lambda j: -j.seconds):
        say(f"{j.seconds:7.1f}  [{j.lane}] {j.name}{'' if j.ok else '  FAILED'}\n")
    lane_s = {name: sum(j.seconds for j in js) for name, js in lanes.items()}
    say(f"== test_lanes: dds lane {lane_s['dds']:.0f}s, cpu lane {lane_s['cpu']:.0f}s, "
        f"wall {time.monotonic() - t0:.0f}s; {len(jobs) - len(failed)} of {len(jobs)} passed\n")
    for j in failed:
        say(f"test_lanes: FAILED: [{j.lane}] {j.name}\n")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
