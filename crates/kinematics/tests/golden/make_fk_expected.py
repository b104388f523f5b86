#!/usr/bin/env python3
"""Forward kinematics of urdf/davinci.urdf by yourdfpy (an independent URDF implementation).

    python crates/kinematics/tests/golden/make_fk_expected.py [OUT.json]

For 1000 random joint configurations (numpy seed 20261213, uniform within each
joint's limits) writes the tool-tip pose of each PSM in its base (the RCM) and
in the world, as 3x4 row-major [R | p]. The Rust test `tests/fk_golden.rs`
compares our FK with these to 1e-9; `tests/python/test_kinematics.py` reruns
this script and checks the committed file is current.
"""
import json
import sys
from pathlib import Path

import numpy as np
import yourdfpy

ROOT = Path(__file__).resolve().parents[4]
URDF = ROOT / "urdf/davinci.urdf"
OUT = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent / "fk_expected.json"
ARM = ["outer_yaw", "outer_pitch", "outer_insertion", "outer_roll", "outer_wrist_pitch", "outer_wrist_yaw"]


def main():
    robot = yourdfpy.URDF.load(str(URDF), load_meshes=False, build_scene_graph=True)
    rng = np.random.default_rng(20261213)
    cases = []
    for _ in range(1000):
        cfg = {}
        for arm in ("PSM1", "PSM2"):
            for j in ARM + ["jaw"]:
                lim = robot.joint_map[f"{arm}_{j}"].limit
                cfg[f"{arm}_{j}"] = float(rng.uniform(lim.lower, lim.upper))
        robot.update_cfg(cfg)
        case = {"joints": cfg}
        for arm in ("PSM1", "PSM2"):
            tip = f"{arm}_tool_tip_link"
            case[f"{arm}_tip_in_base"] = robot.get_transform(tip, f"{arm}_base")[:3].ravel().tolist()
            case[f"{arm}_tip_in_world"] = robot.get_transform(tip, "world")[:3].ravel().tolist()
        cases.append(case)
    OUT.write_text(json.dumps({"urdf": "urdf/davinci.urdf", "yourdfpy": yourdfpy.__version__,
                               "cases": cases}) + "\n")
    print(f"wrote {len(cases)} cases to {OUT}")


if __name__ == "__main__":
    main()
