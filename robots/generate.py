#!/usr/bin/env python3
"""Writes robots/{panda,tiago,icub}/*.urdf from published kinematic facts.

Run from the repository root: `python3 robots/generate.py`. The URDFs are
checked in; this script is how their numbers were made, so a reviewer can
check each joint against its source:

- panda: Franka Emika's published modified-DH table (Craig convention;
  a, d, alpha per joint, flange d = 0.107, hand turned -45 deg about the
  flange axis, TCP 0.1034 beyond the hand) and the joint limits of the
  Franka datasheet.
- tiago: PAL Robotics' TIAGo datasheet and tiago_description joint layout
  (torso lift 0..0.35 m, 7-DoF arm, pan-tilt head with an RGB-D camera),
  rounded; an approximation of the real robot, not a calibrated model.
- icub: the iKin standard-DH tables of the iCub arms and eyes (iCub wiki,
  "ICubForwardKinematics", version 1 kinematics), with the iCub root frame
  (x backwards, z up) under a base_link that faces +x.

Collision geometry is primitive: spheres and cylinders along each link.
"""
import math, os

def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]

def rz(t):
    c, s = math.cos(t), math.sin(t)
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]

def rx(t):
    c, s = math.cos(t), math.sin(t)
    return [[1, 0, 0], [0, c, -s], [0, s, c]]

def rpy_of(r):
    pitch = math.asin(max(-1.0, min(1.0, -r[2][0])))
    if abs(r[2][0]) < 0.999999:
        roll = math.atan2(r[2][1], r[2][2])
        yaw = math.atan2(r[1][0], r[0][0])
    else:
        roll = 0.0
        yaw = math.atan2(-r[0][1], r[1][1])
    return (roll, pitch, yaw)

def fmt(v):
    out = []
    for x in v:
        x = round(x, 9)
        if x == 0:
            x = 0.0
        out.append(repr(x))
    return " ".join(out)

def dh_fixed(a, d, alpha, offset):
    """Rz(offset) Tz(d) Tx(a) Rx(alpha) as (xyz, rpy)."""
    r = matmul(rz(offset), rx(alpha))
    c, s = math.cos(offset), math.sin(offset)
    return ((c * a, s * a, d), rpy_of(r))

class Urdf:
    def __init__(self, name, comment):
        self.lines = ['<?xml version="1.0"?>', "<!-- " + comment + " -->", '<robot name="%s">' % name]
    def link(self, name, shapes=()):
        self.lines.append('  <link name="%s">' % name)
        for (xyz, rpy, geom) in shapes:
            self.lines.append('    <collision>')
            self.lines.append('      <origin xyz="%s" rpy="%s"/>' % (fmt(xyz), fmt(rpy)))
            self.lines.append('      <geometry>%s</geometry>' % geom)
            self.lines.append('    </collision>')
        self.lines.append('  </link>')
    def joint(self, name, kind, parent, child, xyz, rpy, axis=(0, 0, 1), limits=None):
        self.lines.append('  <joint name="%s" type="%s">' % (name, kind))
        self.lines.append('    <parent link="%s"/>' % parent)
        self.lines.append('    <child link="%s"/>' % child)
        self.lines.append('    <origin xyz="%s" rpy="%s"/>' % (fmt(xyz), fmt(rpy)))
        if kind != "fixed":
            self.lines.append('    <axis xyz="%s"/>' % fmt(axis))
        if limits is not None:
            self.lines.append('    <limit lower="%r" upper="%r" effort="10" velocity="1"/>' % limits)
        self.lines.append('  </joint>')
    def write(self, path):
        self.lines.append('</robot>')
        with open(path, "w") as f:
            f.write("\n".join(self.lines) + "\n")

def sphere(r):
    return '<sphere radius="%r"/>' % r

def cyl(r, l):
    return '<cylinder radius="%r" length="%r"/>' % (r, l)

def box(x, y, z):
    return '<box size="%r %r %r"/>' % (x, y, z)

def beads(to, r, n=3):
    """Spheres from a link's origin to `to` (the next joint, in this link's frame)."""
    length = math.sqrt(sum(c * c for c in to))
    if length < 1e-6:
        return [((0, 0, 0), (0, 0, 0), sphere(r))]
    k = max(2, int(math.ceil(length / r)) + 1) if n is None else n
    return [(tuple(c * i / (k - 1) for c in to), (0, 0, 0), sphere(r)) for i in range(k)]

