"""The benchmark report (issue 7): run time against error for every scene and integrator, peers
side by side, numerical stress scenes; one command writes docs/benchmarks.md and its figures.

    python bench/report.py --quick --threads 1     # 64x64, 3 spp points: a few minutes
    python bench/report.py                         # 256x256, full sweeps (a quiet machine)

Steps (bench/README.md has the details):

1. Scenes: ``bench_scenes.SCENES`` written as USD stages under bench/scenes/<name>/ and read back
   through ``covray.usd`` (``stage_io``); the round trip must keep the SceneDesc counts.
2. For each scene and integrator (pt with ray differentials, cpt, bdpt, cbdpt): an spp sweep
   with render seconds, samples/s, peak RSS, RMSE / relMSE / FLIP against a converged reference
   (unfiltered pt at --ref-spp, bdpt for CAUSTIC, cached in bench/out/report/ref/). An
   integrator the installed covray does not know is listed as not available.
3. Equal-time and equal-error tables, log-log error-vs-time plots, crops at equal time and
   FLIP heat maps (PNG), embedded in the Markdown report with machine, threads, date, command.
4. Peers (``peer_render.py``, run with --peer-python): Mitsuba 3 llvm_ad_rgb and scalar_rgb, and
   Cycles, on the SceneDesc read from the same stages; samples/s and time to error as ratios.
5. Stress scenes (``bench_scenes.STRESS``): rejected samples and non-finite pixels per scene.
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import json
import math
import os
import platform
import shlex
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))

import bench_scenes  # noqa: E402
import metrics  # noqa: E402
import stage_io  # noqa: E402
from metrics import fmt, md_table  # noqa: E402

import covray  # noqa: E402

INTEGRATORS = ["pt", "cpt", "bdpt", "cbdpt", "auto"]
FILTERED = {"pt": True, "cpt": True, "bdpt": True, "cbdpt": True, "auto": True}
OVERHEAD_ROUNDS = 5  # interleaved rounds of the overhead timings (their minimum is reported)
AUTO_BAR = 1.10  # issue 8: auto at most 10% slower than the best fixed integrator at equal error
PEERS = ["mitsuba_llvm", "mitsuba_scalar", "cycles"]
PEER_LABELS = {
    "mitsuba_llvm": "Mitsuba llvm_ad_rgb",
    "mitsuba_scalar": "Mitsuba scalar_rgb",
    "cycles": "Cycles",
}


# ------------------------------------------------------------------------ setup


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="64x64, spp 4,16,64, reference 1024 spp")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--res", type=int, default=None, help="square film side (default 256, quick 64)")
    ap.add_argument("--spp", default=None, help="sweep, comma separated (default 1,2,...,256; quick 4,16,64)")
    ap.add_argument("--ref-spp", type=int, default=None, help="reference spp (default 8192, quick 1024)")
    ap.add_argument("--scenes", default=",".join(bench_scenes.SCENES))
    ap.add_argument("--integrators", default=",".join(INTEGRATORS))
    ap.add_argument("--peers", default=",".join(PEERS), help="subset of peers, or 'none'")
    ap.add_argument("--peer-python", default=os.environ.get("PEERS_PYTHON"), help="python with mitsuba/bpy")
    ap.add_argument("--stress", default=",".join(bench_scenes.STRESS), help="stress scenes, or 'none'")
    ap.add_argument("--out", default=str(HERE / "out" / "report"))
    ap.add_argument("--doc", default=str(REPO / "docs" / "benchmarks.md"))
    a = ap.parse_args(argv)
    a.res = a.res or (64 if a.quick else 256)
    a.spp_list = sorted(
        {int(s) for s in (a.spp or ("4,16,64" if a.quick else "1,2,4,8,16,32,64,128,256")).split(",")}
    )
    a.ref_spp = a.ref_spp or (1024 if a.quick else 8192)
    a.scene_list = [s for s in a.scenes.split(",") if s]
    bad = [s for s in a.scene_list if s not in bench_scenes.SCENES]
    if bad:
        ap.error(f"unknown scene(s) {bad}; choose from {list(bench_scenes.SCENES)}")
    a.integrator_list = [s for s in a.integrators.split(",") if s]
    a.peer_list = [] if a.peers == "none" else [p for p in a.peers.split(",") if p]
    a.stress_list = [] if a.stress == "none" else [s for s in a.stress.split(",") if s]
    if a.peer_python is None:
        for base in (Path.cwd(), REPO, REPO.parent):
            if (base / ".peers-venv" / "bin" / "python").exists():
                a.peer_python = str(base / ".peers-venv" / "bin" / "python")
                break
    return a


def machine_info() -> dict[str, Any]:
    def first(path: str, prefix: str) -> str | None:
        try:
            with open(path) as f:
                for ln in f:
                    if ln.startswith(prefix):
                        return ln.split(":", 1)[1].strip()
        except OSError:
            return None
        return None

    mem = first("/proc/meminfo", "MemTotal")
    try:
        with open("/proc/loadavg") as f:
            load = f.read().split()[:3]
    except OSError:
        load = []
    git = subprocess.run(
        ["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    )
    dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain"], capture_output=True, text=True)
    return {
        "cpu_model": first("/proc/cpuinfo", "model name") or platform.processor(),
        "nproc": os.cpu_count(),
        "mem_gib": round(int(mem.split()[0]) / 2**20, 1) if mem else None,
        "python": platform.python_version(),
        "covray": covray.__version__,
        "covray_module": covray._native.__file__,
        "git": git.stdout.strip() or None,
        "git_dirty": bool(dirty.stdout.strip()),
        "loadavg": load,
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
    }


# ------------------------------------------------------------------------ rendering


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def render(desc: dict, threads: int) -> dict[str, Any]:
    """Builds and renders `desc`; sampling seconds, wall seconds, peak RSS sampled during the
    render (MB), stats and the RGB image."""
    rss0 = _rss_mb()
    t0 = time.perf_counter()
    scene = covray.Scene.from_dict(desc)
    build = time.perf_counter() - t0
    plan = scene.stats
    peak = [max(rss0, _rss_mb())]
    stop = threading.Event()

    def watch() -> None:
        while not stop.is_set():
            peak[0] = max(peak[0], _rss_mb())
            stop.wait(0.01)

    w = threading.Thread(target=watch, daemon=True)
    w.start()
    t1 = time.perf_counter()
    try:
        res = covray.render(scene, threads=threads)
    finally:
        stop.set()
        w.join()
    wall = time.perf_counter() - t1
    img = np.asarray(res.layers["beauty"][..., :3], dtype=np.float64)
    return {
        "seconds": float(res.stats["seconds"]),
        "wall": wall,
        "build": build,
        "samples_per_second": float(res.stats["samples_per_second"]),
        "peak_rss_mb": peak[0],
        "rss_before_mb": rss0,
        "rejected": int(res.stats["rejected"]),
        # Covariance safeguards (covray builds that predate the counters report None).
        "psd_repairs": res.stats.get("psd_repairs"),
        "clamped": res.stats.get("clamped_covariances"),
        "integrator": plan.get("integrator"),
        "integrator_reason": plan.get("integrator_reason"),
        "image": img,
    }


def available(integrator: str) -> tuple[bool, str]:
    """Whether the installed covray renders `integrator` (a tiny scene is built with it)."""
    d = bench_scenes.set_integrator(bench_scenes.cornell(8), integrator, True, 1, 0)
    try:
        covray.Scene.from_dict(d)
    except (covray.SceneError, covray.RenderError) as e:
        return False, str(e).strip().splitlines()[-1].strip()
    return True, ""


# The reference integrator per scene (unfiltered in every case): `pt` except where its estimator
# cannot converge in reasonable time. CAUSTIC's lamp lights the floor only through the glass
# slab, a light path `pt` finds only when a diffuse bounce happens to refract onto the small
# lamp; `bdpt` samples it from the light side.
REF_INTEGRATOR = {"caustic": "bdpt"}


def reference(name: str, desc: dict, a: argparse.Namespace, key: str) -> tuple[np.ndarray, dict]:
    ref_dir = Path(a.out) / "ref"
    ref_dir.mkdir(parents=True, exist_ok=True)
    integ = REF_INTEGRATOR.get(name, "pt")
    path = ref_dir / f"{name}_{integ}_{a.res}_{a.ref_spp}_{key}.npy"
    meta_path = path.with_suffix(".json")
    if path.exists() and meta_path.exists():
        return np.load(path), json.loads(meta_path.read_text())
    log(f"[{name}] reference: {integ}, point lookups, {a.ref_spp} spp at {a.res}x{a.res} ...")
    r = render(bench_scenes.set_integrator(desc, integ, False, a.ref_spp, 101), a.threads)
    np.save(path, r["image"])
    meta = {
        "integrator": integ,
        "spp": a.ref_spp,
        "seconds": r["seconds"],
        "seed": 101,
        "mean": float(r["image"].mean()),
    }
    meta_path.write_text(json.dumps(meta))
    log(f"[{name}] reference done in {r['seconds']:.1f} s")
    return r["image"], meta


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def scene_key(stage: Path, res: int) -> str:
    h = hashlib.sha1()
    for p in sorted(stage.parent.iterdir()):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    h.update(f"{res}:{covray.__version__}:{os.path.getmtime(covray._native.__file__)}".encode())
    return h.hexdigest()[:10]


# ------------------------------------------------------------------------ per scene


def run_scene(name: str, a: argparse.Namespace, avail: dict[str, bool], out: Path) -> dict[str, Any]:
    src = bench_scenes.SCENES[name](256)
    stage = stage_io.write_stage(src, HERE / "scenes" / name, name)
    desc, summary = stage_io.read_stage(stage, a.res)
    c_src, c_read = stage_io.counts(src), stage_io.counts(desc)
    result: dict[str, Any] = {
        "stage": str(stage.relative_to(REPO)),
        "counts": c_read,
        "round_trip_ok": c_src == c_read,
        "round_trip_diff": {k: [c_src[k], c_read[k]] for k in c_src if c_src[k] != c_read.get(k)},
        "summary": summary,
    }
    ref, ref_meta = reference(name, desc, a, scene_key(stage, a.res))
    result["reference"] = ref_meta
    img_dir = out / "img"
    img_dir.mkdir(parents=True, exist_ok=True)
    sweeps: dict[str, list[dict]] = {}
    for integ in a.integrator_list:
        if not avail.get(integ):
            continue
        pts = []
        for spp in a.spp_list:
            r = render(bench_scenes.set_integrator(desc, integ, FILTERED[integ], spp, 0), a.threads)
            img = r.pop("image")
            r.update(spp=spp, rmse=metrics.rmse(img, ref), relmse=metrics.relmse(img, ref))
            r["flip"], fmap = metrics.flip(img, ref)
            np.save(img_dir / f"{name}_{integ}_{spp}.npy", img.astype(np.float32))
            np.save(img_dir / f"{name}_{integ}_{spp}_flip.npy", fmap)
            pts.append(r)
            log(
                f"[{name}] {integ} {spp} spp: {r['seconds']:.3f} s, RMSE {r['rmse']:.4g}, FLIP "
                f"{r['flip']:.4f}"
            )
        sweeps[integ] = pts
    result["sweeps"] = sweeps
    # Covariance-only overhead: cpt with point lookups against pt with ray differentials, and
    # the same for the bidirectional pair. At 4x the middle of the sweep, the minimum over
    # OVERHEAD_ROUNDS rounds with the variants interleaved: single timings of renders this
    # short vary by tens of percent on a shared machine.
    mid = a.spp_list[len(a.spp_list) // 2]
    o_spp = 4 * mid

    def overhead(runs) -> dict:
        secs = {key: math.inf for key, _, _ in runs}
        for _ in range(OVERHEAD_ROUNDS):
            for key, integ, filt in runs:
                d = bench_scenes.set_integrator(desc, integ, filt, o_spp, 0)
                secs[key] = min(secs[key], render(d, a.threads)["seconds"])
        return secs

    if avail.get("cpt") and "pt" in sweeps:
        secs = overhead((("pt", "pt", True), ("cov_only", "cpt", False), ("cpt", "cpt", True)))
        ratio = secs["cov_only"] / secs["pt"]
        result["overhead"] = {"spp": o_spp, "seconds": secs, "cov_only_over_pt": ratio}
    if avail.get("cbdpt") and avail.get("bdpt") and "cbdpt" in sweeps:
        secs = overhead((("bdpt", "bdpt", True), ("cov_only", "cbdpt", False), ("cbdpt", "cbdpt", True)))
        result["overhead_bidir"] = {"spp": o_spp, "seconds": secs}
    # Equal error: the error pt reaches at the middle of its sweep.
    base = "pt" if "pt" in sweeps else next(iter(sweeps), None)
    if base:
        for key in ("rmse", "flip"):
            target = sweeps[base][len(sweeps[base]) // 2][key]
            result[f"target_{key}"] = target
            result[f"equal_error_{key}"] = metrics.equal_error_rows(sweeps, target, key)
        result["equal_time"] = metrics.equal_time_rows(sweeps, base, "rmse")
        if "auto" in sweeps:
            result["auto"] = auto_row(sweeps, result["equal_error_rmse"])
            chosen = result["auto"]["chosen"]
            if chosen in FILTERED and chosen != "auto":
                # The same image at the same spp: the time ratio alone, best of two, interleaved
                # so that a change in the machine's load hits both.
                best = {"auto": math.inf, chosen: math.inf}
                for _ in range(2):
                    for integ in ("auto", chosen):
                        d = bench_scenes.set_integrator(desc, integ, FILTERED[integ], mid, 0)
                        best[integ] = min(best[integ], render(d, a.threads)["seconds"])
                result["auto"]["same_spp"] = {
                    "spp": mid,
                    "seconds": best,
                    "ratio": best["auto"] / best[chosen],
                }
    return result | {"_desc": desc, "_ref": ref}


def auto_row(sweeps: dict[str, list[dict]], equal_error: dict[str, dict]) -> dict[str, Any]:
    """What `auto` chose (the plan of its first render) and its time to the RMSE target against
    the best fixed integrator's (among those whose sweep reaches the target, when any does)."""
    first = sweeps["auto"][0]
    fixed = {k: v["seconds"] for k, v in equal_error.items() if k != "auto" and v.get("seconds") is not None}
    # Times extrapolated past the sweep (`*`) are only a fallback: below the sweep's first point
    # the log-log extension can claim absurdly short times.
    inside = {k: t for k, t in fixed.items() if not equal_error[k].get("extrapolated")}
    pool = inside or fixed
    best = min(pool, key=lambda k: pool[k]) if pool else None
    t_auto = equal_error.get("auto", {}).get("seconds")
    ratio = t_auto / fixed[best] if (best and t_auto) else None
    return {
        "chosen": first.get("integrator"),
        "reason": first.get("integrator_reason"),
        "seconds": t_auto,
        "extrapolated": bool(equal_error.get("auto", {}).get("extrapolated"))
        or bool(best and equal_error[best].get("extrapolated")),
        "best_fixed": best,
        "best_seconds": fixed.get(best) if best else None,
        "ratio": ratio,
        "meets_bar": None if ratio is None else ratio <= AUTO_BAR,
    }


