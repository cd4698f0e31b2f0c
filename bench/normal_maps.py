"""Slowdown of `pt` with textures and a filtered normal map against the same scene untextured.

Writes three scenes into ``bench/out/normal_maps/`` (a rough-metal and diffuse floor under a
constant sky and a sun, seen at a grazing angle):

- ``plain``: constant material parameters;
- ``textured``: an EWA-filtered 1024x1024 colour texture on the diffuse base colour;
- ``normal_mapped``: the same plus an EWA-filtered 1024x1024 LEAN normal map on both materials.

Each is rendered by ``covray-cli render`` (build it first: ``cargo build --release -p
covray-cli``) and the sampling time that covray-cli reports is compared. Usage::

    python bench/normal_maps.py [--covray-bin target/release/covray-cli] [--spp 64] [--res 256]
"""

from __future__ import annotations

import argparse
import json
import math
import random
import re
import subprocess
import sys
from pathlib import Path

STATS_RE = re.compile(r"covray: (\d+) samples in ([0-9.]+)s on (\d+) threads: ([0-9.]+) Msamples/s")
SIZE = 1024


def bumps(size: int, seed: int) -> list[float]:
    """Raw normal-map texels (n + 1) / 2 of a periodic sum of sinusoids, row 0 at the top."""
    rng = random.Random(seed)
    waves = [(rng.randint(1, 24), rng.randint(-24, 24), rng.random() * math.tau, 0.004) for _ in range(6)]
    out: list[float] = []
    for row in range(size):
        v = 1.0 - (row + 0.5) / size
        for col in range(size):
            u = (col + 0.5) / size
            hx = hy = 0.0
            for fx, fy, ph, a in waves:
                c = math.cos(math.tau * (fx * u + fy * v) + ph) * a * math.tau
                hx += c * fx
                hy += c * fy
            n = (-hx, -hy, 1.0)
            inv = 1.0 / math.sqrt(n[0] ** 2 + n[1] ** 2 + 1.0)
            out += [0.5 * (n[0] * inv + 1.0), 0.5 * (n[1] * inv + 1.0), 0.5 * (inv + 1.0)]
    return out


def colours(size: int, seed: int) -> list[float]:
    """A colour texture of random tiles, 16 per side."""
    rng = random.Random(seed)
    tiles = [[rng.random() * 0.8 + 0.1 for _ in range(3)] for _ in range(256)]
    out: list[float] = []
    for row in range(size):
        for col in range(size):
            out += tiles[(row * 16 // size) * 16 + col * 16 // size]
    return out


def scene(kind: str, res: int, spp: int) -> dict:
    """The scene description of one variant."""
    image = {"filter": "ewa", "wrap": "repeat", "uv_scale": [4.0, 4.0]}
    textures = []
    base: object = [0.5, 0.45, 0.4]
    if kind != "plain":
        source = {"inline": {"width": SIZE, "height": SIZE, "channels": 3, "data": colours(SIZE, 1)}}
        textures.append({"type": "image", "name": "albedo", "source": source, **image})
        base = {"texture": "albedo"}
    metal = {
        "name": "metal",
        "bsdf": {"type": "conductor", "roughness": 0.3, "fresnel": {"schlick": [0.9, 0.8, 0.6]}},
    }
    paint = {"name": "paint", "bsdf": {"type": "diffuse", "reflectance": base}}
    if kind == "normal_mapped":
        source = {"inline": {"width": SIZE, "height": SIZE, "channels": 3, "data": bumps(SIZE, 2)}}
        textures.append({"type": "image", "name": "bumps", "source": source, "color_space": "raw", **image})
        for m in (metal, paint):
            m["normal_map"] = {"texture": "bumps"}
    quad = {"positions": [-4, -4, 0, 4, -4, 0, 4, 4, 0, -4, 4, 0], "indices": [0, 1, 2, 0, 2, 3]}
    quad["uvs"] = [0, 0, 1, 0, 1, 1, 0, 1]
    meshes = [
        {"name": "left", **quad},
        {"name": "right", **quad},
    ]
    return {
        "camera": {
            "fov_deg": 40,
            "placement": {"look_at": {"origin": [0, -7, 1.2], "target": [0, 0, 0], "up": [0, 0, 1]}},
        },
        "film": {"width": res, "height": res},
        "sampler": {"spp": spp},
        "textures": textures,
        "materials": [metal, paint],
        "meshes": meshes,
        "instances": [
            {
                "mesh": "left",
                "materials": ["metal"],
                "world_from_object": [0.5, 0, 0, -2, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1],
            },
            {
                "mesh": "right",
                "materials": ["paint"],
                "world_from_object": [0.5, 0, 0, 2, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1],
            },
        ],
        "lights": [{"type": "distant", "direction": [0.3, 0.5, -0.8], "irradiance": [3, 3, 3]}],
        "world": {"type": "constant", "radiance": [0.3, 0.35, 0.4]},
    }


def render(binary: Path, path: Path, threads: int) -> float:
    """Renders one scene; returns the sampling seconds covray-cli reports."""
    out = path.with_suffix(".exr")
    cmd = [str(binary), "render", str(path), "-o", str(out), "--threads", str(threads)]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    m = STATS_RE.search(proc.stderr)
    if proc.returncode not in (0, 2) or m is None:
        sys.exit(f"covray-cli failed on {path}:\n{proc.stderr}")
    return float(m.group(2))


def main() -> None:
    """Writes the scenes, renders each `--repeat` times and prints the best times."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--covray-bin", type=Path, default=Path("target/release/covray-cli"))
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--res", type=int, default=256)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    outdir = Path(__file__).parent / "out" / "normal_maps"
    outdir.mkdir(parents=True, exist_ok=True)
    best: dict[str, float] = {}
    for kind in ("plain", "textured", "normal_mapped"):
        path = outdir / f"{kind}.json"
        path.write_text(json.dumps(scene(kind, a.res, a.spp)))
        best[kind] = min(render(a.covray_bin, path, a.threads) for _ in range(a.repeat))
    for kind, t in best.items():
        print(f"{kind:14} {t:7.3f} s  x{t / best['plain']:.2f} of plain")


if __name__ == "__main__":
    main()