def panda():
    # Franka Emika Panda, modified DH (a_{i-1}, d_i, alpha_{i-1}) and limits.
    dh = [
        (0.0, 0.333, 0.0, (-2.8973, 2.8973)),
        (0.0, 0.0, -math.pi / 2, (-1.7628, 1.7628)),
        (0.0, 0.316, math.pi / 2, (-2.8973, 2.8973)),
        (0.0825, 0.0, math.pi / 2, (-3.0718, -0.0698)),
        (-0.0825, 0.384, -math.pi / 2, (-2.8973, 2.8973)),
        (0.0, 0.0, math.pi / 2, (-0.0175, 3.7525)),
        (0.088, 0.0, math.pi / 2, (-2.8973, 2.8973)),
    ]
    u = Urdf("panda", "Franka Emika Panda from the published modified-DH table; written by robots/generate.py")
    origins = []
    for (a, d, alpha, _) in dh:
        origins.append(((a, -math.sin(alpha) * d, math.cos(alpha) * d), (alpha, 0.0, 0.0)))
    # Collision spheres/cylinders per link, in that link's frame.
    shapes = {
        0: [((0, 0, 0.07), (0, 0, 0), cyl(0.09, 0.14)), ((-0.05, 0, 0.05), (0, 0, 0), box(0.2, 0.16, 0.1))],
        1: [((0, 0, -0.1), (0, 0, 0), cyl(0.06, 0.2))],
        2: [((0, -0.08, 0), (math.pi / 2, 0, 0), cyl(0.06, 0.16))],
        3: [((0, 0, -0.07), (0, 0, 0), cyl(0.06, 0.14)), ((0.0825, 0, 0), (0, 0, 0), sphere(0.06))],
        4: [((0, 0, 0), (0, 0, 0), sphere(0.06)), ((-0.0825, 0.19, 0), (math.pi / 2, 0, 0), cyl(0.055, 0.22))],
        5: [((0, 0, -0.1), (0, 0, 0), cyl(0.05, 0.14))],
        6: [((0.044, 0, 0), (0, 0, 0), box(0.14, 0.09, 0.09))],
        7: [((0, 0, 0.055), (0, 0, 0), cyl(0.045, 0.07))],
    }
    for i in range(8):
        u.link("panda_link%d" % i, shapes.get(i, []))
        if i > 0:
            xyz, rpy = origins[i - 1]
            u.joint("panda_joint%d" % i, "revolute", "panda_link%d" % (i - 1), "panda_link%d" % i,
                    xyz, rpy, (0, 0, 1), dh[i - 1][3])
    u.link("panda_link8")
    u.joint("panda_joint8", "fixed", "panda_link7", "panda_link8", (0, 0, 0.107), (0, 0, 0))
    u.link("panda_hand", [((0, 0, 0.033), (0, 0, 0), box(0.06, 0.2, 0.066))])
    u.joint("panda_hand_joint", "fixed", "panda_link8", "panda_hand", (0, 0, 0), (0, 0, -math.pi / 4))
    u.link("panda_hand_tcp")
    u.joint("panda_hand_tcp_joint", "fixed", "panda_hand", "panda_hand_tcp", (0, 0, 0.1034), (0, 0, 0))
    u.link("panda_camera")
    # An eye-in-hand camera looking along the hand's approach axis.
    u.joint("panda_camera_joint", "fixed", "panda_hand", "panda_camera", (0.05, 0, 0.04), (0, -math.pi / 2, 0))
    for side, sign in (("left", 1), ("right", -1)):
        u.link("panda_%sfinger" % side, [((0, sign * 0.012, 0.026), (0, 0, 0), box(0.02, 0.015, 0.05))])
        u.joint("panda_finger_joint%d" % (1 if sign > 0 else 2), "prismatic", "panda_hand",
                "panda_%sfinger" % side, (0, 0, 0.0584), (0, 0, 0), (0, sign, 0), (0.0, 0.04))
    u.write("robots/panda/panda.urdf")