# ------------------------------------------------------------------------ peers


def run_peers(name: str, desc: dict, ref: np.ndarray, a: argparse.Namespace, out: Path) -> dict[str, Any]:
    job_dir = out / "peers" / name
    job_dir.mkdir(parents=True, exist_ok=True)
    job = {"desc": desc, "peers": a.peer_list, "spp": a.spp_list, "threads": a.threads, "out": str(job_dir)}
    (job_dir / "job.json").write_text(json.dumps(job, default=_json_default))
    p = subprocess.run(
        [a.peer_python, str(HERE / "peer_render.py"), str(job_dir / "job.json")],
        capture_output=True,
        text=True,
        timeout=3600,
    )
    (job_dir / "log.txt").write_text(p.stdout + p.stderr)
    if p.returncode != 0 or not (job_dir / "result.json").exists():
        tail = (p.stderr or p.stdout).strip().splitlines()[-1:] or ["no output"]
        return {"error": f"peer_render.py exit {p.returncode}: {tail[0]}"}
    res = json.loads((job_dir / "result.json").read_text())
    for peer, info in res.items():
        for pt in info.get("points", []):
            img = np.load(job_dir / pt["image"])
            pt["rmse"] = metrics.rmse(img, ref)
            pt["relmse"] = metrics.relmse(img, ref)
            pt["flip"], _ = metrics.flip(img, ref)
            pt["mean_ratio"] = float(img.mean() / ref.mean())
        log(f"[{name}] peer {peer}: {info.get('error') or 'ok'}")
    return res


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


