#!/usr/bin/env python3
"""Writes urdf/davinci.urdf: our dual-arm da Vinci (PSM1, PSM2, endoscope camera).

    python3 urdf/make_urdf.py            # rewrites urdf/davinci.urdf
    python3 urdf/make_urdf.py --check    # exits 1 if the committed file is stale

Standard library only. Each PSM joint is one row of the dVRK's published
modified-DH table (Craig's convention: T = Rx(alpha) Tx(a) Rz(theta) Tz(d)),
turned into a URDF joint origin (xyz, rpy) and axis z; see urdf/README.md for
where every number comes from.
"""
import math
import sys
from pathlib import Path

OUT = Path(__file__).resolve().parent / "davinci.urdf"
PI = math.pi

# name, type, alpha, a, d, theta offset (rad) or d offset (m, prismatic), lower, upper
# Source: dVRK PSM kinematics for the large needle driver (modified DH).
PSM_DH = [
    ("outer_yaw", "revolute", PI / 2, 0.0, 0.0, PI / 2, -1.5707963267948966, 1.5707963267948966),
    ("outer_pitch", "revolute", -PI / 2, 0.0, 0.0, -PI / 2, -0.78539816339744828, 0.78539816339744828),
    ("outer_insertion", "prismatic", PI / 2, 0.0, 0.0, -0.4318, 0.0, 0.24),
    ("outer_roll", "revolute", 0.0, 0.0, 0.4162, 0.0, -4.5378560551852569, 4.5378560551852569),
    ("outer_wrist_pitch", "revolute", -PI / 2, 0.0, 0.0, -PI / 2, -1.3962634015954636, 1.3962634015954636),
    ("outer_wrist_yaw", "revolute", -PI / 2, 0.0091, 0.0, -PI / 2, -1.3962634015954636, 1.3962634015954636),
]
JAW_LIMITS = (-0.3490658503988659, 1.3962634015954636)  # -20 deg .. 80 deg
# Tool tip in the wrist-yaw frame (dVRK "tooltip-offset", ISI convention: z along the jaws).
TOOLTIP = [[0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0102], [-1.0, 0.0, 0.0, 0.0]]

# Placement in the world (z up, tissue pad at z = 0): RCMs 8 cm either side of the pad
# centre, 14 cm above it, tilted 30 deg towards it; endoscope 18 cm above, looking down.
ARMS = {"PSM1": (-0.08, 0.0, 0.14, -PI / 6), "PSM2": (0.08, 0.0, 0.14, PI / 6)}
CAMERA_HEIGHT = 0.18
STEREO_BASELINE = 0.005


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def rot_x(t):
    c, s = math.cos(t), math.sin(t)
    return [[1, 0, 0], [0, c, -s], [0, s, c]]


def rot_z(t):
    c, s = math.cos(t), math.sin(t)
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def clean(x):
    return 0.0 if abs(x) < 1e-15 else x


def rpy(r):
    """URDF rpy (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix, gimbal lock included."""
    pitch = math.atan2(-r[2][0], math.hypot(r[2][1], r[2][2]))
    if abs(r[2][0]) > 1 - 1e-12:
        # pitch = +-pi/2: only roll -+ yaw is defined; take yaw = 0.
        return (math.atan2(-r[1][2], r[1][1]), math.copysign(PI / 2, -r[2][0]), 0.0)
    return (math.atan2(r[2][1], r[2][2]), pitch, math.atan2(r[1][0], r[0][0]))


def fmt(v):
    return " ".join(repr(clean(x)) for x in v)


def origin(xyz, r):
    return f'<origin xyz="{fmt(xyz)}" rpy="{fmt(rpy(r))}"/>'


def dh_origin(typ, alpha, a, d, offset):
    """Origin of the joint frame: Rx(alpha) Tx(a) Rz(theta0) Tz(d0); the joint then moves along/about z."""
    theta0, d0 = (offset, d) if typ == "revolute" else (0.0, d + offset)
    r = matmul(rot_x(alpha), rot_z(theta0))
    xyz = (a, -d0 * math.sin(alpha), d0 * math.cos(alpha))
    return origin(xyz, r)