def tiago():
    u = Urdf("tiago", "PAL Robotics TIAGo (approximate layout from the datasheet and tiago_description); written by robots/generate.py")
    u.link("base_footprint")
    u.link("base_link", [((0, 0, 0.04), (0, 0, 0), cyl(0.27, 0.276))])
    u.joint("base_footprint_joint", "fixed", "base_footprint", "base_link", (0, 0, 0.0985), (0, 0, 0))
    u.link("torso_fixed_link", [((0, 0, 0.3), (0, 0, 0), box(0.22, 0.26, 0.6))])
    u.joint("torso_fixed_joint", "fixed", "base_link", "torso_fixed_link", (-0.062, 0, 0.193), (0, 0, 0))
    u.link("torso_lift_link", [((-0.01, 0, -0.1), (0, 0, 0), box(0.26, 0.3, 0.25))])
    u.joint("torso_lift_joint", "prismatic", "torso_fixed_link", "torso_lift_link", (0, 0, 0.597), (0, 0, 0),
            (0, 0, 1), (0.0, 0.35))
    u.link("head_1_link")
    u.joint("head_1_joint", "revolute", "torso_lift_link", "head_1_link", (0.182, 0, 0), (0, 0, 0),
            (0, 0, 1), (-1.309, 1.309))
    u.link("head_2_link", [((0.03, 0, 0.09), (0, 0, 0), box(0.16, 0.24, 0.16))])
    # Positive tilt looks down.
    u.joint("head_2_joint", "revolute", "head_1_link", "head_2_link", (0.005, 0, 0.098), (0, 0, 0),
            (0, 1, 0), (-0.785, 1.047))
    u.link("xtion_link")
    u.joint("xtion_joint", "fixed", "head_2_link", "xtion_link", (0.11, 0, 0.102), (0, 0, 0))
    arm = [
        ("arm_1_joint", (0.155, 0.014, -0.151), (0, 0, -math.pi / 2), (0.0698, 2.7227)),
        ("arm_2_joint", (0.125, 0.0195, -0.031), (-math.pi / 2, 0, 0), (-1.5, 1.0472)),
        ("arm_3_joint", (0.0895, 0, -0.0015), (-math.pi / 2, 0, math.pi / 2), (-3.534, 1.5708)),
        ("arm_4_joint", (-0.02, -0.027, -0.222), (-math.pi / 2, -math.pi / 2, 0), (-0.3927, 2.3562)),
        ("arm_5_joint", (-0.162, 0.02, 0.027), (0, -math.pi / 2, 0), (-2.0944, 2.0944)),
        ("arm_6_joint", (0, 0, 0.15), (-math.pi / 2, -math.pi / 2, 0), (-1.4137, 1.4137)),
        ("arm_7_joint", (0, 0, 0), (math.pi / 2, 0, math.pi / 2), (-2.0944, 2.0944)),
    ]
    parent = "torso_lift_link"
    for i, (name, xyz, rpy, lim) in enumerate(arm):
        child = "arm_%d_link" % (i + 1)
        nxt = arm[i + 1][1] if i + 1 < len(arm) else (0, 0, 0.046)
        u.link(child, beads(nxt, 0.045))
        u.joint(name, "revolute", parent, child, xyz, rpy, (0, 0, 1), lim)
        parent = child
    u.link("arm_tool_link", [((0, 0, 0.05), (0, 0, 0), cyl(0.04, 0.1))])
    u.joint("arm_tool_joint", "fixed", "arm_7_link", "arm_tool_link", (0, 0, 0.046), (0, 0, 0))
    u.link("gripper_link", [((0, 0, 0.04), (0, 0, 0), box(0.06, 0.12, 0.08))])
    u.joint("gripper_joint", "fixed", "arm_tool_link", "gripper_link", (0, 0, 0.1), (0, 0, 0))
    for side, sign in (("left", 1), ("right", -1)):
        u.link("gripper_%s_finger_link" % side, [((0, sign * 0.008, 0.05), (0, 0, 0), box(0.02, 0.012, 0.08))])
        u.joint("gripper_%s_finger_joint" % side, "prismatic", "gripper_link", "gripper_%s_finger_link" % side,
                (0, 0, 0.06), (0, 0, 0), (0, sign, 0), (0.0, 0.045))
    u.link("gripper_grasping_frame")
    u.joint("gripper_grasping_frame_joint", "fixed", "gripper_link", "gripper_grasping_frame", (0, 0, 0.14), (0, 0, 0))
    u.write("robots/tiago/tiago.urdf")

