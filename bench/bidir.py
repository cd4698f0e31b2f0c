"""CAUSTIC: `cbdpt` against `bdpt` at equal error, over the whole image and over the glittery
ball, the way the paper measures its CAUSTIC (Fig. 13: MSE of insets against a 1M-spp BDPT).

    python bench/bidir.py [--res 128] [--spp 4,16,64,256] [--ref-spp 4096] [--threads 2]

The reference is `bdpt` with point lookups (no filtering), rendered as two halves of different
seeds. Their difference estimates the reference's own variance per pixel, which is subtracted
from every MSE (an unbiased estimate of the error against the converged image, since the
renders under test are independent of the reference); without it the reference's noise would
put a floor under every curve and hide the bias of a filter. The ball is found by intersecting
each pixel's central ray with the sphere of the scene description.

Printed: per integrator and spp the render seconds and the noise-corrected MSE over the image
and over the ball; then, for each `cbdpt` point, the time `bdpt` needs for the same MSE
(log-log interpolation along its sweep, extrapolated as MSE ∝ 1/t past its end) and the ratio.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import bench_scenes  # noqa: E402
import metrics  # noqa: E402

import covray  # noqa: E402


def render(desc: dict, integ: str, spp: int, seed: int, threads: int) -> tuple[np.ndarray, float]:
    d = bench_scenes.set_integrator(desc, integ, integ != "bdpt", spp, seed)
    r = covray.render(covray.Scene.from_dict(d), threads=threads)
    return np.asarray(r.layers["beauty"][..., :3], dtype=np.float64), float(r.stats["seconds"])


def sphere_mask(desc: dict, center, radius: float) -> np.ndarray:
    """Pixels whose central ray hits the sphere (pinhole camera of `desc`, square film)."""
    cam = desc["camera"]
    la = cam["placement"]["look_at"]
    eye, look, up = (np.array(la[k], float) for k in ("origin", "target", "up"))
    res = int(desc["film"]["width"])
    if cam.get("fov_axis", "x") != "x" or int(desc["film"]["height"]) != res:
        raise ValueError("sphere_mask expects a square film with a horizontal field of view")
    f = look - eye
    f /= np.linalg.norm(f)
    rt = np.cross(f, up)
    rt /= np.linalg.norm(rt)
    u = np.cross(rt, f)
    t = math.tan(math.radians(cam["fov_deg"]) / 2)
    x = (np.arange(res) + 0.5) / res * 2 - 1
    X, Y = np.meshgrid(x, x)
    d = f[None, None] + X[..., None] * t * rt - Y[..., None] * t * u
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    oc = eye - np.asarray(center, float)
    b = (d * oc).sum(-1)
    return b * b - (oc @ oc - radius * radius) > 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--res", type=int, default=128)
    ap.add_argument("--spp", default="4,16,64,256")
    ap.add_argument("--ref-spp", type=int, default=4096)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--cache", default=str(HERE / "out" / "bidir"))
    a = ap.parse_args(argv)
    spps = [int(s) for s in a.spp.split(",")]
    desc = bench_scenes.caustic(a.res)
    ball = next(m for m in desc["meshes"] if m["name"] == "ball")
    p = np.asarray(ball["positions"], float).reshape(-1, 3)
    center = (p.max(0) + p.min(0)) / 2
    mask = sphere_mask(desc, center, float((p.max(0) - p.min(0))[2] / 2))

    cache = Path(a.cache)
    cache.mkdir(parents=True, exist_ok=True)
    ref_path = cache / f"caustic_ref_{a.res}_{a.ref_spp}.npz"
    if ref_path.exists():
        z = np.load(ref_path)
        r1, r2 = z["a"], z["b"]
    else:
        print(f"reference: bdpt, 2 x {a.ref_spp // 2} spp at {a.res}² ...", flush=True)
        r1, t1 = render(desc, "bdpt", a.ref_spp // 2, 101, a.threads)
        r2, t2 = render(desc, "bdpt", a.ref_spp // 2, 202, a.threads)
        np.savez(ref_path, a=r1, b=r2)
        print(f"reference done in {t1 + t2:.1f} s", flush=True)
    ref = (r1 + r2) / 2
    ref_var = ((r1 - r2) ** 2).mean(-1) / 4  # per pixel, of the mean of the two halves
    print(
        f"CAUSTIC {a.res}², {a.threads} threads; ball {mask.sum()} px; reference noise (RMSE) "
        f"image {math.sqrt(ref_var.mean()):.4f}, ball {math.sqrt(ref_var[mask].mean()):.4f}"
    )

    sweeps: dict[str, list[tuple[float, float, float]]] = {}
    print(f"{'integrator':10s} {'spp':>5s} {'seconds':>8s} {'MSE image':>10s} {'MSE ball':>10s}")
    for integ in ("bdpt", "cbdpt"):
        for spp in spps:
            img, t = render(desc, integ, spp, 0, a.threads)
            e = ((img - ref) ** 2).mean(-1) - ref_var
            row = (t, float(e.mean()), float(e[mask].mean()))
            sweeps.setdefault(integ, []).append(row)
            print(f"{integ:10s} {spp:5d} {t:8.2f} {row[1]:10.3e} {row[2]:10.3e}", flush=True)

    print("\nequal error: the time bdpt needs for cbdpt's MSE (* extrapolated)")
    print(f"{'spp':>5s} {'region':>6s} {'cbdpt s':>8s} {'bdpt s':>9s} {'speedup':>8s}")
    for k, region in ((1, "image"), (2, "ball")):
        base = [{"seconds": row[0], "mse": row[k]} for row in sweeps["bdpt"]]
        for spp, row in zip(spps, sweeps["cbdpt"], strict=True):
            if row[k] <= 0:
                print(f"{spp:5d} {region:>6s} {row[0]:8.2f}  (MSE below the reference's noise)")
                continue
            # Past the end of bdpt's sweep, MSE ∝ 1/t (unbiased estimators).
            tb, extra = metrics.time_to_error(base, row[k], "mse", tail_slope=-1.0)
            if tb is None:
                print(f"{spp:5d} {region:>6s} {row[0]:8.2f}  (beyond 100x bdpt's sweep)")
                continue
            star = "*" if extra else ""
            print(f"{spp:5d} {region:>6s} {row[0]:8.2f} {tb:8.2f}{star} {tb / row[0]:8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
