"""The benchmark harness's scenes (issue 7), built procedurally as SceneDesc dicts.

Main scenes (written as USD stages by ``stage_io.write_stage``, read back by ``covray.usd``):

- ``two_planes``, ``texture``, ``snails``: the paper's experiments, from ``cpt_scenes``.
- ``astronaut``: small bright emitters seen in a normal-mapped glossy visor (a sphere with a
  dense bump map, roughness 0.12), over a dark floor: the paper's ASTRONAUT-like case, where a
  glossy reflection of tiny lights is all high-frequency lighting.
- ``caustic``: a bumpy glass slab (a displaced heightfield, closed, smooth normals) under a
  small area light, casting a caustic onto a textured floor, seen next to a glittery ball
  that reflects it (the paper's CAUSTIC has a glittery normal-mapped spoon): a near-mirror
  metal (GGX alpha 0.01) under random bumps about a tenth of a pixel across (1024 around the
  ball), so a pixel sees their aggregate glint. The bidirectional integrators' scene: the
  caustic reaches the camera through the ball only by connections at the ball, whose
  unfiltered BSDF is a near-mirror at a random bump normal.
- ``cornell``: a diffuse Cornell-box-like room lit by a ceiling quad, the control where texture
  prefiltering has nothing to act on.

Stress scenes (``STRESS``, rendered from their SceneDesc directly): grazing textured planes,
a room at 1e-3 and at 1e5 scale, roughness 1e-4 strips, 64-bounce glass, extreme-slope normal
maps and degenerate uv mappings.

Every builder takes ``res`` (square film) and returns a fresh dict; the integrator is chosen
by the harness (``set_integrator``).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable

import cpt_scenes
import numpy as np
from make_scenes import icosphere, quad


def set_integrator(desc: dict, integrator: str, filter_textures: bool, spp: int, seed: int) -> dict:
    """A copy of `desc` rendering with `integrator` at `spp` and `seed`."""
    d = copy.deepcopy(desc)
    integ = d.setdefault("integrator", {})
    integ["type"] = integrator
    integ["filter_textures"] = filter_textures
    d["sampler"] = {"type": "sobol", "spp": int(spp), "seed": int(seed)}
    return d


def _resize(d: dict, res: int) -> dict:
    d["film"]["width"] = d["film"]["height"] = int(res)
    return d


def _preset(d: dict, max_depth: int, rr_depth: int) -> dict:
    d["integrator"] = {"type": "pt", "max_depth": max_depth, "rr_depth": rr_depth, "filter_textures": True}
    return d


# ------------------------------------------------------------------------ the paper's scenes


def two_planes(res: int = 256) -> dict:
    return _resize(cpt_scenes.two_planes("pt", True, 1), res)


def texture(res: int = 256) -> dict:
    return _resize(cpt_scenes.texture("pt", True, 1), res)


def snails(res: int = 256) -> dict:
    return _resize(cpt_scenes.snails("pt", True, 1), res)


# ------------------------------------------------------------------------ new scenes


def _diffuse(name: str, albedo) -> dict:
    return {"name": name, "bsdf": {"type": "diffuse", "reflectance": albedo}}


def _emitter(name: str, radiance, two_sided: bool = False) -> dict:
    return {
        "name": name,
        "bsdf": {"type": "diffuse", "reflectance": 0.0},
        "emission": radiance,
        "emission_two_sided": two_sided,
    }


def _normal_mapped_metal(name: str, roughness: float, f0, strength: float = 1.0) -> dict:
    return {
        "name": name,
        "bsdf": {"type": "conductor", "roughness": roughness, "fresnel": {"schlick": f0}},
        "normal_map": {"texture": "bumps", "strength": strength},
    }


def _place(d: dict, mesh: dict, material: str) -> None:
    d["meshes"].append(mesh)
    d["instances"].append({"mesh": mesh["name"], "materials": [material]})


def astronaut(res: int = 256) -> dict:
    d = cpt_scenes._base([0.0, -3.6, 1.3], [0.0, 0.0, 0.9], 38.0, "pt", True, 1)
    _preset(d, 6, 4)
    d["textures"].append(cpt_scenes._bumpy_normal_map(n=512, freq=24, amp=0.3))
    d["materials"].append(_normal_mapped_metal("visor", 0.12, [0.9, 0.85, 0.7]))
    _place(d, cpt_scenes.uv_sphere("visor", (0.0, 0.0, 0.9), 0.85, 64, 128, uv_repeat=6.0), "visor")
    d["materials"].append(_diffuse("floor", 0.2))
    _place(d, quad("floor", [(-8, -8, 0), (8, -8, 0), (8, 8, 0), (-8, 8, 0)]), "floor")
    # Small bright lights in front of the visor (behind and around the camera): the reflection
    # of each is a few pixels wide, broken up by the bump map.
    lights = (
        ((-0.9, -2.4, 2.2), [60.0, 50.0, 40.0]),
        ((0.8, -2.8, 1.9), [30.0, 45.0, 60.0]),
        ((0.1, -2.0, 2.8), [70.0, 70.0, 70.0]),
        ((-1.6, -1.2, 1.1), [60.0, 30.0, 20.0]),
    )
    for k, (c, rad) in enumerate(lights):
        name = f"lamp{k}"
        d["materials"].append(_emitter(name, rad))
        _place(d, icosphere(name, c, 0.06, 2), name)
    d["world"] = {"type": "constant", "radiance": [0.03, 0.035, 0.04]}
    return _resize(d, res)


def heightfield_slab(
    name: str, center, size: tuple[float, float], thickness: float, n: int, amp: float, freq: float
) -> dict:
    """A closed slab whose top face is the heightfield z = amp sin(2 pi f x) sin(2 pi f y) (on a
    n x n grid, smooth analytic normals), with a flat bottom and four side walls, wound outward."""
    cx, cy, cz = center
    sx, sy = size
    xs = np.linspace(-sx / 2, sx / 2, n + 1)
    ys = np.linspace(-sy / 2, sy / 2, n + 1)
    X, Y = np.meshgrid(xs, ys)  # [row j (y), col i (x)]
    k = 2 * math.pi * freq
    H = amp * np.sin(k * X) * np.sin(k * Y)
    dHx = amp * k * np.cos(k * X) * np.sin(k * Y)
    dHy = amp * k * np.sin(k * X) * np.cos(k * Y)
    top_z = cz + thickness / 2 + H
    pos: list[np.ndarray] = []
    nrm: list[np.ndarray] = []
    idx: list[int] = []

    def add(p: np.ndarray, nn: np.ndarray) -> int:
        pos.append(p)
        nrm.append(nn / np.linalg.norm(nn))
        return len(pos) - 1

    top = np.empty((n + 1, n + 1), dtype=np.int64)
    bot = np.empty((n + 1, n + 1), dtype=np.int64)
    for j in range(n + 1):
        for i in range(n + 1):
            top[j, i] = add(
                np.array([cx + X[j, i], cy + Y[j, i], top_z[j, i]]), np.array([-dHx[j, i], -dHy[j, i], 1.0])
            )
            bot[j, i] = add(
                np.array([cx + X[j, i], cy + Y[j, i], cz - thickness / 2]), np.array([0, 0, -1.0])
            )
    for j in range(n):
        for i in range(n):
            a, b, c, e = top[j, i], top[j, i + 1], top[j + 1, i + 1], top[j + 1, i]
            idx += [a, b, c, a, c, e]  # counter-clockwise seen from +z
            a, b, c, e = bot[j, i], bot[j, i + 1], bot[j + 1, i + 1], bot[j + 1, i]
            idx += [a, c, b, a, e, c]

    def wall(ring_top: list[int], ring_bot: list[int], out: np.ndarray) -> None:
        t = [add(pos[v].copy(), out) for v in ring_top]
        b = [add(pos[v].copy(), out) for v in ring_bot]
        for m in range(len(t) - 1):
            idx.extend([b[m], b[m + 1], t[m + 1], b[m], t[m + 1], t[m]])

    wall(list(top[0, :]), list(bot[0, :]), np.array([0, -1.0, 0]))  # y = -sy/2, x increasing
    wall(list(top[:, n]), list(bot[:, n]), np.array([1.0, 0, 0]))  # x = +sx/2, y increasing
    wall(list(top[n, ::-1]), list(bot[n, ::-1]), np.array([0, 1.0, 0]))  # y = +sy/2, x decreasing
    wall(list(top[::-1, 0]), list(bot[::-1, 0]), np.array([-1.0, 0, 0]))  # x = -sx/2, y decreasing
    return {
        "name": name,
        "positions": np.asarray(pos).ravel().tolist(),
        "normals": np.asarray(nrm).ravel().tolist(),
        "indices": [int(i) for i in idx],
    }


def caustic(res: int = 256) -> dict:
    d = cpt_scenes._base([0.0, -3.4, 2.0], [0.0, 0.2, 0.35], 42.0, "pt", True, 1)
    _preset(d, 12, 8)
    floor_tex = cpt_scenes._floor_texture("checker")
    floor_tex["checks"] = [24, 24]
    floor_tex["color0"], floor_tex["color1"] = [0.7, 0.7, 0.65], [0.25, 0.25, 0.3]
    d["textures"] += [floor_tex, cpt_scenes._random_normal_map(n=512, cells=128, rms_slope=0.25)]
    d["materials"].append(
        {"name": "floor", "bsdf": {"type": "diffuse", "reflectance": {"texture": "floor_tex"}}}
    )
    _place(d, quad("floor", [(-3, -3, 0), (3, -3, 0), (3, 3, 0), (-3, 3, 0)]), "floor")
    d["materials"].append({"name": "glass", "bsdf": {"type": "dielectric", "roughness": 0.0, "ior": 1.5}})
    _place(d, heightfield_slab("slab", (-0.35, 0.4, 0.9), (1.1, 1.1), 0.12, 48, 0.025, 2.0), "glass")
    d["materials"].append(_normal_mapped_metal("ball", 0.1, [0.95, 0.95, 0.95]))
    _place(d, cpt_scenes.uv_sphere("ball", (0.85, 0.1, 0.45), 0.45, 48, 96, uv_repeat=8.0), "ball")
    # A small light above the slab: 0.2 m square, facing down (light meshes emit toward their
    # front face, counter-clockwise seen from below).
    d["materials"].append(_emitter("lamp", [400.0, 380.0, 340.0]))
    lx, ly, lz, h = -0.35, 0.4, 2.6, 0.1
    _place(
        d,
        quad(
            "lamp", [(lx - h, ly - h, lz), (lx - h, ly + h, lz), (lx + h, ly + h, lz), (lx + h, ly - h, lz)]
        ),
        "lamp",
    )
    d["world"] = {"type": "constant", "radiance": [0.02, 0.02, 0.02]}
    return _resize(d, res)


def _box(name: str, x0, y0, z0, x1, y1, z1) -> dict:
    """An axis-aligned box, faces wound outward, flat-shaded (no normals)."""
    c = [(x, y, z) for z in (z0, z1) for y in (y0, y1) for x in (x0, x1)]
    faces = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    idx = []
    for a, b, e, f in faces:
        idx += [a, b, e, a, e, f]
    return {"name": name, "positions": [v for p in c for v in p], "indices": idx}


def cornell(res: int = 256, scale: float = 1.0) -> dict:
    s = float(scale)

    def sc(p):
        return tuple(s * v for v in p)

    d = cpt_scenes._base(list(sc((0.0, -3.9, 1.0))), list(sc((0.0, 0.0, 1.0))), 40.0, "pt", True, 1)
    _preset(d, 8, 4)
    d["materials"] += [
        _diffuse("white", 0.75),
        _diffuse("red", [0.65, 0.06, 0.05]),
        _diffuse("green", [0.12, 0.5, 0.1]),
        _emitter("ceiling_light", [17.0, 12.0, 4.0]),
    ]
    walls = {
        "floor": ([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], "white"),
        "ceiling": ([(-1, -1, 2), (-1, 1, 2), (1, 1, 2), (1, -1, 2)], "white"),
        "back": ([(-1, 1, 0), (1, 1, 0), (1, 1, 2), (-1, 1, 2)], "white"),
        "left": ([(-1, -1, 0), (-1, 1, 0), (-1, 1, 2), (-1, -1, 2)], "red"),
        "right": ([(1, -1, 0), (1, -1, 2), (1, 1, 2), (1, 1, 0)], "green"),
        "light": (
            [(-0.25, -0.25, 1.99), (-0.25, 0.25, 1.99), (0.25, 0.25, 1.99), (0.25, -0.25, 1.99)],
            "ceiling_light",
        ),
    }
    for name, (pts, mat) in walls.items():
        _place(d, quad(name, [sc(p) for p in pts]), mat)
    _place(d, _box("tall", *sc((-0.6, 0.0, 0.0)), *sc((-0.05, 0.55, 1.2))), "white")
    _place(d, _box("short", *sc((0.1, -0.5, 0.0)), *sc((0.65, 0.05, 0.6))), "white")
    d["world"] = {"type": "none"}
    return _resize(d, res)


SCENES: dict[str, Callable[[int], dict]] = {
    "two_planes": two_planes,
    "texture": texture,
    "snails": snails,
    "astronaut": astronaut,
    "caustic": caustic,
    "cornell": cornell,
}
"""The main scenes, in report order."""


# ------------------------------------------------------------------------ stress scenes


def stress_grazing(res: int = 64) -> dict:
    """A textured plane 20 km long seen from 2 cm above it: footprints of extreme anisotropy."""
    d = cpt_scenes._base([0.0, 0.0, 0.02], [0.0, 50.0, 0.0], 60.0, "pt", True, 1)
    _preset(d, 4, 3)
    d["textures"].append(cpt_scenes._floor_texture("noise"))
    d["materials"].append(
        {"name": "floor", "bsdf": {"type": "diffuse", "reflectance": {"texture": "floor_tex"}}}
    )
    mesh = quad("floor", [(-10000, -1, 0), (10000, -1, 0), (10000, 20000, 0), (-10000, 20000, 0)])
    mesh["uvs"] = [0, 0, 4000, 0, 4000, 4000, 0, 4000]
    _place(d, mesh, "floor")
    d["lights"] = [{"type": "distant", "direction": [0.3, 0.5, -0.8], "irradiance": [2.0] * 3}]
    d["world"] = {"type": "constant", "radiance": [0.2, 0.25, 0.3]}
    return _resize(d, res)


def stress_roughness(res: int = 64) -> dict:
    """TWO PLANES with strips of roughness 1e-4 (alpha 1e-8): near-delta glossy lobes."""
    d = two_planes(res)
    for m in d["materials"]:
        if m["bsdf"]["type"] == "conductor":
            m["bsdf"]["roughness"] = 1e-4
    return d


def stress_glass64(res: int = 64) -> dict:
    """Eight stacked glass slabs and a glass ball, 64 bounces, no Russian roulette before 64."""
    d = cornell(res)
    d["integrator"].update({"max_depth": 64, "rr_depth": 64})
    d["materials"].append({"name": "glass", "bsdf": {"type": "dielectric", "roughness": 0.0, "ior": 1.5}})
    for k in range(8):
        z = 0.7 + 0.06 * k
        _place(d, _box(f"pane{k}", -0.8, -0.8, z, 0.8, 0.4, z + 0.03), "glass")
    _place(d, icosphere("glassball", (0.3, -0.3, 0.35), 0.3, 3), "glass")
    return d


def stress_normal_slopes(res: int = 64) -> dict:
    """SNAILS with a normal map of slopes up to ~40 (amplitude 40) at strength 4."""
    d = snails(res)
    d["textures"] = [t for t in d["textures"] if t["name"] != "bumps"]
    d["textures"].append(cpt_scenes._bumpy_normal_map(n=256, freq=24, amp=40.0))
    for m in d["materials"]:
        if "normal_map" in m:
            m["normal_map"]["strength"] = 4.0
    return d


def stress_degenerate_uv(res: int = 64) -> dict:
    """Textured, normal-mapped quads whose uvs collapse: all at one point, along a line, and a
    triangle with duplicated uv corners; EWA lookups and tangent frames must stay finite."""
    d = cpt_scenes._base([0.0, -4.0, 1.5], [0.0, 0.0, 0.5], 50.0, "pt", True, 1)
    _preset(d, 6, 4)
    d["textures"] += [
        cpt_scenes._floor_texture("noise"),
        cpt_scenes._bumpy_normal_map(n=128, freq=8, amp=0.5),
    ]
    d["materials"].append(
        {
            "name": "tex",
            "bsdf": {"type": "conductor", "roughness": 0.2, "fresnel": {"schlick": 0.9}},
            "normal_map": {"texture": "bumps", "strength": 1.0},
        }
    )
    d["materials"].append(
        {"name": "floor", "bsdf": {"type": "diffuse", "reflectance": {"texture": "floor_tex"}}}
    )
    for k, uvs in enumerate(
        (
            [0.3, 0.3] * 4,  # one point
            [0, 0, 1, 0, 2, 0, 3, 0],  # a line
            [0, 0, 0, 0, 1, 1, 0, 1],  # duplicated corner
        )
    ):
        x = -1.4 + 1.4 * k
        m = quad(f"card{k}", [(x - 0.6, 0, 0.1), (x + 0.6, 0, 0.1), (x + 0.6, 0, 1.3), (x - 0.6, 0, 1.3)])
        m["uvs"] = uvs
        _place(d, m, "tex")
    floor = quad("floor", [(-5, -5, 0), (5, -5, 0), (5, 5, 0), (-5, 5, 0)])
    floor["uvs"] = [0, 0, 0, 0, 0, 0, 0, 0]
    _place(d, floor, "floor")
    d["lights"] = [{"type": "distant", "direction": [0.2, 0.7, -0.6], "irradiance": [2.5] * 3}]
    d["world"] = {"type": "constant", "radiance": [0.3, 0.3, 0.3]}
    return _resize(d, res)


STRESS: dict[str, Callable[[int], dict]] = {
    "grazing": stress_grazing,
    "scale_1e-3": lambda res=64: cornell(res, scale=1e-3),
    "scale_1e5": lambda res=64: cornell(res, scale=1e5),
    "roughness_1e-4": stress_roughness,
    "glass_64_bounces": stress_glass64,
    "normal_map_slopes": stress_normal_slopes,
    "degenerate_uvs": stress_degenerate_uv,
    "cornell_clean": cornell,
}
"""Numerical stress scenes; ``cornell_clean`` is the clean control (it must report zero)."""
