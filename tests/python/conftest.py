"""Scene dicts shared by the covray Python tests (README.md beside this file says how to run them)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest


def quad(half: float, z: float = 0.0, cx: float = 0.0, cy: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A square of half-width `half` in the plane z, centred on (cx, cy), facing +Z."""
    p = np.array(
        [
            [cx - half, cy - half, z],
            [cx + half, cy - half, z],
            [cx + half, cy + half, z],
            [cx - half, cy + half, z],
        ],
        dtype=np.float32,
    )
    return p, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)


def top_down_scene(width: int = 32, height: int = 24, spp: int = 16) -> dict[str, Any]:
    """A camera 1 unit above the z=0 plane looking straight down, image up = +Y, right = +X."""
    return {
        "camera": {
            "fov_deg": 40.0,
            "placement": {"look_at": {"origin": [0, 0, 1], "target": [0, 0, 0], "up": [0, 1, 0]}},
        },
        "film": {"width": width, "height": height},
        "sampler": {"spp": spp},
        "materials": [],
        "meshes": [],
        "instances": [],
    }


def diffuse_plane_scene(albedo: list[float], radiance: list[float], **kw: Any) -> dict[str, Any]:
    """A diffuse plane filling the view under a constant environment (Lo = albedo * radiance)."""
    d = top_down_scene(**kw)
    p, i = quad(1000.0)
    d["materials"].append({"name": "grey", "bsdf": {"type": "diffuse", "reflectance": albedo}})
    d["meshes"].append({"name": "plane", "positions": p, "indices": i})
    d["instances"].append({"mesh": "plane", "materials": ["grey"], "world_from_object": np.eye(4)})
    d["world"] = {"type": "constant", "radiance": radiance}
    return d


@pytest.fixture
def plane_dict() -> dict[str, Any]:
    return diffuse_plane_scene([0.8, 0.5, 0.2], [1.0, 2.0, 0.5])


def heavy_scene(spp: int) -> dict[str, Any]:
    """A 128x128 lit plane: 64 tiles of 16x16 pixels, each `spp` samples per pixel."""
    return diffuse_plane_scene([0.5, 0.5, 0.5], [1.0, 1.0, 1.0], width=128, height=128, spp=spp)


def grid_mesh(n: int) -> tuple[np.ndarray, np.ndarray]:
    """An n x n grid of quads (2 n^2 triangles) over [-1, 1]^2 at z = 0."""
    xs = np.linspace(-1.0, 1.0, n + 1, dtype=np.float32)
    x, y = np.meshgrid(xs, xs)
    positions = np.stack([x, y, np.zeros_like(x)], axis=-1).reshape(-1, 3)
    k = np.arange(n * n)
    v = (k // n) * (n + 1) + k % n
    indices = np.stack([v, v + 1, v + n + 2, v, v + n + 2, v + n + 1], axis=-1).reshape(-1, 3)
    return positions, indices.astype(np.uint32)
