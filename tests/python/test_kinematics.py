"""The URDF against yourdfpy: it loads without warnings, is what make_urdf.py writes,
and the committed FK golden values are what yourdfpy computes today."""
import json
import logging
import subprocess
import sys

import numpy as np
import yourdfpy

from conftest import ROOT

GOLDEN = ROOT / "crates/kinematics/tests/golden"


def test_urdf_is_generated_from_make_urdf():
    subprocess.run([sys.executable, str(ROOT / "urdf/make_urdf.py"), "--check"], check=True)


def test_urdf_loads_in_yourdfpy_without_warnings(caplog):
    with caplog.at_level(logging.WARNING):
        robot = yourdfpy.URDF.load(str(ROOT / "urdf/davinci.urdf"), load_meshes=False)
    assert robot.validate()
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING], caplog.text
    for arm in ("PSM1", "PSM2"):
        for j in ("outer_yaw", "outer_pitch", "outer_insertion", "outer_roll",
                  "outer_wrist_pitch", "outer_wrist_yaw", "jaw"):
            assert f"{arm}_{j}" in robot.actuated_joint_names


def test_fk_golden_values_are_current(tmp_path):
    out = tmp_path / "fk.json"
    subprocess.run([sys.executable, str(GOLDEN / "make_fk_expected.py"), str(out)], check=True)
    new = json.loads(out.read_text())["cases"]
    old = json.loads((GOLDEN / "fk_expected.json").read_text())["cases"]
    assert len(new) == len(old) == 1000
    for a, b in zip(new, old):
        assert a["joints"] == b["joints"]
        for key in a:
            if key != "joints":
                np.testing.assert_allclose(a[key], b[key], atol=1e-12)


def test_cli_fk_agrees_with_yourdfpy(m2v):
    robot = yourdfpy.URDF.load(str(ROOT / "urdf/davinci.urdf"), load_meshes=False)
    q = [0.2, -0.3, 0.11, 1.2, -0.4, 0.5]
    names = ["outer_yaw", "outer_pitch", "outer_insertion", "outer_roll",
             "outer_wrist_pitch", "outer_wrist_yaw"]
    robot.update_cfg({f"PSM2_{n}": v for n, v in zip(names, q)})
    expected = robot.get_transform("PSM2_tool_tip_link", "world")
    out = json.loads(m2v("kin", "fk", "--arm", "PSM2", "--frame", "world",
                         input=json.dumps({"joints": q, "jaw": 0.2})))
    np.testing.assert_allclose(out["position_m"], expected[:3, 3], atol=1e-12)
    w = out["orientation_xyzw"][3]
    assert w != 0
