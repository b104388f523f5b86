#!/usr/bin/env python3
"""The few `ros2` commands of a user's session with the suite, through rclpy, for a machine
with ROS 2's PyPI wheels but no ros2cli (PyPI has no ros2cli wheel): the same requests
(graph queries, subscriptions, rcl_interfaces parameter services) and ros2cli's output
format. With a ROS 2 install, run the real `ros2 ...` instead: it prints the same.

    $M2V_CACHE/venv-ros/bin/python scripts/ros2cli.py node list
    ... topic list -t
    ... topic echo /motion2vec/segment_name [--once | -n N] [--field F]
    ... param list /motion2vec/segmenter
    ... param get /motion2vec/segmenter look_ahead
    ... param set /motion2vec/segmenter look_ahead 4
    ... param describe /motion2vec/segmenter look_ahead

ROS_DOMAIN_ID is honoured; docs/suite.md shows a session."""
import argparse
import importlib
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "rclpy"))


def to_yaml(msg, indent=0):
    """A message as `ros2 topic echo` prints it."""
    pad = "  " * indent
    lines = []
    for name in msg.get_fields_and_field_types():
        v = getattr(msg, name)
        if hasattr(v, "get_fields_and_field_types"):
            lines.append(f"{pad}{name}:")
            lines.extend(to_yaml(v, indent + 1))
        elif isinstance(v, (list, tuple)) or type(v).__name__ in ("array", "ndarray"):
            v = list(v)
            if not v:
                lines.append(f"{pad}{name}: []")
            else:
                lines.append(f"{pad}{name}:")
                for x in v:
                    if hasattr(x, "get_fields_and_field_types"):
                        sub = to_yaml(x, indent + 1)
                        lines.append(f"{pad}- {sub[0].strip()}")
                        lines.extend(sub[1:])
                    else:
                        lines.append(f"{pad}- {scalar(x)}")
        else:
            lines.append(f"{pad}{name}: {scalar(v)}")
    return lines


def scalar(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f"'{v}'" if v == "" or v[0] in "-{[" or v in ("true", "false") else v
    return str(v)


def msg_class(type_name):
    pkg, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def spin_for(node, seconds):
    import rclpy
    end = time.time() + seconds
    while time.time() < end:
        rclpy.spin_once(node, timeout_sec=0.05)


def param(node, a):
    """`ros2 param list|get|set|describe`; False when a set was refused."""
    from ros2_params import ParamClient, from_value
    c = ParamClient(node, a.args[0])
    c.wait(a.timeout)
    if a.verb == "list":
        print(f"{a.args[0]}:")
        for n in c.list():
            print(f"  {n}")
    elif a.verb == "get":
        v = c.get([a.args[1]])[0]
        kind = {1: "Boolean", 2: "Integer", 3: "Double", 4: "String"}.get(v.type, "Unknown")
        print(f"{kind} value is: {from_value(v)}")
    elif a.verb == "set":
        raw = a.args[2]
        value = {"true": True, "false": False}.get(raw.lower(), raw)
        if isinstance(value, str):
            for conv in (int, float):
                try:
                    value = conv(raw)
                    break
                except ValueError:
                    pass
        ok, reason = c.set(a.args[1], value)
        print("Set parameter successful" if ok else f"Setting parameter failed: {reason}")
        return ok
    elif a.verb == "describe":
        kinds = {1: "boolean", 2: "integer", 3: "double", 4: "string"}
        for d in c.describe(a.args[1:]):
            print(f"Parameter name: {d.name}")
            print(f"  Type: {kinds.get(d.type, 'not set')}")
            print(f"  Description: {d.description}")
            print("  Constraints:")
            if d.read_only:
                print("    Read only: true")
            for r in list(d.integer_range) + list(d.floating_point_range):
                print(f"    Min value: {r.from_value}\n    Max value: {r.to_value}")
            if d.additional_constraints:
                print(f"    {d.additional_constraints}")
    else:
        sys.exit(f"param {a.verb}: use list, get, set or describe")
    return True


def main():
    import rclpy
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("group", choices=["node", "topic", "param"])
    ap.add_argument("verb")
    ap.add_argument("args", nargs="*")
    ap.add_argument("-t", "--show-types", action="store_true")
    ap.add_argument("--once", action="store_true")
    ap.add_argument("-n", type=int, default=0, help="echo: stop after N messages")
    ap.add_argument("--field", help="echo: print only this field")
    ap.add_argument("--timeout", type=float, default=60.0)
    a = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("ros2cli_lite")
    try:
        if a.group == "node" and a.verb == "list":
            spin_for(node, 2.0)
            names = sorted(f"{ns.rstrip('/')}/{n}" for n, ns in node.get_node_names_and_namespaces()
                           if n != node.get_name())
            print("\n".join(names))
        elif a.group == "topic" and a.verb == "list":
            spin_for(node, 2.0)
            for t, types in sorted(node.get_topic_names_and_types()):
                print(f"{t} [{', '.join(types)}]" if a.show_types else t)
        elif a.group == "topic" and a.verb == "echo":
            topic = a.args[0]
            deadline = time.time() + a.timeout
            types = []
            while not types and time.time() < deadline:
                spin_for(node, 0.2)
                types = dict(node.get_topic_names_and_types()).get(topic, [])
            if not types:
                sys.exit(f"topic {topic} has no publisher")
            count = [0]
            limit = 1 if a.once else a.n

            def show(m):
                if a.field:
                    for part in a.field.split("."):
                        m = getattr(m, part)
                print("\n".join(to_yaml(m)) if hasattr(m, "get_fields_and_field_types") else scalar(m))
                print("---", flush=True)
                count[0] += 1

            node.create_subscription(msg_class(types[0]), topic, show, 100)
            while (not limit or count[0] < limit) and time.time() < deadline:
                rclpy.spin_once(node, timeout_sec=0.1)
        elif a.group == "param":
            import threading
            from rclpy.executors import SingleThreadedExecutor
            ex = SingleThreadedExecutor()
            ex.add_node(node)
            stop = threading.Event()
            spinning = threading.Thread(
                target=lambda: [ex.spin_once(timeout_sec=0.05) for _ in iter(stop.is_set, True)])
            spinning.start()
            try:
                ok = param(node, a)
            finally:
                stop.set()
                spinning.join()
            if not ok:
                sys.exit(1)
        else:
            sys.exit(f"{a.group} {a.verb}: not one of this script's commands (see --help)")
    finally:
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    main()
