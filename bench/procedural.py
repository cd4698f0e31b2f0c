"""Procedural prefiltering at a distance, and what the pattern graph costs per sample.

    python bench/procedural.py [--res 160 96] [--ref-spp 2048] [--threads 2] [--out bench/out/procedural]

1. **Equal time.** A glossy plane seen at a grazing angle, its base colour a Color Ramp of fBm
   noise on world positions (many noise cycles per pixel towards the horizon) and its normal a
   Bump of finer fBm, with the sun in its mirror direction; a mirror panel standing on it shows
   the bumped plane again in reflection. `cpt` with the graph prefiltered against `pt` with the
   graph evaluated at each sample's point (filtering off: what Cycles does), both against the
   same scene point-evaluated at `--ref-spp` (an independent, brute-force pixel integral).
   MSE at 1, 2 and 4 spp, and the point-evaluated MSE at the prefiltered render's time (log-log
   interpolation over a 1-64 spp sweep, the 1/t law beyond).
2. **Graph cost.** The same plane with only an image texture for its colour, read through a
   material slot and through the graph (a `texture` node behind a uv Mapping): seconds per
   sample of the two, the minimum over interleaved rounds.

Prints a table and writes `report.json` under `--out`. Targets (issue 19): at least 4x lower MSE
at 1-4 spp; the graph path at most 1.1x the slot path.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from cpt import mse_at_time  # noqa: E402

import covray  # noqa: E402

RAMP = [[0.40, 0.05, 0.06, 0.08, 1.0], [0.60, 0.85, 0.62, 0.35, 1.0]]


def _plane(name: str, z: float, half: float, uv_repeat: float) -> dict:
    h = half
    return {
        "name": name,
        "positions": [-h, -h, z, h, -h, z, h, h, z, -h, h, z],
        "indices": [0, 1, 2, 0, 2, 3],
        "uvs": [0, 0, uv_repeat, 0, uv_repeat, uv_repeat, 0, uv_repeat],
    }


def _panel() -> dict:
    # A mirror 6 wide and 2.5 tall at y = 14, facing the camera, tilted back 20 degrees.
    y0, t = 14.0, np.radians(20.0)
    pts = [
        [-3, y0, 0.0],
        [3, y0, 0.0],
        [3, y0 + 2.5 * np.sin(t), 2.5 * np.cos(t)],
        [-3, y0 + 2.5 * np.sin(t), 2.5 * np.cos(t)],
    ]
    return {"name": "panel", "positions": [c for p in pts for c in p], "indices": [0, 1, 2, 0, 2, 3]}


def scene(kind: str, integrator: str, filt: bool, spp: int, res: tuple[int, int]) -> dict:
    """``kind``: ``procedural`` (noise colour and bump) or ``image`` / ``image_graph`` (an
    image colour through a slot / through the graph)."""
    floor = {
        "name": "floor",
        "bsdf": {"type": "principled", "base_color": 0.5, "roughness": 0.3, "metallic": 0.0},
    }
    textures = []
    if kind == "procedural":
        floor["nodes"] = [
            {"id": "tc", "type": "texture_coordinate"},
            {
                "id": "n",
                "type": "noise",
                "inputs": {"vector": {"node": "tc", "output": "position"}, "scale": 2.0, "detail": 4.0},
            },
            {"id": "ramp", "type": "color_ramp", "inputs": {"fac": {"node": "n"}}, "params": {"stops": RAMP}},
            {
                "id": "fine",
                "type": "noise",
                "inputs": {"vector": {"node": "tc", "output": "position"}, "scale": 9.0, "detail": 3.0},
            },
            {"id": "bump", "type": "bump", "inputs": {"height": {"node": "fine"}, "distance": 0.02}},
        ]
        floor["bsdf"]["base_color"] = {"node": "ramp", "output": "color"}
        floor["normal"] = {"node": "bump"}
    else:
        rng = np.random.default_rng(5)
        data = rng.uniform(0.05, 0.9, (128, 128)).astype(np.float32)
        textures.append(
            {
                "type": "image",
                "name": "img",
                "color_space": "linear",
                "filter": "ewa",
                "source": {
                    "inline": {"width": 128, "height": 128, "channels": 1, "data": data.ravel().tolist()}
                },
                **({"uv_scale": [4.0, 4.0]} if kind == "image" else {}),
            }
        )
        if kind == "image":
            floor["bsdf"]["base_color"] = {"texture": "img"}
        else:
            floor["nodes"] = [
                {"id": "tc", "type": "texture_coordinate"},
                {
                    "id": "map",
                    "type": "mapping",
                    "inputs": {"vector": {"node": "tc", "output": "uv"}, "scale": 4.0},
                },
                {
                    "id": "t",
                    "type": "texture",
                    "inputs": {"vector": {"node": "map"}},
                    "params": {"texture": "img"},
                },
            ]
            floor["bsdf"]["base_color"] = {"node": "t", "output": "color"}
    mirror = {"name": "mirror", "bsdf": {"type": "conductor", "roughness": 0.0, "fresnel": {"schlick": 0.95}}}
    return {
        "camera": {
            "placement": {"look_at": {"origin": [0, -6, 1.2], "target": [0, 14, 0.6], "up": [0, 0, 1]}},
            "fov_deg": 40.0,
            "fov_axis": "x",
        },
        "film": {"width": res[0], "height": res[1], "filter": {"type": "box", "radius": 0.5}},
        "integrator": {"type": integrator, "max_depth": 4, "filter_textures": filt},
        "sampler": {"type": "sobol", "spp": spp, "seed": 0},
        "textures": textures,
        "materials": [floor, mirror],
        "meshes": [_plane("plane", 0.0, 40.0, 1.0), _panel()],
        "instances": [{"mesh": "plane", "materials": ["floor"]}, {"mesh": "panel", "materials": ["mirror"]}],
        "lights": [{"type": "distant", "direction": [0.0, -1.0, -0.35], "irradiance": [3.0, 3.0, 3.0]}],
        "world": {"type": "constant", "radiance": [0.15, 0.18, 0.25]},
    }


def render(desc: dict, spp: int, threads: int, seed: int) -> tuple[np.ndarray, float]:
    desc = json.loads(json.dumps(desc))
    desc["sampler"]["seed"] = seed
    res = covray.render(covray.Scene.from_dict(desc), spp=spp, threads=threads)
    return np.asarray(res.layers["beauty"][..., :3], dtype=np.float64), float(res.stats["seconds"])


def sweep(integrator: str, filt: bool, spps: list[int], ref: np.ndarray, a: argparse.Namespace) -> list[dict]:
    out = []
    for spp in spps:
        errs, secs = [], []
        for seed in range(4 if spp <= 4 else 2):
            img, t = render(scene("procedural", integrator, filt, spp, a.res), spp, a.threads, seed)
            errs.append(float(np.mean((img - ref) ** 2)))
            secs.append(t)
        out.append({"spp": spp, "seconds": min(secs), "mse": float(np.mean(errs))})
    return out


def graph_cost(a: argparse.Namespace, rounds: int = 5, spp: int = 16) -> dict:
    best = {"image": np.inf, "image_graph": np.inf}
    for _ in range(rounds):
        for kind in best:
            _, t = render(scene(kind, "cpt", True, spp, a.res), spp, a.threads, 1)
            best[kind] = min(best[kind], t)
    return {
        "slot_seconds": best["image"],
        "graph_seconds": best["image_graph"],
        "ratio": best["image_graph"] / best["image"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--res", type=int, nargs=2, default=[160, 96])
    ap.add_argument("--ref-spp", type=int, default=2048)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", default=os.path.join("bench", "out", "procedural"))
    a = ap.parse_args()
    a.res = tuple(a.res)
    os.makedirs(a.out, exist_ok=True)
    t0 = time.perf_counter()
    ref, _ = render(scene("procedural", "pt", False, a.ref_spp, a.res), a.ref_spp, a.threads, 99)
    filtered = sweep("cpt", True, [1, 2, 4], ref, a)
    point = sweep("pt", False, [1, 2, 4, 8, 16, 32, 64], ref, a)
    rows = []
    for f in filtered:
        p = next(x for x in point if x["spp"] == f["spp"])
        eq_time = mse_at_time(point, f["seconds"])
        rows.append(
            {
                **f,
                "point_mse": p["mse"],
                "point_mse_equal_time": eq_time,
                "ratio": p["mse"] / f["mse"],
                "ratio_equal_time": eq_time / f["mse"],
            }
        )
    cost = graph_cost(a)
    report = {
        "res": a.res,
        "ref_spp": a.ref_spp,
        "threads": a.threads,
        "rows": rows,
        "point_sweep": point,
        "graph_cost": cost,
    }
    with open(os.path.join(a.out, "report.json"), "w") as f:
        json.dump(report, f, indent=1)
    print(f"procedural plane {a.res[0]}x{a.res[1]}, reference pt point-evaluated at {a.ref_spp} spp")
    print(
        "| spp | MSE cpt prefiltered | MSE pt point, equal spp | ratio | MSE pt point, equal time | ratio |"
    )
    print("|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        cells = [f"{r['mse']:.4g}", f"{r['point_mse']:.4g}", f"{r['ratio']:.1f}"]
        cells += [f"{r['point_mse_equal_time']:.4g}", f"{r['ratio_equal_time']:.1f}"]
        print(f"| {r['spp']} | " + " | ".join(cells) + " |")
    print(
        f"graph cost (image through a texture node / through a slot, cpt 16 spp): {cost['ratio']:.3f}x "
        f"({cost['graph_seconds']:.3f} s / {cost['slot_seconds']:.3f} s)"
    )
    print(f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