# ------------------------------------------------------------------------ stress


def run_stress(a: argparse.Namespace, avail: dict[str, bool]) -> dict[str, Any]:
    res = 64 if a.quick else 128
    spp = 16 if a.quick else 64
    out: dict[str, Any] = {"res": res, "spp": spp, "scenes": {}}
    for name in a.stress_list:
        desc = bench_scenes.STRESS[name](res)
        row: dict[str, Any] = {}
        base = render(bench_scenes.set_integrator(desc, "pt", False, spp, 0), a.threads)
        row["pt_point"] = _stress_row(base, base["image"])
        for integ in a.integrator_list:
            if not avail.get(integ):
                continue
            try:
                r = render(bench_scenes.set_integrator(desc, integ, FILTERED[integ], spp, 0), a.threads)
            except (covray.SceneError, covray.RenderError, covray.InternalError) as e:
                row[integ] = {"error": str(e).strip().splitlines()[0]}
                continue
            row[integ] = _stress_row(r, base["image"])
        out["scenes"][name] = row
        log(f"[stress {name}] " + ", ".join(f"{k}: rejected {v.get('rejected')}" for k, v in row.items()))
    return out


def _stress_row(r: dict, base_img: np.ndarray) -> dict[str, Any]:
    img = r["image"]
    finite = np.isfinite(img).all(axis=-1)
    m_base = float(np.nanmean(base_img))
    return {
        "rejected": r["rejected"],
        "psd_repairs": r.get("psd_repairs"),
        "clamped": r.get("clamped"),
        "nonfinite_pixels": int((~finite).sum()),
        "mean": float(np.nanmean(img)),
        "mean_vs_pt_point": float(np.nanmean(img)) / m_base if m_base > 0 else None,
        "seconds": r["seconds"],
    }


