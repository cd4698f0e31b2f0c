"""Procedural scenes recreating the paper's CPT experiments (Belcour et al. 2017, Figs. 6, 10).

- ``two_planes``: a checkerboard wall reflected in a floor made of three glossy strips, from
  very glossy to mid-rough, seen at a grazing angle (the paper's TWO PLANES, Fig. 6).
- ``texture``: rough metal spheres in a room whose faces show a noise texture, seen directly
  and in the spheres' reflections (the paper's TEXTURE).
- ``snails``: normal-mapped glossy shells (random bumps far below the pixel size) under a sun
  and an environment map (the paper's SNAILS, Fig. 14).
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


def _floor_texture(kind: str) -> dict:
    if kind == "checker":
        return {
            "type": "checker",
            "name": "floor_tex",
            "color0": [0.85, 0.85, 0.85],
            "color1": [0.03, 0.03, 0.03],
            # 0.25-unit squares on the 16 x 8 wall: about 11 pixels each where the camera sees
            # the wall, so direct views are resolved and only the glossy reflections alias.
            "checks": [64, 32],
        }
    if kind == "smooth":
        # A sinusoid of 3 periods over the floor: at most ~0.05 cycles per pixel.
        n = 256
        x = np.arange(n) / n
        img = 0.45 + 0.35 * np.sin(2 * math.pi * 3 * x)[None, :] * np.cos(2 * math.pi * 3 * x)[:, None]
        data = np.repeat(img[..., None], 3, axis=2).astype(np.float32)
    else:  # "noise": one random grey level per texel, 128 texels over the floor (about
        # 7 pixels each where the camera sees the floor: resolved directly, aliased in the
        # rough reflections)
        rng = np.random.default_rng(3)
        n = 128
        data = rng.uniform(0.02, 0.9, size=(n, n, 1)).repeat(3, axis=2).astype(np.float32)
    return {
        "type": "image",
        "name": "floor_tex",
        "source": {"inline": {"width": n, "height": n, "channels": 3, "data": data.ravel().tolist()}},
        "color_space": "linear",
        "filter": "ewa",
        "wrap": "repeat",
    }


def two_planes(
    integrator: str = "cpt", filter_textures: bool = True, spp: int = 1, texture: str = "checker"
) -> dict:
    d = _base([0.0, -6.0, 2.0], [0.0, 1.0, -1.0], 40.0, integrator, filter_textures, spp)
    d["textures"].append(_floor_texture(texture))
    # The textured plane is the back wall; the glossy plane, seen at a grazing angle, is the
    # floor, in three strips from very glossy to mid-rough (the paper's Fig. 6 layout).
    d["materials"].append(_self_lit("wall"))
    d["meshes"].append(quad("wall", [(-8, 2, 0), (8, 2, 0), (8, 2, 8), (-8, 2, 8)]))
    d["instances"].append({"mesh": "wall", "materials": ["wall"]})
    # Artist roughness (GGX alpha = roughness²): alpha 0.04, 0.12, 0.25.
    for k, r in enumerate((0.2, 0.35, 0.5)):
        x0, x1 = -4.0 + 8.0 * k / 3, -4.0 + 8.0 * (k + 1) / 3
        name = f"strip{k}"
        d["materials"].append(
            {"name": name, "bsdf": {"type": "conductor", "roughness": r, "fresnel": {"schlick": 0.9}}}
        )
        d["meshes"].append(quad(name, [(x0, -7, 0), (x1, -7, 0), (x1, 2, 0), (x0, 2, 0)]))
        d["instances"].append({"mesh": name, "materials": [name]})
    _self_lit_only(d)
    return d


def _self_lit(name: str) -> dict:
    """The textured plane emits its texture (black otherwise): what a pixel sees through a
    glossy bounce is then exactly the texture under the lobe, with no lighting noise, the
    quantity prefiltering acts on (the paper's TWO PLANES and TEXTURE figures isolate it the
    same way, with directly visible and reflected textures)."""
    return {
        "name": name,
        "bsdf": {"type": "diffuse", "reflectance": 0.0},
        "emission": {"texture": "floor_tex"},
        "emission_two_sided": True,
    }


def _self_lit_only(d: dict) -> None:
    """No other light; paths of one bounce onto the self-lit texture (max depth 2)."""
    d["world"] = {"type": "none"}
    d["integrator"]["max_depth"] = 2


def texture(integrator: str = "cpt", filter_textures: bool = True, spp: int = 1) -> dict:
    d = _base([0.0, -2.2, 0.9], [0.0, 0.6, 0.5], 62.0, integrator, filter_textures, spp)
    d["textures"].append(_floor_texture("noise"))
    d["materials"].append(_self_lit("floor"))
    # A closed room whose six faces emit the texture: whatever direction a sphere reflects,
    # it sees texture (no black sky whose visibility edge no texture filter can smooth).
    lo, hi, top = -6.0, 6.0, 6.0
    faces = {
        "floor": [(lo, lo, 0), (hi, lo, 0), (hi, hi, 0), (lo, hi, 0)],
        "ceiling": [(lo, lo, top), (hi, lo, top), (hi, hi, top), (lo, hi, top)],
        "back": [(lo, hi, 0), (hi, hi, 0), (hi, hi, top), (lo, hi, top)],
        "front": [(lo, lo, 0), (hi, lo, 0), (hi, lo, top), (lo, lo, top)],
        "left": [(lo, lo, 0), (lo, hi, 0), (lo, hi, top), (lo, lo, top)],
        "right": [(hi, lo, 0), (hi, hi, 0), (hi, hi, top), (hi, lo, top)],
    }
    for name, corners in faces.items():
        d["meshes"].append(quad(name, corners))
        d["instances"].append({"mesh": name, "materials": ["floor"]})
    # Artist roughness (alpha = roughness²): alpha 0.09, 0.16, 0.25.
    for k, (x, r) in enumerate(((-1.25, 0.3), (0.0, 0.4), (1.25, 0.5))):
        name = f"ball{k}"
        d["materials"].append(
            {"name": name, "bsdf": {"type": "conductor", "roughness": r, "fresnel": {"schlick": 0.9}}}
        )
        d["meshes"].append(icosphere(name, (x, 0.6, 0.5), 0.5, 5))
        d["instances"].append({"mesh": name, "materials": [name]})
    _self_lit_only(d)
    return d


def smooth(integrator: str = "cpt", filter_textures: bool = True, spp: int = 1) -> dict:
    return two_planes(integrator, filter_textures, spp, texture="smooth")


def uv_sphere(
    name: str, center, radius: float, n_theta: int = 96, n_phi: int = 192, uv_repeat: float = 1.0
) -> dict:
    """A UV sphere with normals and uvs (u around, v from the south pole up)."""
    pos, nrm, uvs, idx = [], [], [], []
    for i in range(n_theta + 1):
        th = math.pi * i / n_theta
        for j in range(n_phi + 1):
            ph = 2 * math.pi * j / n_phi
            n = (math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), -math.cos(th))
            pos += [center[k] + radius * n[k] for k in range(3)]
            nrm += list(n)
            uvs += [uv_repeat * j / n_phi, uv_repeat * 0.5 * i / n_theta]
    w = n_phi + 1
    for i in range(n_theta):
        for j in range(n_phi):
            a, b, c, e = i * w + j, i * w + j + 1, (i + 1) * w + j + 1, (i + 1) * w + j
            if i > 0:  # (a, b) collapse at the south pole
                idx += [a, b, c]
            if i < n_theta - 1:  # (c, e) collapse at the north pole
                idx += [a, c, e]
    return {"name": name, "positions": pos, "normals": nrm, "uvs": uvs, "indices": idx}


def _normal_map_from_slopes(du: np.ndarray, dv: np.ndarray) -> dict:
    """The texture `bumps`: a tangent-space normal map (OpenGL convention, raw data) of the
    height field whose slopes dh/du, dh/dv are `du`, `dv` (n by n)."""
    n = du.shape[0]
    nrm = np.stack([-du, -dv, np.ones_like(du)], axis=-1)
    nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
    data = (0.5 * (nrm + 1.0)).astype(np.float32)
    return {
        "type": "image",
        "name": "bumps",
        "source": {"inline": {"width": n, "height": n, "channels": 3, "data": data.ravel().tolist()}},
        "color_space": "raw",
        "filter": "ewa",
        "wrap": "repeat",
    }


def _bumpy_normal_map(n: int = 512, freq: int = 24, amp: float = 0.35) -> dict:
    """A tangent-space normal map of dense bumps (OpenGL convention), raw data."""
    x = (np.arange(n) + 0.5) / n
    u, v = np.meshgrid(x, x)
    k = 2 * math.pi * freq
    # h = amp/k (sin(k u) sin(k v)); slopes dh/du, dh/dv.
    du = amp * np.cos(k * u) * np.sin(k * v)
    dv = amp * np.sin(k * u) * np.cos(k * v)
    return _normal_map_from_slopes(du, dv)


def _random_normal_map(n: int = 512, cells: int = 128, rms_slope: float = 0.25) -> dict:
    """A tangent-space normal map (OpenGL convention, raw data) of random bumps: a periodic
    height field of band-limited Gaussian noise, about `cells` bumps across the tile, scaled
    to an RMS slope of `rms_slope` per axis. Its slopes are close to the Gaussian that the
    widened lobe of normal-map filtering assumes; the periodic sin·sin bumps of
    `_bumpy_normal_map` have bounded slopes and a square aggregate NDF that no single widened
    lobe represents (bench/RESULTS.md shows the highlight that bias makes)."""
    rng = np.random.default_rng(5)
    f = np.fft.fftfreq(n) * n
    fx, fy = np.meshgrid(f, f)
    k = np.hypot(fx, fy)
    spec = np.fft.fft2(rng.standard_normal((n, n))) * np.exp(-0.5 * (k / (0.5 * cells)) ** 2)
    h = np.real(np.fft.ifft2(spec))
    # Slopes in uv units of one tile: central differences, periodic.
    du = (np.roll(h, -1, axis=1) - np.roll(h, 1, axis=1)) * (n / 2)
    dv = (np.roll(h, -1, axis=0) - np.roll(h, 1, axis=0)) * (n / 2)
    scale = rms_slope / np.sqrt(0.5 * (du.var() + dv.var()))
    du, dv = du * scale, dv * scale
    return _normal_map_from_slopes(du, dv)


def _sky(n: int = 128) -> dict:
    """A lat-long environment with a bright band and a few soft lobes (smooth, so its own
    sampling noise stays small next to the normal map's)."""
    h, w = n, 2 * n
    th = (np.arange(h) + 0.5) / h * math.pi
    ph = (np.arange(w) + 0.5) / w * 2 * math.pi
    T, P = np.meshgrid(th, ph, indexing="ij")
    sky = 0.4 + 1.2 * np.exp(-((T - 0.9) ** 2) / 0.05) * (0.6 + 0.4 * np.cos(P))
    sky += 3.0 * np.exp(-((T - 0.6) ** 2 + (P - 2.0) ** 2) / 0.02)
    rgb = np.stack([sky * 1.0, sky * 0.95, sky * 0.85], axis=-1).astype(np.float32)
    return {
        "type": "image",
        "name": "sky",
        "source": {"inline": {"width": w, "height": h, "channels": 3, "data": rgb.ravel().tolist()}},
        "color_space": "linear",
        "filter": "bilinear",
        "wrap": "repeat",
    }


def snails(integrator: str = "cpt", filter_textures: bool = True, spp: int = 1) -> dict:
    """SNAILS-like: normal-mapped glossy shells under a sun and an environment map (paper
    Fig. 14). The bumps are far below the pixel size (about a tenth of a pixel), so a pixel
    sees their aggregate glint. Where the camera sees a shell directly, `pt` with ray
    differentials filters the normal map over the same footprint as `cpt` (the first-hit
    footprints agree by construction); only the shells' reflections in each other differ."""
    d = _base([0.0, -4.2, 1.2], [0.0, 0.0, 0.7], 35.0, integrator, filter_textures, spp)
    d["textures"] += [_random_normal_map(), _sky()]
    # Artist roughness (alpha = roughness²): alpha 0.04 and 0.09.
    for k, (x, r) in enumerate(((-0.75, 0.2), (0.75, 0.3))):
        name = f"shell{k}"
        d["materials"].append(
            {
                "name": name,
                "bsdf": {"type": "conductor", "roughness": r, "fresnel": {"schlick": [0.95, 0.75, 0.45]}},
                "normal_map": {"texture": "bumps", "strength": 1.0},
            }
        )
        # 32 uv repeats of a 128-bump tile around a 4.1-unit circumference.
        d["meshes"].append(uv_sphere(name, (x, 0.0, 0.7), 0.65, uv_repeat=32.0))
        d["instances"].append({"mesh": name, "materials": [name]})
    d["materials"].append({"name": "ground", "bsdf": {"type": "diffuse", "reflectance": 0.3}})
    d["meshes"].append(quad("ground", [(-8, -8, 0), (8, -8, 0), (8, 8, 0), (-8, 8, 0)]))
    d["instances"].append({"mesh": "ground", "materials": ["ground"]})
    d["world"] = {"type": "environment", "texture": "sky", "strength": 0.25}
    d["lights"] = [{"type": "distant", "direction": [0.4, 0.6, -0.7], "irradiance": [3.0] * 3}]
    return d


SCENES = {"two_planes": two_planes, "texture": texture, "smooth": smooth, "snails": snails}
