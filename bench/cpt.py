"""CPT against PT with ray differentials on the paper's scenes: covariance overhead, error at
equal time, and the no-over-blur check (issue: CPT benchmarks).

    python bench/cpt.py [--ref-spp 1024] [--threads 2] [--scenes two_planes,texture,smooth]

Every number comes from one run on one machine, side by side:

1. Overhead at equal spp (16): `cpt` with filtering off (covariance traced, footprints
   written, point lookups) against `pt` with ray differentials (the paper's "Cov. only / Alt."),
   and against `pt` with point lookups; `cpt` with filtering on as well.
2. Equal time and equal error: spp sweeps of `cpt` (1-16), of `pt` with ray differentials
   (1-64) and of `pt` with point lookups (1-64: a normal map's bumps are then sampled, not
   aggregated, as by the paper's PT, which filters no NDF), MSE against a converged unfiltered
   reference (`pt`, point lookups, `--ref-spp`, 4x for SNAILS, in two independent halves, whose difference
   gives the reference's own noise; it is subtracted from every MSE, class `Reference`);
   pt's MSE at cpt's render time and pt's time to cpt's MSE by log-log interpolation (the
   1/t law beyond its sweep). The paper: 3.16x lower MSE at 1 spp (TWO PLANES), ~16x faster
   to equal error (SNAILS).
3. No over-blur (scene `smooth`, a texture band-limited far below the pixel rate): `cpt` and
   unfiltered `pt` at 256 spp have the same relMSE against the reference within noise.
4. The texture-free floor (TWO PLANES, TEXTURE): `pt` with every colour texture replaced by
   its mean, at each spp of the `cpt` sweep. No prefilter can take the error below it, so
   pt+raydiff's MSE over it bounds what filtering can gain at equal spp.

Results go to bench/out/cpt.json and a markdown table on stdout; images to bench/out/cpt/.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from cpt_scenes import SCENES  # noqa: E402

import covray  # noqa: E402

OUT = os.path.join(HERE, "out", "cpt")
# SNAILS' reference renders its glints point-sampled, ~15x noisier than cpt per sample: 4x spp.
REF_SPP_SCALE = {"snails": 4}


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


class Reference:
    """A converged reference made of two independent halves A and B (different seeds), so that
    its own noise is known: ref = (A + B)/2 has per-pixel variance E[(A - B)²]/4. A render's
    error against the true image is estimated without that noise (the reference is independent
    of the render, so the noise adds to every MSE): MSE(x, ref) - mean((A - B)²)/4. Both
    integrators get the same correction; without it a 1024-spp reference adds a floor of ~7e-4
    to SNAILS' errors, a fifth of `cpt`'s at 16 spp."""

    def __init__(self, a: np.ndarray, b: np.ndarray):
        self.img = 0.5 * (a + b)
        self.var = 0.25 * mse(a, b)
        self.rel_var = float(np.mean(0.25 * (a - b) ** 2 / (self.img**2 + 1e-2)))

    def error(self, x: np.ndarray) -> float:
        """MSE against the true image (floored at 1e-12 so that logarithms stay finite)."""
        return max(mse(x, self.img) - self.var, 1e-12)

    def rel_error(self, x: np.ndarray) -> float:
        """relMSE against the true image, the same correction in relMSE units."""
        return max(rel_mse(x, self.img) - self.rel_var, 1e-12)


def _build_key() -> str:
    """A digest of the renderer's native module: references rendered by other code are stale
    even when the scene description is unchanged."""
    native = os.path.join(os.path.dirname(covray.__file__), "_native.abi3.so")
    if not os.path.exists(native):
        return "nobuild"
    with open(native, "rb") as fh:
        return hashlib.sha1(fh.read()).hexdigest()[:8]


def reference(name: str, spp: int, threads: int) -> Reference:
    os.makedirs(OUT, exist_ok=True)
    desc = json.dumps(SCENES[name](integrator="pt", filter_textures=False, spp=spp), sort_keys=True)
    key = hashlib.sha1((desc + _build_key()).encode()).hexdigest()[:10]
    path = os.path.join(OUT, f"ref_{name}_{spp}_{key}.npz")
    if os.path.exists(path):
        z = np.load(path)
        return Reference(z["a"], z["b"])
    print(f"[{name}] reference: pt, point lookups, 2 x {spp // 2} spp ...", file=sys.stderr, flush=True)
    halves, total = [], 0.0
    for seed in (101, 102):
        res, secs, _ = render(SCENES[name], "pt", False, spp // 2, threads, seed=seed)
        halves.append(rgb(res))
        total += secs
    np.savez(path, a=halves[0], b=halves[1])
    ref = Reference(*halves)
    print(f"[{name}] reference done in {total:.1f} s; its own MSE {ref.var:.2e}", file=sys.stderr, flush=True)
    return ref


def overhead(name: str, threads: int, spp: int = 16, runs: int = 5) -> dict:
    """Render seconds of the four variants at equal spp: the minimum over `runs` rounds, the
    variants interleaved within each round so that a busy spell on the machine hits all of
    them alike (single timings here vary by ±30% from run to run)."""
    f = SCENES[name]
    variants = (
        ("pt_point", "pt", False),
        ("pt_raydiff", "pt", True),
        ("cpt_nofilter", "cpt", False),
        ("cpt", "cpt", True),
    )
    t = {key: float("inf") for key, _, _ in variants}
    for _ in range(runs):
        for key, integ, filt in variants:
            t[key] = min(t[key], render(f, integ, filt, spp, threads)[1])
    return {
        "spp": spp,
        "runs": runs,
        "seconds": t,
        "cov_only_over_pt_raydiff": t["cpt_nofilter"] / t["pt_raydiff"],
        "cov_only_over_pt_point": t["cpt_nofilter"] / t["pt_point"],
        "cpt_over_pt_raydiff": t["cpt"] / t["pt_raydiff"],
    }


def sweep(
    name: str, ref: Reference, threads: int, integrator: str, spps: list[int], filt: bool = True
) -> list[dict]:
    """(spp, seconds, MSE) over an spp sweep: the MSE averaged over seeds, the time the
    fastest of them. Renders of 4 spp or fewer take 0.03-0.3 s, and single timings that short
    vary by ±30% on a shared 2-core machine, so they get 6 seeds, the others 2."""
    f = SCENES[name]
    tag = integrator if filt else f"{integrator}_point"
    pts = []
    for spp in spps:
        secs, errs = [], []
        for seed in range(6 if spp <= 4 else 2):
            res, t, _ = render(f, integrator, filt, spp, threads, seed=seed)
            secs.append(t)
            errs.append(ref.error(rgb(res)))
            if seed == 0 and spp in (1, 4, 16):
                res.write_png(os.path.join(OUT, f"{name}_{tag}_{spp}spp.png"))
        # The faster of the two renders: timings vary far more than the work does.
        pts.append({"spp": spp, "seconds": float(np.min(secs)), "mse": float(np.mean(errs))})
    return pts


def mse_at_time(pts: list[dict], t: float) -> float:
    """MSE of a sweep at render time t, log-log interpolated; below the first point the first
    point's MSE (the sweep then had more time than t: conservative for the other side)."""
    ts = np.log([p["seconds"] for p in pts])
    es = np.log([p["mse"] for p in pts])
    if np.log(t) <= ts[0]:
        return float(np.exp(es[0]))
    if np.log(t) >= ts[-1]:
        return float(np.exp(es[-1] - (np.log(t) - ts[-1])))  # unbiased: MSE ∝ 1/t beyond
    return float(np.exp(np.interp(np.log(t), ts, es)))


