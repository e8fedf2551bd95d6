"""Closed-form kinematics of NeRmo's planar two-link leg, in the polar coordinates of the
paper's action (Section IV-A): foot at radius r from the hip and angle psi from the
downward vertical (positive = forward), in the leg's sagittal plane.

Numbers come from the robot description (models/nermo/robot.yaml); the sign
conventions are written down there. numpy only, vectorised over legs.
"""
from __future__ import annotations

import math

import numpy as np

from nermo_sim.robot import RobotDescription, load_description


class LegKinematics:
    def __init__(self, description: RobotDescription | None = None):
        d = description or load_description()
        self.l1 = d.leg.thigh_length
        self.l2 = d.leg.shank_length
        self.r_min = abs(self.l1 - self.l2) + 1e-4
        self.r_max = self.l1 + self.l2 - 1e-4
        hip = d.joint(d.leg_joints("LF")[0])
        knee = d.joint(d.leg_joints("LF")[1])
        self.hip_limits = (hip.lower, hip.upper)
        self.knee_limits = (knee.lower, knee.upper)

    def forward(self, q1, q2):
        """Joint angles -> foot (x, z) relative to the hip [m] (x forward, z up)."""
        q1, q2 = np.asarray(q1, float), np.asarray(q2, float)
        x = self.l1 * np.sin(q1) + self.l2 * np.sin(q1 + q2)
        z = -(self.l1 * np.cos(q1) + self.l2 * np.cos(q1 + q2))
        return x, z

    def polar_forward(self, q1, q2):
        """Joint angles -> foot polar (r, psi)."""
        x, z = self.forward(q1, q2)
        return np.hypot(x, z), np.arctan2(x, -z)

    def inverse(self, r, psi):
        """Foot polar (r [m], psi [rad]) -> (q1, q2), knee behind the hip-foot line.

        r is clipped into the reachable annulus [|l1-l2|, l1+l2]; the caller clips the
        joint angles to the servo limits (the decoder does, and counts it).
        """
        r = np.clip(np.asarray(r, float), self.r_min, self.r_max)
        psi = np.asarray(psi, float)
        cos_q2 = (r * r - self.l1 ** 2 - self.l2 ** 2) / (2.0 * self.l1 * self.l2)
        q2 = np.arccos(np.clip(cos_q2, -1.0, 1.0))
        q1 = psi - np.arctan2(self.l2 * np.sin(q2), self.l1 + self.l2 * np.cos(q2))
        return q1, q2


def standing_pose(description: RobotDescription | None = None) -> dict[str, float]:
    """Servo targets of the standing pose: every foot straight under its hip at the
    neutral radius, spine, head and tail at 0."""
    d = description or load_description()
    kin = LegKinematics(d)
    q1, q2 = kin.inverse(d.leg.neutral_radius, 0.0)
    pose = {name: 0.0 for name in d.joint_names}
    for leg in ("LF", "RF", "LH", "RH"):
        hip, knee = d.leg_joints(leg)
        pose[hip], pose[knee] = float(q1), float(q2)
    return pose


def rpy_of(q_wxyz) -> tuple[float, float, float]:
    """Roll, pitch, yaw [rad] of a unit quaternion (w, x, y, z), ZYX convention: the trunk's
    orientation from the free joint (Simulation) or from /odom/ground_truth (the topic env)."""
    w, x, y, z = q_wxyz
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw
