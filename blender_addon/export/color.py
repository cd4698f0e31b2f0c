"""The file's working colour space to covray's linear Rec.709, and back.

Blender 5 lets each file choose its working space (Linear Rec.709, Linear Rec.2020, ACEScg).
Shader colours and float images are in that space; covray works in linear Rec.709. The
matrices come from Blender's own colour management (``mathutils.Color``), so they follow the
OpenColorIO configuration Blender uses.
"""

import numpy as np


def working_to_rec709() -> np.ndarray:
    """3x3 matrix taking working-space RGB (column vectors) to linear Rec.709."""
    from mathutils import Color

    m = np.eye(3)
    if not hasattr(Color, "from_scene_linear_to_rec709_linear"):
        return m
    for i in range(3):
        e = [0.0, 0.0, 0.0]
        e[i] = 1.0
        m[:, i] = tuple(Color(e).from_scene_linear_to_rec709_linear())
    return m


def working_space_name() -> str:
    import bpy

    cs = getattr(bpy.data, "colorspace", None)
    return getattr(cs, "working_space", "Linear Rec.709")


class ColorConverter:
    """Converts colours and images from the working space to Rec.709 (identity skipped)."""

    def __init__(self, matrix: np.ndarray | None = None) -> None:
        self.matrix = working_to_rec709() if matrix is None else matrix
        self.identity = bool(np.allclose(self.matrix, np.eye(3), atol=1e-6))

    def rgb(self, c: tuple[float, ...] | list[float]) -> list[float]:
        v = np.asarray(c[:3], dtype=np.float64)
        if not self.identity:
            v = self.matrix @ v
        return [float(x) for x in v]

    def image(self, rgb: np.ndarray) -> np.ndarray:
        """Converts an (..., 3+) float array in place (extra channels are left alone)."""
        if not self.identity:
            rgb[..., :3] = rgb[..., :3] @ self.matrix.T.astype(np.float32)
        return rgb

    def to_working(self, rgb: np.ndarray) -> np.ndarray:
        """Rec.709 back to the working space (for the Combined pass)."""
        if not self.identity:
            rgb[..., :3] = rgb[..., :3] @ np.linalg.inv(self.matrix).T.astype(np.float32)
        return rgb
