"""Procedural scenes recreating the paper's CPT experiments (Belcour et al. 2017, Figs. 6, 10).

- ``two_planes``: a checkerboard wall reflected in a floor made of three glossy strips, from
  very glossy to mid-rough, seen at a grazing angle (the paper's TWO PLANES, Fig. 6).
- ``texture``: a high-frequency textured floor seen directly and through rough metal spheres
  (the paper's TEXTURE).
- ``smooth``: the TWO PLANES layout with a texture band-limited far below the pixel rate, for
  the no-over-blur check (filtered and unfiltered renders must converge to the same image).

Each builder returns a SceneDesc dict for ``covray.Scene.from_dict``; ``integrator`` and
``filter`` select the integrator and whether lookups use the footprint.
"""

from __future__ import annotations

import math

import numpy as np

from make_scenes import icosphere, quad

RES = 256


def _base(origin, target, fov, integrator: str, filter_textures: bool, spp: int) -> dict:
    return {
        "camera": {
            "placement": {"look_at": {"origin": origin, "target": target, "up": [0, 0, 1]}},
            "fov_deg": fov,
            "fov_axis": "x",
        },
        "film": {"width": RES, "height": RES, "filter": {"type": "box", "radius": 0.5}},
        "integrator": {"type": integrator, "max_depth": 6, "rr_depth": 4, "filter_textures": filter_textures},
        "sampler": {"type": "sobol", "spp": spp, "seed": 0},
        "textures": [],
        "materials": [],
        "meshes": [],
        "instances": [],
    }


def _light(d: dict, center, half: float, radiance: float) -> None:
    lx, ly, lz = center
    h = half
    d["materials"].append({"name": "light", "bsdf": {"type": "diffuse", "reflectance": 0.0}, "emission": [radiance] * 3})
    d["meshes"].append(quad("light", [(lx - h, ly - h, lz), (lx - h, ly + h, lz), (lx + h, ly + h, lz), (lx + h, ly - h, lz)]))
    d["instances"].append({"mesh": "light", "materials": ["light"]})


def _floor_texture(kind: str) -> dict:
    if kind == "checker":
        return {"type": "checker", "name": "floor_tex", "color0": [0.85, 0.85, 0.85], "color1": [0.03, 0.03, 0.03], "checks": [40, 40]}
    if kind == "smooth":
        # A sinusoid of 3 periods over the floor: at most ~0.05 cycles per pixel.
        n = 256
        x = np.arange(n) / n
        img = 0.45 + 0.35 * np.sin(2 * math.pi * 3 * x)[None, :] * np.cos(2 * math.pi * 3 * x)[:, None]
        data = np.repeat(img[..., None], 3, axis=2).astype(np.float32)
    else:  # "noise": one random grey level per texel, 512 texels over the floor
        rng = np.random.default_rng(3)
        n = 512
        data = rng.uniform(0.02, 0.9, size=(n, n, 1)).repeat(3, axis=2).astype(np.float32)
    return {
        "type": "image",
        "name": "floor_tex",
        "source": {"inline": {"width": n, "height": n, "channels": 3, "data": data.ravel().tolist()}},
        "color_space": "linear",
        "filter": "ewa",
        "wrap": "repeat",
    }


def two_planes(integrator: str = "cpt", filter_textures: bool = True, spp: int = 1, texture: str = "checker") -> dict:
    d = _base([0.0, -6.0, 2.0], [0.0, 1.0, 0.4], 40.0, integrator, filter_textures, spp)
    d["textures"].append(_floor_texture(texture))
    # The textured plane is the back wall; the glossy plane, seen at a grazing angle, is the
    # floor, in three strips from very glossy to mid-rough (the paper's Fig. 6 layout).
    d["materials"].append({"name": "wall", "bsdf": {"type": "diffuse", "reflectance": {"texture": "floor_tex"}}})
    d["meshes"].append(quad("wall", [(-4, 2, 0), (4, 2, 0), (4, 2, 6), (-4, 2, 6)]))
    d["instances"].append({"mesh": "wall", "materials": ["wall"]})
    for k, r in enumerate((0.03, 0.08, 0.15)):
        x0, x1 = -4.0 + 8.0 * k / 3, -4.0 + 8.0 * (k + 1) / 3
        name = f"strip{k}"
        d["materials"].append({"name": name, "bsdf": {"type": "conductor", "roughness": r, "fresnel": {"schlick": 0.9}}})
        d["meshes"].append(quad(name, [(x0, -7, 0), (x1, -7, 0), (x1, 2, 0), (x0, 2, 0)]))
        d["instances"].append({"mesh": name, "materials": [name]})
    _light(d, (1.0, -0.5, 6.5), 1.0, 50.0)
    return d


def texture(integrator: str = "cpt", filter_textures: bool = True, spp: int = 1) -> dict:
    d = _base([0.0, -4.0, 1.4], [0.0, 0.5, 0.5], 45.0, integrator, filter_textures, spp)
    d["textures"].append(_floor_texture("noise"))
    d["materials"].append({"name": "floor", "bsdf": {"type": "diffuse", "reflectance": {"texture": "floor_tex"}}})
    d["meshes"].append(quad("floor", [(-6, -6, 0), (6, -6, 0), (6, 6, 0), (-6, 6, 0)]))
    d["instances"].append({"mesh": "floor", "materials": ["floor"]})
    for k, (x, r) in enumerate(((-1.1, 0.15), (0.0, 0.25), (1.1, 0.35))):
        name = f"ball{k}"
        d["materials"].append({"name": name, "bsdf": {"type": "conductor", "roughness": r, "fresnel": {"schlick": 0.9}}})
        d["meshes"].append(icosphere(name, (x, 0.6, 0.5), 0.5, 5))
        d["instances"].append({"mesh": name, "materials": [name]})
    _light(d, (0.0, -1.0, 5.0), 1.0, 30.0)
    d["world"] = {"type": "constant", "radiance": [0.05, 0.05, 0.05]}
    return d


def smooth(integrator: str = "cpt", filter_textures: bool = True, spp: int = 1) -> dict:
    return two_planes(integrator, filter_textures, spp, texture="smooth")


SCENES = {"two_planes": two_planes, "texture": texture, "smooth": smooth}
