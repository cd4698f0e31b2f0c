"""Edit-to-first-pixels latency of an interactive session, against a full rebuild, side by side
in one run.

    python bench/interactive.py [--triangles 1000000] [--res 960 540] [--divider 4]
        [--threads 2] [--repeats 5]

The scene: a displaced-looking grid of about `--triangles` triangles (one mesh, per-vertex
normals and uvs) under an image-textured material (a 1024² checker with noise, EWA filtered),
a sun and a sky, seen by a perspective camera; `cpt`. Measured, the median of `--repeats`:
- **camera edit**: `Session.set_view(camera=...)` to the first published image (the one-sample
  preview at 1/divider resolution): what orbiting the viewport costs;
- **resize**: `set_view(resolution=...)` to the first image;
- **rebuild**: what any other edit costs today: building the scene again from its description
  (`Scene.from_dict`) plus `set_scene` to the first image;
- the same first image rendered from scratch (`Scene.from_dict` + a 1-spp render at the preview
  size), for scale.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time

import numpy as np

import covray
from covray import interactive


def scene_desc(triangles: int, res: tuple[int, int]) -> dict:
    n = max(2, int(math.sqrt(triangles / 2)) + 1)  # n x n vertices, 2 (n-1)^2 triangles
    u = np.linspace(0.0, 1.0, n, dtype=np.float32)
    x, y = np.meshgrid(u * 20 - 10, u * 20 - 10)
    z = 0.3 * np.sin(x * 1.7) * np.cos(y * 1.3)
    pos = np.stack([x, y, z], -1).reshape(-1, 3).astype(np.float32)
    dzdx = 0.3 * 1.7 * np.cos(x * 1.7) * np.cos(y * 1.3)
    dzdy = -0.3 * 1.3 * np.sin(x * 1.7) * np.sin(y * 1.3)
    nrm = np.stack([-dzdx, -dzdy, np.ones_like(x)], -1).reshape(-1, 3)
    nrm = (nrm / np.linalg.norm(nrm, axis=1, keepdims=True)).astype(np.float32)
    uu, vv = np.meshgrid(u * 8, u * 8)
    uvs = np.stack([uu, vv], -1).reshape(-1, 2).astype(np.float32)
    i = np.arange(n - 1)
    a = (i[:, None] * n + i[None, :]).ravel()
    idx = np.stack([a, a + 1, a + n + 1, a, a + n + 1, a + n], -1).reshape(-1).astype(np.uint32)
    rng = np.random.default_rng(1)
    t = 1024
    checks = ((np.indices((t, t)).sum(0) // 64) % 2).astype(np.float32)
    tex = np.clip(checks[..., None] * 0.7 + 0.15 + 0.1 * rng.standard_normal((t, t, 1)), 0, 1)
    tex = np.repeat(tex, 3, axis=-1).astype(np.float32)
    image = {"width": t, "height": t, "channels": 3, "data": tex}
    bsdf = {"type": "principled", "base_color": {"texture": "tex"}, "roughness": 0.4}
    return {
        "camera": {
            "placement": {"look_at": {"origin": [0, -14, 6], "target": [0, 0, 0], "up": [0, 0, 1]}},
            "fov_deg": 50,
        },
        "film": {"width": res[0], "height": res[1]},
        "integrator": {"type": "cpt", "max_depth": 6},
        "sampler": {"spp": 16},
        "textures": [{"type": "image", "name": "tex", "source": {"inline": image}, "filter": "ewa"}],
        "materials": [{"name": "ground", "bsdf": bsdf}],
        "meshes": [{"name": "grid", "positions": pos, "normals": nrm, "uvs": uvs, "indices": idx}],
        "instances": [{"mesh": "grid", "materials": ["ground"]}],
        "lights": [{"type": "distant", "direction": [-0.4, 0.3, -1.0], "irradiance": [3, 3, 3]}],
        "world": {"type": "constant", "radiance": [0.3, 0.35, 0.45]},
    }


def orbit(k: int) -> dict:
    a = 0.15 * (k + 1)
    origin = [14 * math.sin(a), -14 * math.cos(a), 6]
    return {"placement": {"look_at": {"origin": origin, "target": [0, 0, 0], "up": [0, 0, 1]}}, "fov_deg": 50}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--triangles", type=int, default=1_000_000)
    ap.add_argument("--res", type=int, nargs=2, default=[960, 540])
    ap.add_argument("--divider", type=int, default=4)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    desc = scene_desc(a.triangles, tuple(a.res))
    t0 = time.perf_counter()
    scene = covray.Scene.from_dict(desc)
    build = time.perf_counter() - t0
    lat: dict[str, list[float]] = {"camera": [], "resize": [], "rebuild": [], "scratch": []}
    with interactive.Session(scene, samples=4, threads=a.threads, divider=a.divider) as s:
        s.wait_image(min_samples=4, timeout=600)
        for k in range(a.repeats):
            v = s.image.version
            s.set_view(camera=orbit(k))
            lat["camera"].append(s.wait_image(after=v, full=False, timeout=600).latency)
            s.wait_image(min_samples=4, timeout=600)
            v = s.image.version
            w, h = a.res[0] - 8 * (k + 1), a.res[1] - 4 * (k + 1)
            s.set_view(resolution=(w, h))
            lat["resize"].append(s.wait_image(after=v, full=False, timeout=600).latency)
            s.wait_image(min_samples=4, timeout=600)
            v = s.image.version
            t1 = time.perf_counter()
            new = covray.Scene.from_dict(desc)
            s.set_scene(new.with_view(camera=orbit(k)))
            s.wait_image(after=v, full=False, timeout=600)
            lat["rebuild"].append(time.perf_counter() - t1)
            s.wait_image(min_samples=4, timeout=600)
    for _ in range(a.repeats):
        t1 = time.perf_counter()
        sc = covray.Scene.from_dict(desc).with_view(resolution=(a.res[0] // a.divider, a.res[1] // a.divider))
        covray.render(sc, spp=1, threads=a.threads)
        lat["scratch"].append(time.perf_counter() - t1)
    med = {k: statistics.median(v) for k, v in lat.items()}
    out = {
        "command": " ".join(["python", "bench/interactive.py", *sys.argv[1:]]),
        "triangles": int(scene.stats["placed_triangles"]),
        "build_seconds": build,
        "median_seconds": med,
        "camera_vs_rebuild": med["rebuild"] / med["camera"],
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