def icub():
    u = Urdf("icub", "iCub from the iKin DH tables (version 1); written by robots/generate.py")
    d = math.radians
    u.link("base_link")
    u.link("root_link", [((0.0, 0, -0.05), (0, 0, 0), box(0.1, 0.16, 0.1))])
    # iCub's root frame has x pointing backwards.
    u.joint("base_fixed_joint", "fixed", "base_link", "root_link", (0, 0, 0), (0, 0, math.pi))
    h0 = ((0, 0, 0), rpy_of([[0, -1, 0], [0, 0, -1], [1, 0, 0]]))
    torso = [
        ("torso_pitch", (0.032, 0.0, math.pi / 2, 0.0), (d(-22), d(70))),
        ("torso_roll", (0.0, -0.0055, math.pi / 2, -math.pi / 2), (d(-30), d(30))),
    ]
    parent, origin = "root_link", h0
    for name, (a, dd, al, off), lim in torso:
        child = name + "_link"
        u.link(child, [])
        u.joint(name, "revolute", parent, child, origin[0], origin[1], (0, 0, 1), lim)
        parent, origin = child, dh_fixed(a, dd, al, off)
    u.link("chest", [((0, 0, 0), (0, 0, 0), sphere(0.05))])
    u.joint("torso_yaw", "revolute", parent, "chest", origin[0], origin[1], (0, 0, 1), (d(-50), d(50)))
    arms = {
        "r": [(-0.0233647, -0.1433, -math.pi / 2, d(-105)), (0.0, 0.10774, -math.pi / 2, -math.pi / 2),
              (0.0, 0.0, math.pi / 2, -math.pi / 2), (-0.015, 0.15228, -math.pi / 2, d(-105)),
              (0.015, 0.0, math.pi / 2, 0.0), (0.0, 0.1413, math.pi / 2, -math.pi / 2),
              (0.0, 0.0, math.pi / 2, math.pi / 2), (0.0625, 0.016, 0.0, math.pi)],
        "l": [(0.0233647, -0.1433, math.pi / 2, d(105)), (0.0, 0.10774, math.pi / 2, math.pi / 2),
              (0.0, 0.0, -math.pi / 2, -math.pi / 2), (0.015, 0.15228, -math.pi / 2, d(75)),
              (-0.015, 0.0, math.pi / 2, 0.0), (0.0, 0.1373, math.pi / 2, -math.pi / 2),
              (0.0, 0.0, math.pi / 2, math.pi / 2), (0.0625, -0.016, 0.0, 0.0)],
    }
    names = ["shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_prosup", "wrist_pitch", "wrist_yaw"]
    limits = [(d(-95), d(10)), (d(0), d(160)), (d(-37), d(80)), (d(15), d(106)), (d(-60), d(60)), (d(-80), d(25)), (d(-20), d(25))]
    for side, table in arms.items():
        parent = "chest"
        origin = dh_fixed(*table[0])
        for k, name in enumerate(names):
            child = "%s_%s_link" % (side, name)
            nxt = dh_fixed(*table[k + 1])[0]
            radius = 0.035 if k < 4 else 0.03
            u.link(child, beads(nxt, radius) if k != 6 else [])
            u.joint("%s_%s" % (side, name), "revolute", parent, child, origin[0], origin[1], (0, 0, 1), limits[k])
            parent, origin = child, dh_fixed(*table[k + 1])
        u.link("%s_hand" % side, [((-0.03, 0, 0), (0, 0, 0), box(0.08, 0.03, 0.06))])
        u.joint("%s_hand_joint" % side, "fixed", parent, "%s_hand" % side, origin[0], origin[1])
        # The hand's fingers, reduced to one closing coordinate.
        u.link("%s_hand_fingers" % side, [((-0.02, 0, -0.03), (0, 0, 0), box(0.05, 0.025, 0.02))])
        u.joint("%s_hand_finger" % side, "revolute", "%s_hand" % side, "%s_hand_fingers" % side,
                (-0.03, 0, -0.03), (0, 0, 0), (0, 1, 0), (0.0, d(90)))
    # Head: the eye chain branches at the torso yaw joint.
    eye = [(0.00231, -0.1933, -math.pi / 2, -math.pi / 2), (0.033, 0.0, math.pi / 2, math.pi / 2),
           (0.0, 0.001, -math.pi / 2, -math.pi / 2), (-0.054, 0.0825, -math.pi / 2, math.pi / 2),
           (0.0, 0.034, -math.pi / 2, 0.0), (0.0, 0.0, math.pi / 2, -math.pi / 2)]
    parent = "chest"
    origin = dh_fixed(*eye[0])
    for k, (name, lim) in enumerate([("neck_pitch", (d(-40), d(30))), ("neck_roll", (d(-20), d(20))),
                                     ("neck_yaw", (d(-45), d(45))), ("eyes_tilt", (d(-35), d(15))),
                                     ("eyes_version", (d(-50), d(50)))]):
        child = name + "_link"
        shapes = [((0, 0, 0), (0, 0, 0), sphere(0.07))] if name == "neck_yaw" else []
        u.link(child, shapes)
        u.joint(name, "revolute", parent, child, origin[0], origin[1], (0, 0, 1), lim)
        parent, origin = child, dh_fixed(*eye[k + 1])
    u.link("eye_camera")
    u.joint("eye_camera_joint", "fixed", parent, "eye_camera", origin[0], origin[1])
    u.write("robots/icub/icub.urdf")

if __name__ == "__main__":
    panda()
    tiago()
    icub()