def time_at_mse(pts: list[dict], e: float) -> float:
    """Render time at which an (unbiased) sweep reaches MSE e: log-log interpolation, and the
    1/t law beyond its last point."""
    ts = np.log([p["seconds"] for p in pts])
    es = np.log([p["mse"] for p in pts])
    if np.log(e) >= es[0]:
        return float(np.exp(ts[0]))
    if np.log(e) <= es[-1]:
        return float(np.exp(ts[-1] + (es[-1] - np.log(e))))
    # es decreases with ts: interpolate on the reversed arrays.
    return float(np.exp(np.interp(np.log(e), es[::-1], ts[::-1])))


def equal_time(name: str, ref: Reference, threads: int) -> dict:
    c = sweep(name, ref, threads, "cpt", [1, 2, 4, 8, 16])
    p = sweep(name, ref, threads, "pt", [1, 2, 4, 8, 16, 32, 64])
    q = sweep(name, ref, threads, "pt", [1, 2, 4, 8, 16, 32, 64], filt=False)
    rows = []
    for pc in c:
        e_pt = mse_at_time(p, pc["seconds"])
        e_pq = mse_at_time(q, pc["seconds"])
        rows.append(
            {
                "cpt_spp": pc["spp"],
                "seconds": pc["seconds"],
                "cpt_mse": pc["mse"],
                "pt_mse_equal_time": e_pt,
                "mse_ratio_pt_over_cpt": e_pt / pc["mse"],
                "pt_seconds_equal_error": time_at_mse(p, pc["mse"]),
                "speedup_equal_error": time_at_mse(p, pc["mse"]) / pc["seconds"],
                "pt_point_mse_equal_time": e_pq,
                "mse_ratio_pt_point_over_cpt": e_pq / pc["mse"],
                "speedup_equal_error_vs_pt_point": time_at_mse(q, pc["mse"]) / pc["seconds"],
            }
        )
    return {"cpt": c, "pt": p, "pt_point": q, "rows": rows}