def cylinder(length, radius, xyz, r=None, material="steel"):
    r = r or [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    geo = f'<geometry><cylinder length="{length}" radius="{radius}"/></geometry>'
    return (f'    <visual>{origin(xyz, r)}{geo}<material name="{material}"/></visual>\n'
            f'    <collision>{origin(xyz, r)}{geo}</collision>\n')


def box(size, xyz, material="steel"):
    geo = f'<geometry><box size="{fmt(size)}"/></geometry>'
    ident = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    return (f'    <visual>{origin(xyz, ident)}{geo}<material name="{material}"/></visual>\n'
            f'    <collision>{origin(xyz, ident)}{geo}</collision>\n')


def link(name, body=""):
    return f'  <link name="{name}">\n{body}  </link>\n' if body else f'  <link name="{name}"/>\n'


def joint(name, typ, parent, child, org, lower=None, upper=None, mimic=None):
    s = f'  <joint name="{name}" type="{typ}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n    {org}\n'
    if typ != "fixed":
        s += '    <axis xyz="0 0 1"/>\n'
        s += f'    <limit lower="{lower!r}" upper="{upper!r}" effort="10.0" velocity="2.0"/>\n'
    if mimic:
        s += f'    <mimic joint="{mimic[0]}" multiplier="{mimic[1]!r}" offset="0.0"/>\n'
    return s + "  </joint>\n"


# Visual geometry per DH link (in that link's frame).
SHAFT_LENGTH = 0.40
SHAFT_RADIUS = 0.0042  # 8.4 mm instrument shaft


def arm(prefix, x, y, z, tilt):
    # world -> PSM base (the RCM): rotation about world y by `tilt`.
    c, s = math.cos(tilt), math.sin(tilt)
    r_base = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    out = [joint(f"{prefix}_base_joint", "fixed", "world", f"{prefix}_base", origin((x, y, z), r_base))]
    out.append(link(f"{prefix}_base", box((0.03, 0.03, 0.03), (0, 0, 0.015), "arm_grey")))
    parent = f"{prefix}_base"
    bodies = {
        "outer_yaw": box((0.02, 0.02, 0.02), (0, 0, 0), "arm_grey"),
        "outer_pitch": "",
        # the shaft runs along z3 and ends at the roll joint (d4 = 0.4162 beyond the frame)
        "outer_insertion": cylinder(SHAFT_LENGTH, SHAFT_RADIUS, (0, 0, 0.4162 - SHAFT_LENGTH / 2)),
        "outer_roll": cylinder(0.004, 0.0045, (0, 0, -0.002), material="tool_black"),
        "outer_wrist_pitch": box((0.0091, 0.004, 0.004), (0.00455, 0, 0), "tool_black"),
        "outer_wrist_yaw": "",
    }
    for name, typ, alpha, a, d, off, lo, hi in PSM_DH:
        child = f"{prefix}_{name}_link"
        out.append(joint(f"{prefix}_{name}", typ, parent, child, dh_origin(typ, alpha, a, d, off), lo, hi))
        out.append(link(child, bodies[name]))
        parent = child
    ident = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    zero = origin((0, 0, 0), ident)
    # The jaw angle is the opening between the two jaws; each turns by half of it
    # about the wrist-yaw axis (mimic joints, computed by robot_state_publisher).
    out.append(joint(f"{prefix}_jaw", "revolute", parent, f"{prefix}_jaw_link", zero, *JAW_LIMITS))
    out.append(link(f"{prefix}_jaw_link"))
    jaw_body = box((0.0015, 0.0102, 0.003), (0, 0.0051, 0), "tool_black")
    for i, m in ((1, 0.5), (2, -0.5)):
        out.append(joint(f"{prefix}_jaw_{i}_joint", "revolute", parent, f"{prefix}_jaw_{i}_link", zero,
                         -1.0, 1.0, mimic=(f"{prefix}_jaw", m)))
        out.append(link(f"{prefix}_jaw_{i}_link", jaw_body))
    r_tip = [row[:3] for row in TOOLTIP]
    out.append(joint(f"{prefix}_tool_tip_joint", "fixed", parent, f"{prefix}_tool_tip_link",
                     origin([row[3] for row in TOOLTIP], r_tip)))
    out.append(link(f"{prefix}_tool_tip_link"))
    return "".join(out)


def camera():
    # ECM tip: optical convention (z forward = world -z, x right = world +x, y down = world -y).
    r_opt = [[1, 0, 0], [0, -1, 0], [0, 0, -1]]
    ident = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    out = [joint("ECM_tip_joint", "fixed", "world", "ECM_tip", origin((0, 0, CAMERA_HEIGHT), r_opt))]
    out.append(link("ECM_tip", cylinder(0.05, 0.006, (0, 0, -0.025), material="arm_grey")))
    for side, sx in (("left", -STEREO_BASELINE / 2), ("right", STEREO_BASELINE / 2)):
        out.append(joint(f"camera_{side}_joint", "fixed", "ECM_tip", f"camera_{side}_optical",
                         origin((sx, 0, 0), ident)))
        out.append(link(f"camera_{side}_optical"))
    return "".join(out)


def urdf():
    head = ('<?xml version="1.0"?>\n'
            "<!-- Generated by urdf/make_urdf.py: edit that, not this. See urdf/README.md. -->\n"
            '<robot name="davinci">\n'
            '  <material name="steel"><color rgba="0.75 0.75 0.78 1"/></material>\n'
            '  <material name="tool_black"><color rgba="0.12 0.12 0.12 1"/></material>\n'
            '  <material name="arm_grey"><color rgba="0.45 0.47 0.5 1"/></material>\n'
            '  <material name="tissue"><color rgba="0.85 0.55 0.5 1"/></material>\n')
    world = link("world")
    pad = (joint("tissue_pad_joint", "fixed", "world", "tissue_pad",
                 origin((0, 0, 0), [[1, 0, 0], [0, 1, 0], [0, 0, 1]]))
           + link("tissue_pad", box((0.1, 0.07, 0.01), (0, 0, -0.005), "tissue")))
    return head + world + pad + camera() + arm("PSM1", *ARMS["PSM1"]) + arm("PSM2", *ARMS["PSM2"]) + "</robot>\n"


if __name__ == "__main__":
    text = urdf()
    if "--check" in sys.argv:
        if OUT.read_text() != text:
            sys.exit(f"{OUT} is stale: run python3 urdf/make_urdf.py")
        print(f"{OUT} is current")
    else:
        OUT.write_text(text)
        print(f"wrote {OUT}")