# ------------------------------------------------------------------------ figures


def plot_curves(name: str, r: dict, peers: dict, fig_dir: Path) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    for ax, key, label in ((axes[0], "rmse", "RMSE"), (axes[1], "flip", "mean FLIP")):
        for integ, pts in r["sweeps"].items():
            ax.loglog([p["seconds"] for p in pts], [p[key] for p in pts], "o-", label=f"covray {integ}")
        for peer, info in (peers or {}).items():
            pts = info.get("points") if isinstance(info, dict) else None
            if pts:
                ax.loglog(
                    [p["seconds"] for p in pts],
                    [p[key] for p in pts],
                    "s--",
                    label=PEER_LABELS.get(peer, peer),
                )
        ax.set_xlabel("render seconds")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{name}: error against the reference vs time (log-log)", fontsize=9)
    fig.tight_layout()
    path = fig_dir / f"{name}_curves.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path.name


def _tonemap(img: np.ndarray) -> np.ndarray:
    x = np.clip(np.nan_to_num(img), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def equal_time_pair(r: dict) -> tuple[dict, dict] | None:
    """cpt's middle sweep point and the pt point closest to it in (log) time."""
    s = r["sweeps"]
    if "cpt" not in s or "pt" not in s:
        return None
    c = s["cpt"][len(s["cpt"]) // 2]
    p = min(s["pt"], key=lambda q: abs(np.log(q["seconds"]) - np.log(c["seconds"])))
    return p, c


def plot_crops(name: str, r: dict, out: Path, fig_dir: Path, quick: bool) -> str | None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pair = equal_time_pair(r)
    if pair is None:
        return None
    p, c = pair
    ref = r["_ref"]
    h, w = ref.shape[:2]
    if quick:
        ys, xs = slice(0, h), slice(0, w)
    else:  # the central half of the image
        ys, xs = slice(h // 4, h // 4 + h // 2), slice(w // 4, w // 4 + w // 2)
    img = out / "img"
    pt_img = np.load(img / f"{name}_pt_{p['spp']}.npy")
    cpt_img = np.load(img / f"{name}_cpt_{c['spp']}.npy")
    panels = [
        ("reference", _tonemap(ref[ys, xs]), None),
        (f"pt {p['spp']} spp, {p['seconds']:.3g} s", _tonemap(pt_img[ys, xs]), None),
        (f"cpt {c['spp']} spp, {c['seconds']:.3g} s", _tonemap(cpt_img[ys, xs]), None),
        (f"FLIP pt (mean {p['flip']:.3f})", np.load(img / f"{name}_pt_{p['spp']}_flip.npy")[ys, xs], "magma"),
        (
            f"FLIP cpt (mean {c['flip']:.3f})",
            np.load(img / f"{name}_cpt_{c['spp']}_flip.npy")[ys, xs],
            "magma",
        ),
    ]
    fig, axes = plt.subplots(1, len(panels), figsize=(2.6 * len(panels), 2.9))
    for ax, (title, im, cmap) in zip(axes, panels, strict=True):
        if cmap:
            ax.imshow(im, cmap=cmap, vmin=0, vmax=1, interpolation="nearest")
        else:
            ax.imshow(im, interpolation="nearest")
        ax.set_title(title, fontsize=7)
        ax.axis("off")
    fig.tight_layout()
    path = fig_dir / f"{name}_crops.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path.name


# ------------------------------------------------------------------------ the report


def write_report(a: argparse.Namespace, results: dict, doc: Path, fig_rel: str) -> None:
    m = results["machine"]
    L: list[str] = []
    quick = a.quick
    title = "# Benchmarks" + (" — QUICK MODE (smoke run, not benchmark numbers)" if quick else "")
    L += [title, ""]
    if quick:
        L += [
            f"> **Quick mode**: {a.res}x{a.res}, spp {','.join(map(str, a.spp_list))}, reference "
            f"{a.ref_spp} spp, {a.threads} thread(s), on a shared development machine. It shows that the "
            "harness runs end to end; the full mode (`python bench/report.py`) on a quiet machine gives "
            "the figures to quote.",
            "",
        ]
    L += [
        "Written by `bench/report.py`; every number below comes from the run described here.",
        "",
        f"- command: `{results['command']}`",
        f"- date: {m['date']}; covray {m['covray']} (git "
        f"{m['git']}{', dirty tree' if m['git_dirty'] else ''})",
        f"- machine: {m['cpu_model']}, nproc {m['nproc']}, {m['mem_gib']} GiB RAM; load average at start "
        f"{' '.join(m['loadavg'])}",
        f"- threads: {a.threads}; film {a.res}x{a.res}, box pixel filter; sweep spp "
        f"{','.join(map(str, a.spp_list))} (seed 0); reference: `pt` with point lookups "
        f"(`bdpt` for {', '.join(sorted(REF_INTEGRATOR))}, whose lamp `pt` reaches only through "
        f"the glass), {a.ref_spp} spp (seed 101)",
        "- error metrics against the reference: RMSE, relMSE = mean((x-r)²/(r²+0.01)), mean HDR-FLIP "
        "(`flip-evaluator`); render seconds are covray's sampling time (scene build excluded)",
        "",
        "## Integrators",
        "",
    ]
    L.append(
        md_table(
            ["integrator", "status"],
            [
                [k, "available" if v else f"not available ({results['unavailable'].get(k, '')})"]
                for k, v in results["available"].items()
            ],
            "ll",
        )
    )
    L += ["", "## Scenes (USD stages, read back through covray.usd)", ""]
    rows = []
    for name, r in results["scenes"].items():
        c = r["counts"]
        rows.append(
            [
                name,
                f"`{r['stage']}`",
                c["meshes"],
                c["triangles"],
                c["materials"],
                c["textures"],
                c["emissive_instances"] + c["lights"] + (1 if c["world"] else 0),
                "same" if r["round_trip_ok"] else f"DIFFERENT {r['round_trip_diff']}",
                "; ".join(r["summary"]) or "—",
            ]
        )
    L.append(
        md_table(
            [
                "scene",
                "stage",
                "meshes",
                "triangles",
                "materials",
                "textures",
                "emitters",
                "counts after round trip",
                "reader summary",
            ],
            rows,
            "llrrrrrll",
        )
    )
    L += [""]
    # Overhead
    L += ["## Covariance overhead", ""]
    rows = []
    for name, r in results["scenes"].items():
        o = r.get("overhead")
        if o:
            s = o["seconds"]
            rows.append(
                [
                    name,
                    o["spp"],
                    fmt(s["pt"]),
                    fmt(s["cov_only"]),
                    fmt(s["cpt"]),
                    fmt(o["cov_only_over_pt"]),
                    fmt(s["cpt"] / s["pt"]),
                ]
            )
    L.append(
        md_table(
            [
                "scene",
                "spp",
                "pt + ray diff. (s)",
                "cpt, point lookups (s)",
                "cpt (s)",
                "cov-only / pt",
                "cpt / pt",
            ],
            rows,
        )
    )
    L += [
        "",
        "Minimum over five interleaved rounds; cov-only is `cpt` with `filter_textures` off "
        "(covariance traced, lookups at points).",
        "",
    ]
    rows = []
    for name, r in results["scenes"].items():
        o = r.get("overhead_bidir")
        if o:
            s = o["seconds"]
            rows.append(
                [
                    name,
                    o["spp"],
                    fmt(s["bdpt"]),
                    fmt(s["cov_only"]),
                    fmt(s["cbdpt"]),
                    fmt(s["cov_only"] / s["bdpt"]),
                    fmt(s["cbdpt"] / s["bdpt"]),
                ]
            )
    if rows:
        L.append(
            md_table(
                [
                    "scene",
                    "spp",
                    "bdpt (s)",
                    "cbdpt, point lookups (s)",
                    "cbdpt (s)",
                    "cov-only / bdpt",
                    "cbdpt / bdpt",
                ],
                rows,
            )
        )
        L += [
            "",
            "The bidirectional pair the same way: cov-only is `cbdpt` with `filter_textures` off "
            "(covariance on both subpaths and the merge, lookups at points); `cbdpt / bdpt` adds "
            "the filtered lookups, the connection re-filtering and the point-lookup BSDFs MIS "
            "needs (issue 8's bar: at most 1.5 for covariance).",
            "",
        ]
    # Sweeps
    L += ["## Sweeps", ""]
    rows = []
    for name, r in results["scenes"].items():
        for integ, pts in r["sweeps"].items():
            for p in pts:
                rows.append(
                    [
                        name,
                        integ,
                        p["spp"],
                        fmt(p["seconds"]),
                        fmt(p["samples_per_second"] / 1e6),
                        fmt(p["peak_rss_mb"], 4),
                        fmt(p["rmse"]),
                        fmt(p["relmse"]),
                        fmt(p["flip"]),
                        p["rejected"],
                    ]
                )
    L.append(
        md_table(
            [
                "scene",
                "integrator",
                "spp",
                "seconds",
                "Msamples/s",
                "peak RSS (MB)",
                "RMSE",
                "relMSE",
                "FLIP",
                "rejected",
            ],
            rows,
        )
    )
    L += [
        "",
        "Peak RSS is the process's resident memory sampled every 10 ms during the render (the scene "
        "included).",
        "",
    ]
    # Equal time
    L += ["## Equal time (pt's error at the other integrator's render time)", ""]
    rows = []
    for name, r in results["scenes"].items():
        for row in r.get("equal_time", []):
            rows.append(
                [
                    name,
                    row["integrator"],
                    row["spp"],
                    fmt(row["seconds"]),
                    fmt(row["error"]),
                    fmt(row["base_error"], star=row["extrapolated"]),
                    fmt(row["ratio"], star=row["extrapolated"]),
                ]
            )
    L.append(
        md_table(
            ["scene", "integrator", "spp", "seconds", "its RMSE", "pt RMSE at equal time", "pt/its RMSE"],
            rows,
        )
    )
    L += [
        "",
        "Above 1: the integrator has the lower error at equal time. `*`: pt's sweep extrapolated "
        "along its nearest segment (log-log).",
        "",
    ]
    # Equal error
    L += ["## Equal error (time to pt's error at the middle of its sweep)", ""]
    rows = []
    for name, r in results["scenes"].items():
        for key in ("rmse", "flip"):
            ee = r.get(f"equal_error_{key}")
            if not ee:
                continue
            t_pt = ee.get("pt", {}).get("seconds")
            for integ, v in ee.items():
                t = v["seconds"]
                rows.append(
                    [
                        name,
                        key.upper(),
                        fmt(r[f"target_{key}"]),
                        integ,
                        fmt(t, star=v["extrapolated"]),
                        fmt(t_pt / t if (t and t_pt) else None, star=v["extrapolated"]),
                    ]
                )
    L.append(
        md_table(["scene", "metric", "target", "integrator", "seconds to target", "speed-up vs pt"], rows)
    )
    L += [
        "",
        "Log-log interpolation along each sweep; `*` = extrapolated outside it; — = the sweep does "
        "not decrease there.",
        "",
    ]
    # Auto
    L += ["## `auto`: the integrator it chose and its time at equal error", ""]
    rows = []
    for name, r in results["scenes"].items():
        au = r.get("auto")
        if not au:
            continue
        star = au["extrapolated"]
        verdict = {True: "yes", False: "**no**", None: "—"}[au["meets_bar"]]
        rows.append(
            [
                name,
                au["chosen"] or "—",
                au["reason"] or "—",
                fmt(au["seconds"], star=star),
                au["best_fixed"] or "—",
                fmt(au["best_seconds"], star=star),
                fmt(au["ratio"], star=star),
                verdict,
                fmt(au["same_spp"]["ratio"]) if au.get("same_spp") else "—",
            ]
        )
    if rows:
        L.append(
            md_table(
                [
                    "scene",
                    "auto chose",
                    "reason (scene stats)",
                    "auto s to pt's RMSE target",
                    "best fixed",
                    "its s",
                    "auto / best",
                    f"within {AUTO_BAR:.2f}x (issue 8)",
                    "auto / its choice, same spp",
                ],
                rows,
                "lllrlrrlr",
            )
        )
        L += [
            "",
            "The target is the equal-error table's RMSE (pt at the middle of its sweep); `auto` "
            "renders the integrator it names, so a ratio away from 1 when it chose the best one is "
            "timing noise, and one above the bar when it chose another is a wrong choice. The last "
            "column renders `auto` and the integrator it chose at the middle spp (the same image), "
            "best of two, interleaved: the cost of going through `auto` itself.",
            "",
        ]
    else:
        L += ["`auto` not swept (not in `--integrators`, or not available).", ""]
    # Peers
    L += ["## Peers", ""]
    if results.get("peers_status"):
        L += [results["peers_status"], ""]
    prow, rrow = [], []
    for name, pr in results.get("peers", {}).items():
        r = results["scenes"][name]
        cov = r["sweeps"].get("pt")
        if not cov:
            continue
        cov_sps = sum(p["samples_per_second"] * p["seconds"] for p in cov) / sum(p["seconds"] for p in cov)
        t_cov, _ = metrics.time_to_error(cov, r["target_rmse"], "rmse")
        if "error" in pr:
            prow.append([name, "all", pr["error"], "", "", "", ""])
            continue
        for peer, info in pr.items():
            if info.get("error"):
                prow.append([name, PEER_LABELS.get(peer, peer), f"not run: {info['error']}", "", "", "", ""])
                continue
            pts = info["points"]
            sps = sum(p["spp"] * a.res * a.res for p in pts) / sum(p["seconds"] for p in pts)
            t_peer, extra = metrics.time_to_error(pts, r["target_rmse"], "rmse")
            prow.append(
                [
                    name,
                    PEER_LABELS.get(peer, peer),
                    fmt(sps / 1e6),
                    " / ".join(fmt(p["rmse"]) for p in pts),
                    fmt(pts[-1]["mean_ratio"], 4),
                    fmt(t_peer, star=extra),
                    info.get("version", ""),
                ]
            )
            rrow.append(
                [
                    name,
                    PEER_LABELS.get(peer, peer),
                    fmt(cov_sps / sps),
                    fmt(t_peer / t_cov if (t_peer and t_cov) else None, star=extra),
                ]
            )
    if prow:
        L.append(
            md_table(
                [
                    "scene",
                    "peer",
                    "Msamples/s",
                    "RMSE along the sweep",
                    "mean / reference mean (max spp)",
                    "seconds to pt's target RMSE",
                    "version",
                ],
                prow,
                "lllrrrl",
            )
        )
        L += ["", "Ratios against covray `pt` (above 1: covray ahead):", ""]
        L.append(md_table(["scene", "peer", "Msamples/s covray/peer", "time to RMSE peer/covray"], rrow))
        L += [
            "",
            "Peers render the SceneDesc read from the same stage (`peer_render.py`, a Mitsuba dict "
            "and a bpy build; the module docstring lists every mapping) with unbiased settings: "
            "Cycles on CPU with Filter Glossy 0, no clamps, reflective and refractive caustics on, "
            "light threshold 0, a box filter of the film's width, no adaptive sampling or "
            "denoising, view transform Standard and look None, the same thread count; both peers "
            "with covray's max depth in Mitsuba's meaning (Cycles max_bounces = max_depth - 2). "
            "A scene feature without an equivalent mapping is named in the table instead of a "
            "number. Their RMSE is against covray's reference, so it includes any difference in "
            "the material models (the mean ratio shows it; a few % means agreement at quick-mode "
            "noise). Peer seconds exclude scene load and warm-up (Mitsuba: a 1-spp render first; "
            "Cycles: persistent data after a 1-spp warm-up, and the fixed cost of a render call, "
            "measured at 1 spp, taken off: (t(spp) - t(1)) * spp / (spp - 1)).",
            "",
        ]
    # Figures
    L += ["## Figures", ""]
    for name, r in results["scenes"].items():
        L += [f"### {name}", ""]
        if r.get("fig_curves"):
            L += [f"![{name} error vs time]({fig_rel}/{r['fig_curves']})", ""]
        if r.get("fig_crops"):
            L += [f"![{name} crops at equal time]({fig_rel}/{r['fig_crops']})", ""]
    # Stress
    st = results.get("stress")
    L += ["## Numerical stress", ""]
    if st:
        L += [
            f"{st['res']}x{st['res']}, {st['spp']} spp per integrator; `pt_point` is `pt` with "
            f"point lookups, the baseline of the mean ratio.",
            "",
        ]
        rows = []
        for name, row in st["scenes"].items():
            for integ, v in row.items():
                if "error" in v:
                    rows.append([name, integ, v["error"], "", "", "", "", ""])
                else:
                    rows.append(
                        [
                            name,
                            integ,
                            v["rejected"],
                            v["nonfinite_pixels"],
                            "not exposed" if v.get("psd_repairs") is None else v["psd_repairs"],
                            "not exposed" if v.get("clamped") is None else v["clamped"],
                            fmt(v["mean"], 4),
                            fmt(v["mean_vs_pt_point"], 4),
                        ]
                    )
        L.append(
            md_table(
                [
                    "scene",
                    "integrator",
                    "NaN/Inf rejections",
                    "non-finite pixels",
                    "PSD repairs",
                    "clamped covariances",
                    "mean",
                    "mean / pt_point",
                ],
                rows,
                "llrrllrr",
            )
        )
        L += [
            "",
            "`rejected` is RenderStats' count of samples dropped as non-finite; PSD repairs and "
            "clamped covariances are its counts of the covariance safeguards that fired "
            "(THEORY.md §10: a covariance rounding made indefinite, repaired; one with non-finite "
            "or over-1e12 entries, clamped). `pt` and `bdpt` trace no covariance and report 0.",
            "",
        ]
    else:
        L += ["Not run (`--stress none`).", ""]
    doc.write_text("\n".join(L) + "\n")


def main(argv: list[str] | None = None) -> int:
    a = parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    if out.is_relative_to(HERE / "out") and not (HERE / "out" / ".gitignore").exists():
        (HERE / "out" / ".gitignore").write_text("*\n")  # scratch space ignores itself, as peers.py's
    doc = Path(a.doc)
    fig_dir = doc.parent / doc.stem
    fig_dir.mkdir(parents=True, exist_ok=True)
    results: dict[str, Any] = {
        "machine": machine_info(),
        "command": shlex.join(
            [
                "python",
                os.path.relpath(sys.argv[0], REPO) if argv is None else "bench/report.py",
                *(sys.argv[1:] if argv is None else argv),
            ]
        ),
        "args": {k: v for k, v in vars(a).items()},
        "available": {},
        "unavailable": {},
        "scenes": {},
        "peers": {},
    }
    for integ in a.integrator_list:
        ok, why = available(integ)
        results["available"][integ] = ok
        if not ok:
            results["unavailable"][integ] = why
            log(f"integrator {integ}: not available ({why})")
    peers_ok = bool(a.peer_list) and a.peer_python and Path(a.peer_python).exists()
    if not a.peer_list:
        results["peers_status"] = "Peers not run (`--peers none`)."
    elif not peers_ok:
        results["peers_status"] = (
            f"Peers not run: no peer interpreter ({a.peer_python or 'none found'}); pass "
            f"--peer-python or set "
            "PEERS_PYTHON to a python with mitsuba and bpy (bench/README.md)."
        )
    t0 = time.perf_counter()
    for name in a.scene_list:
        r = run_scene(name, a, results["available"], out)
        if peers_ok:
            results["peers"][name] = run_peers(name, r["_desc"], r["_ref"], a, out)
        r["fig_curves"] = plot_curves(name, r, results["peers"].get(name, {}), fig_dir)
        r["fig_crops"] = plot_crops(name, r, out, fig_dir, a.quick)
        results["scenes"][name] = r
    if a.stress_list:
        results["stress"] = run_stress(a, results["available"])
    results["total_seconds"] = time.perf_counter() - t0
    clean = {k: v for k, v in results.items() if k != "scenes"}
    clean["scenes"] = {
        n: {k: v for k, v in r.items() if not k.startswith("_")} for n, r in results["scenes"].items()
    }
    (out / "report.json").write_text(json.dumps(clean, indent=1, default=_json_default))
    write_report(a, results, doc, os.path.relpath(fig_dir, doc.parent))
    log(f"wrote {doc} and {out / 'report.json'} in {results['total_seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