def _flatten(desc: dict) -> dict:
    """The scene with every colour texture replaced by its mean (a uniform checker)."""
    out = []
    for t in desc["textures"]:
        if t["type"] == "checker":
            m = [0.5 * (a + b) for a, b in zip(t["color0"], t["color1"], strict=True)]
        elif t["type"] == "image" and t.get("color_space") != "raw":
            src = t["source"]["inline"]
            m = np.asarray(src["data"], dtype=np.float64).reshape(-1, src["channels"]).mean(axis=0)
            m = [float(m[min(k, len(m) - 1)]) for k in range(3)]
        else:
            out.append(t)
            continue
        out.append({"type": "checker", "name": t["name"], "color0": m, "color1": m, "checks": [1, 1]})
    return {**desc, "textures": out}


def texture_free_error(name: str, threads: int, spps=(1, 2, 4, 8, 16), ref_spp: int = 1024) -> dict:
    """The error no texture filter can remove: `pt` on the scene with its colour textures
    replaced by their means, against its own reference (two halves, its noise subtracted), at
    each of `spps`. What `cpt` keeps of the error is at least this, so pt+raydiff's MSE over it
    at equal spp bounds what any prefilter can gain, even at no cost. (It is optimistic: it
    also drops the directly seen texture's own pixel-jitter noise, which no prefilter removes.)"""

    def go(integ: str, filt: bool, n: int, seed: int) -> np.ndarray:
        d = _flatten(SCENES[name](integrator=integ, filter_textures=filt, spp=n))
        d["sampler"]["seed"] = seed
        return rgb(covray.render(covray.Scene.from_dict(d), spp=n, threads=threads))

    ref = Reference(go("pt", False, ref_spp // 2, 101), go("pt", False, ref_spp // 2, 102))
    rows = []
    for n in spps:
        seeds = range(4 if n <= 4 else 2)
        rows.append({"spp": n, "mse": float(np.mean([ref.error(go("pt", True, n, s)) for s in seeds]))})
    return {"rows": rows, "mse": rows[0]["mse"]}


def no_overblur(ref: Reference, threads: int, spp: int = 256) -> dict:
    f = SCENES["smooth"]
    out = {}
    for key, integ, filt in (("cpt", "cpt", True), ("pt_point", "pt", False)):
        errs = []
        for seed in range(2):
            res, _, _ = render(f, integ, filt, spp, threads, seed=seed + 7)
            errs.append(ref.rel_error(rgb(res)))
        out[key] = float(np.mean(errs))
    out["spp"] = spp
    out["ratio_cpt_over_pt"] = out["cpt"] / out["pt_point"]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ref-spp", type=int, default=1024)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--scenes", default="two_planes,texture,snails,smooth")
    a = ap.parse_args()
    os.makedirs(OUT, exist_ok=True)
    results: dict = {"threads": a.threads, "ref_spp": a.ref_spp, "scenes": {}}
    for name in a.scenes.split(","):
        ref = reference(name, a.ref_spp * REF_SPP_SCALE.get(name, 1), a.threads)
        if name == "smooth":
            results["scenes"][name] = {"no_overblur": no_overblur(ref, a.threads), "reference_mse": ref.var}
            continue
        ov = overhead(name, a.threads)
        results["scenes"][name] = {
            "overhead": ov,
            "equal_time": equal_time(name, ref, a.threads),
            "reference_mse": ref.var,
        }
        if name != "snails":  # its only texture is the normal map: nothing to flatten
            results["scenes"][name]["texture_free"] = texture_free_error(name, a.threads)
        print(f"[{name}] done", file=sys.stderr, flush=True)
    with open(os.path.join(HERE, "out", "cpt.json"), "w") as fh:
        json.dump(results, fh, indent=2)
    print(
        f"| scene | cov-only / pt+raydiff | cov-only / pt | cpt / pt+raydiff | 16 spp, {a.threads} threads |"
    )
    print("|---|---:|---:|---:|---|")
    for name, r in results["scenes"].items():
        if "overhead" in r:
            o = r["overhead"]
            print(
                f"| {name} | {o['cov_only_over_pt_raydiff']:.3f} | {o['cov_only_over_pt_point']:.3f} | "
                f"{o['cpt_over_pt_raydiff']:.3f} | |"
            )
    print()
    print(
        "| scene | cpt spp | time (s) | cpt MSE | pt+raydiff MSE, equal time | pt+raydiff/cpt MSE "
        "| equal-error speedup | pt (point)/cpt MSE | equal-error speedup vs pt (point) |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, r in results["scenes"].items():
        for row in r.get("equal_time", {}).get("rows", []):
            print(
                f"| {name} | {row['cpt_spp']} | {row['seconds']:.3f} | {row['cpt_mse']:.3e} | "
                f"{row['pt_mse_equal_time']:.3e} | {row['mse_ratio_pt_over_cpt']:.2f} | "
                f"{row['speedup_equal_error']:.1f} | {row['mse_ratio_pt_point_over_cpt']:.2f} | "
                f"{row['speedup_equal_error_vs_pt_point']:.1f} |"
            )
    print()
    print(
        "| scene | spp | texture-free MSE | cpt MSE | pt+raydiff MSE "
        "| pt+raydiff / texture-free (any filter's ceiling) |"
    )
    print("|---|---:|---:|---:|---:|---:|")
    for name, r in results["scenes"].items():
        for row in r.get("texture_free", {}).get("rows", []):
            n, tf = row["spp"], row["mse"]
            c = next((p["mse"] for p in r["equal_time"]["cpt"] if p["spp"] == n), float("nan"))
            pt = next((p["mse"] for p in r["equal_time"]["pt"] if p["spp"] == n), float("nan"))
            print(f"| {name} | {n} | {tf:.3e} | {c:.3e} | {pt:.3e} | {pt / tf:.2f} |")
    if "smooth" in results["scenes"]:
        nb = results["scenes"]["smooth"]["no_overblur"]
        print()
        print(
            f"no over-blur (smooth, {nb['spp']} spp): relMSE cpt {nb['cpt']:.3e}, "
            f"pt {nb['pt_point']:.3e}, ratio {nb['ratio_cpt_over_pt']:.3f}"
        )


if __name__ == "__main__":
    main()
