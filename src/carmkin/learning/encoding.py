"""Learning encodings: continuous features and targets, decoded back to physical units.

Inputs (features):
- FK: prismatic joints in m; revolute joints as ``sincos`` (sin, cos) or raw ``degrees`` (paper).
- IK: tx ty tz in m; the orientation as ``matrix`` (the 9 entries of R), ``sincos`` of
  rx ry rz, or raw ``euler`` degrees (paper).

Targets, one regressor per component:
- tx ty tz and prismatic joints: metres.
- rx ry rz (FK), by ``train.encoding.rotation``:
  ``matrix``: entries of R that are polynomial in the joints' sin/cos; with the pose convention
  ``zyx`` (R = Rz Ry Rx): rx <- (R32, R33), decoded atan2; ry <- -R31, decoded asin; rz <- (R21,
  R11), decoded atan2; with ``xyz`` (R = Rx Ry Rz): rx <- (-R23, R33), ry <- R13, rz <- (-R12, R11);
  ``sincos``: (sin, cos) of the angle, decoded atan2; ``euler``: raw degrees (wraps at 180).
- revolute joints (IK): ``sincos`` decoded with atan2 into the joint's range, or ``degrees``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from carmkin.choices import DIRECTIONS, POSE_COMPONENTS, ROTATION_COMPONENTS, TRANSLATION_COMPONENTS
from carmkin.errors import UnknownChoiceError
from carmkin.kinematics.robot import CarmTable, Joint, rotation_matrices, wrap_degrees
from carmkin.learning.settings import Encoding


@dataclass(frozen=True)
class Component:
    """One learned output: a pose component (FK) or a joint (IK)."""

    name: str
    kind: str  # "translation", "rotation", "prismatic", "revolute"
    joint: Joint | None = None

    @property
    def is_angle(self) -> bool:
        return self.kind in ("rotation", "revolute")


class Task:
    """Inputs, targets and decoding for one DoF and direction."""

    def __init__(self, robot: CarmTable, direction: str, encoding: Encoding):
        if direction not in DIRECTIONS:
            raise UnknownChoiceError("direction", direction, DIRECTIONS)
        self.robot, self.direction, self.encoding = robot, direction, encoding
        if direction == "fk":
            self.input_columns = list(robot.codes)
            self.components = [Component(c, "translation") for c in TRANSLATION_COMPONENTS] + [
                Component(c, "rotation") for c in ROTATION_COMPONENTS
            ]
        else:
            self.input_columns = list(POSE_COMPONENTS)
            self.components = [
                Component(j.code, "revolute" if j.is_revolute else "prismatic", j) for j in robot.joints
            ]

    @property
    def output_columns(self) -> list[str]:
        return [c.name for c in self.components]

    def feature_joints(self) -> list[str]:
        """FK: the joint behind each feature column (a revolute joint has two as sin/cos)."""
        sincos = self.encoding.revolute == "sincos"
        return [j.code for j in self.robot.joints for _ in range(2 if j.is_revolute and sincos else 1)]

    def feature_names(self) -> list[str]:
        """FK: each feature column's name (``sin CW``, ``cos CW`` for a revolute joint as sin/cos)."""
        sincos = self.encoding.revolute == "sincos"
        return [
            name
            for j in self.robot.joints
            for name in ((f"sin {j.code}", f"cos {j.code}") if j.is_revolute and sincos else (j.code,))
        ]

    def features(self, inputs: pd.DataFrame) -> np.ndarray:
        """(N, F) features from input columns in file units."""
        if self.direction == "fk":
            columns = []
            for joint in self.robot.joints:
                values = inputs[joint.code].to_numpy(dtype=float)
                if joint.is_revolute and self.encoding.revolute == "sincos":
                    columns += [np.sin(np.deg2rad(values)), np.cos(np.deg2rad(values))]
                else:
                    columns.append(values)
            return np.column_stack(columns)
        translation = inputs[list(TRANSLATION_COMPONENTS)].to_numpy(dtype=float)
        angles = inputs[list(ROTATION_COMPONENTS)].to_numpy(dtype=float)
        if self.encoding.rotation == "matrix":
            rotation = rotation_matrices(inputs, self.robot.pose_convention).reshape(len(inputs), 9)
        elif self.encoding.rotation == "sincos":
            rotation = np.hstack([np.sin(np.deg2rad(angles)), np.cos(np.deg2rad(angles))])
        else:
            rotation = angles
        return np.hstack([translation, rotation])

    def targets(self, component: Component, outputs: pd.DataFrame) -> np.ndarray:
        """(N, k) encoded target of one component from output columns in file units."""
        values = outputs[component.name].to_numpy(dtype=float)
        if component.kind in ("translation", "prismatic"):
            return values[:, None]
        if component.kind == "revolute":
            if self.encoding.revolute == "sincos":
                return np.column_stack([np.sin(np.deg2rad(values)), np.cos(np.deg2rad(values))])
            return values[:, None]
        if self.encoding.rotation == "euler":
            return values[:, None]
        if self.encoding.rotation == "sincos":
            return np.column_stack([np.sin(np.deg2rad(values)), np.cos(np.deg2rad(values))])
        r = rotation_matrices(outputs, self.robot.pose_convention)
        if self.robot.pose_convention == "zyx":  # R = Rz Ry Rx
            return {
                "rx": np.column_stack([r[:, 2, 1], r[:, 2, 2]]),
                "ry": -r[:, 2, :1],
                "rz": np.column_stack([r[:, 1, 0], r[:, 0, 0]]),
            }[component.name]
        return {  # R = Rx Ry Rz
            "rx": np.column_stack([-r[:, 1, 2], r[:, 2, 2]]),
            "ry": r[:, 0, 2:3],
            "rz": np.column_stack([-r[:, 0, 1], r[:, 0, 0]]),
        }[component.name]

    def decode(self, component: Component, encoded: np.ndarray) -> np.ndarray:
        """(N,) component value in file units (m or deg) from its encoded prediction."""
        encoded = np.asarray(encoded, dtype=float).reshape(len(encoded), -1)
        if encoded.shape[1] == 1:
            value = encoded[:, 0]
            if component.kind == "rotation" and self.encoding.rotation == "matrix":
                return np.rad2deg(np.arcsin(np.clip(value, -1.0, 1.0)))
            return wrap_degrees(value) if component.kind == "rotation" else value
        angle = np.rad2deg(np.arctan2(encoded[:, 0], encoded[:, 1]))
        if component.kind == "revolute":  # into the joint's range: CT spans -90..270 deg
            lower = np.rad2deg(component.joint.lower)
            angle = np.where(angle < lower - 1e-9, angle + 360.0, angle)
        return angle

    def error(self, component: Component, predicted: np.ndarray, true: np.ndarray) -> np.ndarray:
        """Signed error in mm (translations, prismatic) or wrapped degrees (angles)."""
        if component.is_angle:
            return wrap_degrees(predicted - true)
        return (predicted - true) * 1000.0
