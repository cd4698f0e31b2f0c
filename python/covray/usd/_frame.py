"""The one place where a stage's up axis and units become covray's: Z up, metres.

covray scenes are Z up (docs/conventions.md). A Y-up stage is turned by +90 degrees about X
(stage +Y becomes +Z, stage +Z becomes -Y), the rotation Blender's USD importer applies. Every
length is multiplied by the stage's ``metersPerUnit``, so covray scene units are metres and the
``depth`` and footprint passes read in metres whatever the stage used.

Matrices here are numpy 4x4 arrays for column vectors (covray's convention); USD's
``Gf.Matrix4d`` is for row vectors, so a USD matrix enters as its transpose (:func:`from_gf`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pxr import UsdGeom

Mat4 = np.ndarray


def from_gf(m: Any) -> Mat4:
    """A ``Gf.Matrix4d`` (row vectors) as a column-vector numpy matrix."""
    return np.array(m, dtype=np.float64).reshape(4, 4).T


class StageFrame:
    """Converts stage-space positions, directions, lengths and matrices to covray world space."""

    def __init__(self, stage: Any) -> None:
        self.up_axis = str(UsdGeom.GetStageUpAxis(stage))
        self.meters_per_unit = float(UsdGeom.GetStageMetersPerUnit(stage))
        if not np.isfinite(self.meters_per_unit) or self.meters_per_unit <= 0:
            self.meters_per_unit = 0.01
        rot = np.eye(4)
        if self.up_axis == "Y":
            rot = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], dtype=np.float64)
        self.rotation = rot
        # world_covray = correction @ world_stage
        self.correction = np.diag([self.meters_per_unit] * 3 + [1.0]) @ rot

    def matrix(self, stage_world: Mat4) -> Mat4:
        """covray world-from-object for a stage world-from-object matrix (column vectors)."""
        return self.correction @ stage_world

    def length(self, v: float) -> float:
        """A stage length in metres."""
        return float(v) * self.meters_per_unit

    def describe(self) -> str:
        return (
            f"stage upAxis {self.up_axis}, metersPerUnit {self.meters_per_unit:g}; "
            "covray scene units are metres, Z up"
        )


# covray_scene's bounds (rust/scene/src/validate.rs): scene coordinates and radiances beyond
# them are errors in the SceneDesc; the reader skips or clamps what would exceed them, naming
# the prim, so that a damaged stage still renders (exit 2). The core's bounds are f32: 1e12 and
# 1e18 rounded to f32 lie just below their decimal values, and a value between would pass here
# and fail there.
MAX_COORDINATE = float(np.float32(1e12))
MAX_RADIANCE = float(np.float32(1e18))


def reach(m: Mat4, radius: float) -> float:
    """How far from the origin a world-from-object matrix `m` places points within `radius` of
    the object's origin (an upper bound, row by row): inf for a non-finite matrix."""
    a = np.asarray(m, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        return math.inf
    return float((np.abs(a[:3, :3]).sum(axis=1) * radius + np.abs(a[:3, 3])).max())


def row_major(m: Mat4) -> list[float]:
    """The 16 numbers of a column-vector matrix in covray's row-major order."""
    return [float(x) for x in np.asarray(m, dtype=np.float64).reshape(16)]


def decompose(m: Mat4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Translation, orthonormal rotation (polar part) and per-axis scale of an affine matrix."""
    a = np.asarray(m, dtype=np.float64)[:3, :3]
    u, _, vt = np.linalg.svd(a)
    r = u @ vt
    if np.linalg.det(r) < 0:
        u[:, -1] *= -1
        r = u @ vt
    scale = np.linalg.norm(a, axis=0)
    return np.asarray(m, dtype=np.float64)[:3, 3].copy(), r, scale
