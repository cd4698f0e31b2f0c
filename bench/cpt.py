"""CPT against PT with ray differentials on the paper's scenes: covariance overhead, error at
equal time, and the no-over-blur check (issue: CPT benchmarks).

    python bench/cpt.py [--ref-spp 1024] [--threads 2] [--scenes two_planes,texture,smooth]

Every number comes from one run on one machine, side by side:

1. Overhead at equal spp (16): `cpt` with filtering off (covariance traced, footprints
   written, point lookups) against `pt` with ray differentials (the paper's "Cov. only / Alt."),
   and against `pt` with point lookups; `cpt` with filtering on as well.
2. Equal time: `cpt` at 1 and 4 spp against `pt` with ray differentials given the same render
   time (its spp chosen from its measured cost per sample), MSE against a converged unfiltered
   reference (`pt`, point lookups, `--ref-spp`). The paper: 3.16x lower MSE at 1 spp (TWO PLANES).
3. No over-blur (scene `smooth`, a texture band-limited far below the pixel rate): `cpt` and
   unfiltered `pt` at 256 spp have the same relMSE against the reference within noise.

Results go to bench/out/cpt.json and a markdown table on stdout; images to bench/out/cpt/.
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

import covray  # noqa: E402
from cpt_scenes import SCENES  # noqa: E402

OUT = os.path.join(HERE, "out", "cpt")


def render(scene_fn, integrator: str, filt: bool, spp: int, threads: int, seed: int = 0):
    desc = scene_fn(integrator=integrator, filter_textures=filt, spp=spp)
    desc["sampler"]["seed"] = seed
    scene = covray.Scene.from_dict(desc)
    t0 = time.perf_counter()
    res = covray.render(scene, spp=spp, threads=threads)
    wall = time.perf_counter() - t0
    return res, res.stats["seconds"], wall


def rgb(res) -> np.ndarray:
    return np.asarray(res.layers["beauty"][..., :3], dtype=np.float64)


def mse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.mean((a - b) ** 2))


def rel_mse(a: np.ndarray, ref: np.ndarray) -> float:
    return float(np.mean((a - ref) ** 2 / (ref**2 + 1e-2)))


def reference(name: str, spp: int, threads: int) -> np.ndarray:
    os.makedirs(OUT, exist_ok=True)
    path = os.path.join(OUT, f"ref_{name}_{spp}.npy")
    if os.path.exists(path):
        return np.load(path)
    print(f"[{name}] reference: pt, point lookups, {spp} spp ...", file=sys.stderr, flush=True)
    res, secs, _ = render(SCENES[name], "pt", False, spp, threads, seed=101)
    img = rgb(res)
    np.save(path, img)
    res.write_exr(os.path.join(OUT, f"ref_{name}.exr"))
    print(f"[{name}] reference done in {secs:.1f} s", file=sys.stderr, flush=True)
    return img


def best_of(n: int, fn):
    runs = [fn() for _ in range(n)]
    return min(runs, key=lambda r: r[1])


def overhead(name: str, threads: int, spp: int = 16) -> dict:
    f = SCENES[name]
    t = {}
    for key, integ, filt in (
        ("pt_point", "pt", False),
        ("pt_raydiff", "pt", True),
        ("cpt_nofilter", "cpt", False),
        ("cpt", "cpt", True),
    ):
        _, secs, _ = best_of(2, lambda integ=integ, filt=filt: render(f, integ, filt, spp, threads))
        t[key] = secs
    return {
        "spp": spp,
        "seconds": t,
        "cov_only_over_pt_raydiff": t["cpt_nofilter"] / t["pt_raydiff"],
        "cov_only_over_pt_point": t["cpt_nofilter"] / t["pt_point"],
        "cpt_over_pt_raydiff": t["cpt"] / t["pt_raydiff"],
    }


def equal_time(name: str, ref: np.ndarray, threads: int, per_spp_pt: float) -> list[dict]:
    f = SCENES[name]
    rows = []
    for spp in (1, 4):
        errs_c, errs_p, times_c, times_p, spps_p = [], [], [], [], []
        for seed in range(3):
            res_c, secs_c, _ = render(f, "cpt", True, spp, threads, seed=seed)
            spp_p = max(1, round(secs_c / per_spp_pt))
            res_p, secs_p, _ = render(f, "pt", True, spp_p, threads, seed=seed)
            errs_c.append(mse(rgb(res_c), ref))
            errs_p.append(mse(rgb(res_p), ref))
            times_c.append(secs_c)
            times_p.append(secs_p)
            spps_p.append(spp_p)
            if seed == 0:
                res_c.write_png(os.path.join(OUT, f"{name}_cpt_{spp}spp.png"))
                res_p.write_png(os.path.join(OUT, f"{name}_pt_{spp_p}spp.png"))
        rows.append(
            {
                "cpt_spp": spp,
                "pt_spp": int(np.median(spps_p)),
                "cpt_seconds": float(np.mean(times_c)),
                "pt_seconds": float(np.mean(times_p)),
                "cpt_mse": float(np.mean(errs_c)),
                "pt_mse": float(np.mean(errs_p)),
                "mse_ratio_pt_over_cpt": float(np.mean(errs_p) / np.mean(errs_c)),
            }
        )
    return rows


def no_overblur(ref: np.ndarray, threads: int, spp: int = 256) -> dict:
    f = SCENES["smooth"]
    out = {}
    for key, integ, filt in (("cpt", "cpt", True), ("pt_point", "pt", False)):
        errs = []
        for seed in range(2):
            res, _, _ = render(f, integ, filt, spp, threads, seed=seed + 7)
            errs.append(rel_mse(rgb(res), ref))
        out[key] = float(np.mean(errs))
    out["spp"] = spp
    out["ratio_cpt_over_pt"] = out["cpt"] / out["pt_point"]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ref-spp", type=int, default=1024)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--scenes", default="two_planes,texture,smooth")
    a = ap.parse_args()
    os.makedirs(OUT, exist_ok=True)
    results: dict = {"threads": a.threads, "ref_spp": a.ref_spp, "scenes": {}}
    for name in a.scenes.split(","):
        ref = reference(name, a.ref_spp, a.threads)
        if name == "smooth":
            results["scenes"][name] = {"no_overblur": no_overblur(ref, a.threads)}
            continue
        ov = overhead(name, a.threads)
        per_spp_pt = ov["seconds"]["pt_raydiff"] / ov["spp"]
        results["scenes"][name] = {"overhead": ov, "equal_time": equal_time(name, ref, a.threads, per_spp_pt)}
        print(f"[{name}] done", file=sys.stderr, flush=True)
    with open(os.path.join(HERE, "out", "cpt.json"), "w") as fh:
        json.dump(results, fh, indent=2)
    print(f"| scene | cov-only / pt+raydiff | cov-only / pt | cpt / pt+raydiff | (16 spp, {a.threads} threads) |")
    print("|---|---:|---:|---:|---|")
    for name, r in results["scenes"].items():
        if "overhead" in r:
            o = r["overhead"]
            print(
                f"| {name} | {o['cov_only_over_pt_raydiff']:.3f} | {o['cov_only_over_pt_point']:.3f} | "
                f"{o['cpt_over_pt_raydiff']:.3f} | |"
            )
    print()
    print("| scene | cpt spp | pt spp (equal time) | cpt MSE | pt+raydiff MSE | pt/cpt MSE |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, r in results["scenes"].items():
        for row in r.get("equal_time", []):
            print(
                f"| {name} | {row['cpt_spp']} | {row['pt_spp']} | {row['cpt_mse']:.3e} | "
                f"{row['pt_mse']:.3e} | {row['mse_ratio_pt_over_cpt']:.2f} |"
            )
    if "smooth" in results["scenes"]:
        nb = results["scenes"]["smooth"]["no_overblur"]
        print()
        print(
            f"no over-blur (smooth, {nb['spp']} spp): relMSE cpt {nb['cpt']:.3e}, "
            f"pt {nb['pt_point']:.3e}, ratio {nb['ratio_cpt_over_pt']:.3f}"
        )


if __name__ == "__main__":
    main()
