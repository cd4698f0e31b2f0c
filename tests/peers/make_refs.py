"""Render Mitsuba 3 reference images (mean and variance of the mean) for covray's scenes.

Each scene ``tests/scenes/<name>.json`` (covray SceneDesc, converted by
``to_mitsuba.py``) is rendered as K independent passes of S samples per pixel
with Mitsuba's ``independent`` sampler and a distinct seed per kernel launch.
The passes give, per pixel and channel,

- ``<name>_mean.exr``: the mean over the K passes (the reference, K*S spp),
- ``<name>_var.exr``: the sample variance across passes (ddof 1) divided by K,
  i.e. the variance of that mean,
- ``<name>.json``: metadata (versions, variant, spp, K, timing, noise, command).

All written under ``--out`` (default ``tests/scenes/refs``) as RGB float32
OpenEXR (zip), row 0 = top of the image, linear Rec.709 radiance. The variant
is ``llvm_ad_rgb``; if it cannot render on this machine (checked in a child
process, since an LLVM failure aborts), ``scalar_rgb`` is used with a message.

Run from the repository root::

    /work/.peers-venv/bin/python tests/peers/make_refs.py --threads 2

Options: ``--scenes cornell,glass``, ``--passes 64``, ``--spp 2048`` (per
pass), ``--launch-spp 1024`` (samples per kernel launch, bounds memory),
``--variant``, ``--threads``, ``--scene-dir``, ``--out``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import platform
import shlex
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SCENES_DIR = HERE.parent / "scenes"

PROBE = """
import mitsuba as mi, numpy as np
mi.set_variant({variant!r})
s = mi.load_dict(mi.cornell_box())
img = np.array(mi.render(s, spp=2))
assert np.isfinite(img).all() and img.mean() > 0
"""


def variant_works(variant):
    """True when `variant` loads and renders a tiny scene (tried in a child process)."""
    proc = subprocess.run(
        [sys.executable, "-c", PROBE.format(variant=variant)],
        check=False,
        capture_output=True,
        text=True,
        timeout=300,
    )
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:]
        print(f"variant {variant} failed: {tail}", file=sys.stderr)
    return proc.returncode == 0


def write_exr(path, rgb):
    """Write an HxWx3 float32 array (row 0 = top) as a zip-compressed OpenEXR."""
    import OpenImageIO as oiio

    rgb = np.ascontiguousarray(rgb, dtype=np.float32)
    out = oiio.ImageOutput.create(str(path))
    if out is None:
        raise RuntimeError(f"cannot create {path}: {oiio.geterror()}")
    spec = oiio.ImageSpec(rgb.shape[1], rgb.shape[0], rgb.shape[2], "float")
    spec.channelnames = ("R", "G", "B")
    spec.attribute("compression", "zip")
    if not (out.open(str(path), spec) and out.write_image(rgb) and out.close()):
        raise RuntimeError(f"cannot write {path}: {out.geterror()}")


def luminance(rgb):
    return rgb @ np.array([0.2126, 0.7152, 0.0722])


def seed_base(name):
    """First seed of a scene: a stable function of its name, so runs are repeatable."""
    return (zlib.crc32(name.encode()) % 4000) * 1_000_000


def render_scene(mi, name, args):
    """Render K passes of one scene; returns (mean, var_of_mean, info)."""
    import to_mitsuba

    path = args.scene_dir / f"{name}.json"
    text = path.read_text()
    scene = mi.load_dict(to_mitsuba.convert(json.loads(text), mi))
    launches = max(1, args.spp // args.launch_spp)
    if launches * args.launch_spp != args.spp or launches * args.passes >= 999_999:
        raise SystemExit("--spp must be a multiple of --launch-spp (and passes x launches < 1e6)")

    # warm-up (kernel compilation for llvm), not timed and not used
    mi.render(scene, spp=min(args.launch_spp, 16), seed=seed_base(name) + 999_999)

    acc = acc2 = None
    t0 = time.perf_counter()
    for k in range(args.passes):
        img = 0.0
        for j in range(launches):
            seed = seed_base(name) + k * launches + j
            img = img + np.array(mi.render(scene, spp=args.launch_spp, seed=seed), np.float64)
        img = img / launches
        if acc is None:
            acc, acc2 = np.zeros_like(img), np.zeros_like(img)
        acc += img
        acc2 += img * img
        if (k + 1) % max(1, args.passes // 8) == 0:
            print(f"  {name}: pass {k + 1}/{args.passes} ({time.perf_counter() - t0:.0f}s)", flush=True)
    seconds = time.perf_counter() - t0

    K = args.passes
    mean = acc / K
    var_pass = np.maximum(acc2 - K * mean * mean, 0.0) / (K - 1)  # across passes
    var_mean = var_pass / K
    # noise a 64-spp render with the same (independent) sampling would have
    var_64 = var_pass * args.spp / 64.0

    if not (np.isfinite(mean).all() and np.isfinite(var_mean).all()):
        raise SystemExit(f"{name}: non-finite pixels")
    if mean.min() < 0.0:
        raise SystemExit(f"{name}: negative pixels")
    if mean.max() <= 0.0:
        raise SystemExit(f"{name}: image is black")

    lum = float(luminance(mean).mean())
    info = {
        "scene": f"tests/scenes/{name}.json",
        "scene_sha256": hashlib.sha256(text.encode()).hexdigest(),
        "width": int(mean.shape[1]),
        "height": int(mean.shape[0]),
        "spp_per_pass": args.spp,
        "passes": K,
        "total_spp": K * args.spp,
        "launch_spp": args.launch_spp,
        "seeds": f"{seed_base(name)} + pass * {launches} + launch (warm-up: +999999)",
        "render_seconds": round(seconds, 2),
        "mean_rgb": [round(float(x), 6) for x in mean.mean(axis=(0, 1))],
        "mean_luminance": round(lum, 6),
        "ref_noise_rms": float(np.sqrt(var_mean.mean())),
        "ref_noise_rms_over_mean": float(np.sqrt(var_mean.mean()) / mean.mean()),
        "spp64_noise_rms_est": float(np.sqrt(var_64.mean())),
    }
    return mean, var_mean, info


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", default="cornell,glass")
    ap.add_argument("--passes", type=int, default=64)
    ap.add_argument("--spp", type=int, default=2048, help="samples per pixel per pass")
    ap.add_argument("--launch-spp", type=int, default=1024)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--scene-dir", type=Path, default=SCENES_DIR)
    ap.add_argument("--out", type=Path, default=SCENES_DIR / "refs")
    args = ap.parse_args()
    if args.passes < 2:
        raise SystemExit("--passes must be at least 2 (the variance needs them)")

    variant = args.variant
    if not variant_works(variant):
        print(f"falling back from {variant} to scalar_rgb", file=sys.stderr)
        variant = "scalar_rgb"
    import drjit as dr
    import mitsuba as mi

    mi.set_variant(variant)
    dr.set_thread_count(args.threads)
    sys.path.insert(0, str(HERE))
    args.out.mkdir(parents=True, exist_ok=True)
    command = shlex.join([Path(sys.executable).as_posix(), *sys.argv])

    for name in (s for s in args.scenes.split(",") if s):
        print(
            f"{name}: {args.passes} passes x {args.spp} spp, {variant}, {dr.thread_count()} thread(s)",
            flush=True,
        )
        mean, var_mean, info = render_scene(mi, name, args)
        write_exr(args.out / f"{name}_mean.exr", mean)
        write_exr(args.out / f"{name}_var.exr", var_mean)
        info = {
            "renderer": "mitsuba",
            "mitsuba_version": mi.__version__,
            "drjit_version": dr.__version__,
            "variant": variant,
            "threads": dr.thread_count(),
            "integrator": "path (NEE + MIS), independent sampler",
            **info,
            "machine": platform.machine(),
            "command": command,
            "files": {"mean": f"{name}_mean.exr", "var": f"{name}_var.exr"},
        }
        (args.out / f"{name}.json").write_text(json.dumps(info, indent=1) + "\n")
        print(
            f"{name}: {info['render_seconds']}s, mean luminance {info['mean_luminance']:.4f}, "
            f"ref noise rms {info['ref_noise_rms']:.2e} "
            f"({info['ref_noise_rms_over_mean']:.2e} of the mean), "
            f"64-spp noise est {info['spp64_noise_rms_est']:.3e}",
            flush=True,
        )


if __name__ == "__main__":
    main()
