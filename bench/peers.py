"""covray against peer renderers (Cycles, Mitsuba 3) on the "glossy checker" scene.

    python bench/peers.py [--quick] [--spp 16,64,256,1024] [--threads 2] [--res 256]
        [--ref-spp 16384] [--ref-exr PATH] [--force-ref] [--check-spp 4096]
        [--target-rmse X] [--renderers covray_sobol,covray_independent,...]
        [--peers-dir DIR] [--peer-python PY] [--covray-bin BIN] [--out DIR]

One run measures, on the same machine and thread count:

1. sampling speed (Msamples/s = width*height*spp / render seconds) of covray-cli (the scene's
   Sobol sampler and an "independent" copy of the scene), Mitsuba 3 llvm_ad_rgb and scalar_rgb,
   and Blender Cycles, over an spp sweep. Peer seconds are those the shared peer scripts time
   (scene load and JIT / 1-spp warm-up excluded); covray seconds are its own reported sampling
   time, and covray's process wall time is reported too;
2. RMSE of every sweep image against a converged reference (by default Mitsuba llvm_ad_rgb at
   --ref-spp, cached in OUT/ref and reused), and a covray high-spp render (--check-spp) against
   that reference: mean ratio, RMSE, 8x8-block RMSE and the noise-only RMSE to expect;
3. time to reach a target RMSE (default: Mitsuba llvm's RMSE at 256 spp, or at its largest
   sweep spp <= 256), interpolated log-log from each renderer's sweep, and the ratios
   covray/peer (Msamples/s) and peer/covray (time to RMSE): above 1 means covray is ahead.

Writes OUT/peers.json (raw numbers, versions, machine) and OUT/peers.md (tables), and prints
the tables. The peer scenes come from the shared peer scripts (checker_scene.py,
cycles_checker.py, mitsuba_checker.py, compare.py), which are run or imported from
--peers-dir (env COVRAY_PEERS_DIR, default ../shared/peers relative to the repository root).
Image analysis needs numpy and OpenImageIO: without them this script re-executes itself with
the peer interpreter (--peer-python, env PEERS_PYTHON, default .peers-venv/bin/python).
"""

import argparse
import datetime
import hashlib
import json
import math
import os
import platform
import re
import resource
import shlex
import shutil
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENE = os.path.join(REPO, "bench", "scenes", "glossy_checker.json")
ALL_RENDERERS = ["covray_sobol", "covray_independent", "mitsuba_llvm", "mitsuba_scalar", "cycles"]
LABELS = {
    "covray_sobol": "covray (sobol)",
    "covray_independent": "covray (independent)",
    "mitsuba_llvm": "Mitsuba llvm_ad_rgb",
    "mitsuba_scalar": "Mitsuba scalar_rgb",
    "cycles": "Cycles (CPU)",
}
PEERS = ["mitsuba_llvm", "mitsuba_scalar", "cycles"]
COVRAYS = ["covray_sobol", "covray_independent"]
STATS_RE = re.compile(r"covray: (\d+) samples in ([0-9.]+)s on (\d+) threads: ([0-9.]+) Msamples/s")
REEXEC_ENV = "COVRAY_PEERS_REEXEC"


# ---------------------------------------------------------------------------- setup


def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--spp", default=None, help="spp sweep, comma separated (default 16,64,256,1024)")
    ap.add_argument(
        "--quick", action="store_true", help="spp 16,64, reference 4096 spp, covray check 1024 spp"
    )
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--res", type=int, default=256)
    ap.add_argument("--ref-spp", type=int, default=None, help="reference spp (default 16384, quick 4096)")
    ap.add_argument("--ref-variant", default="llvm_ad_rgb", help="Mitsuba variant of the reference")
    ap.add_argument("--ref-exr", default=None, help="use this EXR as the reference instead")
    ap.add_argument("--force-ref", action="store_true", help="re-render the cached reference")
    ap.add_argument(
        "--check-spp",
        type=int,
        default=None,
        help="spp of covray's agreement check against the reference (default 4096, quick 1024; 0 skips it)",
    )
    ap.add_argument(
        "--target-rmse",
        type=float,
        default=None,
        help="RMSE for time-to-RMSE (default: Mitsuba llvm's at 256 spp)",
    )
    ap.add_argument(
        "--renderers", default=",".join(ALL_RENDERERS), help=f"subset of {','.join(ALL_RENDERERS)}"
    )
    ap.add_argument(
        "--peers-dir",
        default=os.environ.get("COVRAY_PEERS_DIR") or os.path.join(REPO, "..", "shared", "peers"),
    )
    ap.add_argument(
        "--peer-python",
        default=None,
        help="python with bpy, mitsuba, OpenImageIO, numpy "
        "(default $PEERS_PYTHON, else .peers-venv/bin/python)",
    )
    ap.add_argument(
        "--covray-bin",
        default=os.environ.get("COVRAY_BIN") or os.path.join(REPO, "target", "release", "covray-cli"),
    )
    ap.add_argument("--out", default=os.path.join(REPO, "bench", "out"))
    a = ap.parse_args(argv)
    a.spp = a.spp or ("16,64" if a.quick else "16,64,256,1024")
    a.spp_list = sorted({int(s) for s in a.spp.split(",") if s.strip()})
    a.ref_spp = a.ref_spp or (4096 if a.quick else 16384)
    a.check_spp = (1024 if a.quick else 4096) if a.check_spp is None else a.check_spp
    a.renderer_list = [r for r in a.renderers.split(",") if r]
    bad = [r for r in a.renderer_list if r not in ALL_RENDERERS]
    if bad:
        ap.error(f"unknown renderer(s) {bad}; choose from {ALL_RENDERERS}")
    a.peers_dir = os.path.abspath(a.peers_dir)
    a.out = os.path.abspath(a.out)
    a.peer_python = resolve_peer_python(a.peer_python)
    return a


def resolve_peer_python(explicit):
    if explicit:
        return explicit
    if os.environ.get("PEERS_PYTHON"):
        return os.environ["PEERS_PYTHON"]
    rel = os.path.join(".peers-venv", "bin", "python")
    for base in (os.getcwd(), REPO, os.path.dirname(REPO)):
        if os.path.exists(os.path.join(base, rel)):
            return os.path.join(base, rel)
    return rel


def have_analysis_modules():
    try:
        import numpy  # noqa: F401
        import OpenImageIO  # noqa: F401
    except ImportError:
        return False
    return True


def reexec_with_peer_python(a):
    """numpy/OpenImageIO missing here: run this script again with the peer interpreter."""
    if os.environ.get(REEXEC_ENV) or not os.path.exists(a.peer_python):
        sys.exit(
            f"peers.py: numpy and OpenImageIO are needed; {a.peer_python} does not provide them "
            "(set --peer-python or PEERS_PYTHON; see bench/README.md)"
        )
    env = dict(os.environ, **{REEXEC_ENV: command_line()})
    os.execve(a.peer_python, [a.peer_python, os.path.abspath(__file__), *sys.argv[1:]], env)


def command_line():
    return os.environ.get(REEXEC_ENV) or shlex.join(
        [os.path.basename(sys.executable), os.path.relpath(sys.argv[0]), *sys.argv[1:]]
    )


def machine_info():
    cpu = next(
        (ln.split(":", 1)[1].strip() for ln in read_lines("/proc/cpuinfo") if ln.startswith("model name")),
        platform.processor(),
    )
    try:
        nproc = int(subprocess.run(["nproc"], check=False, capture_output=True, text=True).stdout.strip())
    except (OSError, ValueError):
        nproc = len(os.sched_getaffinity(0))
    mem = next((ln.split()[1] for ln in read_lines("/proc/meminfo") if ln.startswith("MemTotal")), "0")
    return {
        "nproc": nproc,
        "cpu_model": cpu,
        "mem_gib": round(int(mem) / 2**20, 1),
        "kernel": platform.release(),
        "hostname": platform.node(),
        "loadavg_start": loadavg(),
    }


def read_lines(path):
    with open(path) as f:
        return f.read().splitlines()


def loadavg():
    return [float(x) for x in read_lines("/proc/loadavg")[0].split()[:3]]


def sha256(paths):
    h = hashlib.sha256()
    for p in paths:
        with open(p, "rb") as f:
            h.update(f.read())
    return h.hexdigest()[:16]


def git(*cmd):
    try:
        p = subprocess.run(["git", "-C", REPO, *cmd], check=False, capture_output=True, text=True)
        return p.stdout.strip() if p.returncode == 0 else None
    except OSError:
        return None


# ---------------------------------------------------------------------------- running


def run(name, cmd, log_dir, env=None, echo=None):
    """Run cmd, log its merged output to log_dir/name.log; returns wall/CPU seconds and output."""
    os.makedirs(log_dir, exist_ok=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    load = loadavg()
    t0 = time.perf_counter()
    lines = []
    with open(os.path.join(log_dir, f"{name}.log"), "w") as log:
        log.write("$ " + shlex.join(cmd) + "\n")
        p = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, cwd=REPO
        )
        for line in p.stdout:
            log.write(line)
            lines.append(line.rstrip("\n"))
            if echo and echo(line):
                print("   " + line.rstrip(), flush=True)
        rc = p.wait()
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {
        "cmd": shlex.join(cmd),
        "rc": rc,
        "wall_s": wall,
        "cpu_s": cpu,
        "cores_used": cpu / wall if wall > 0 else 0.0,
        "loadavg_before": load,
        "output": lines,
    }


def check_rc(r, name, ok=(0,)):
    if r["rc"] not in ok:
        tail = "\n".join(r["output"][-15:])
        sys.exit(f"peers.py: {name} failed (exit {r['rc']}):\n{tail}")


def covray_scene(a, sampler):
    """Path of the covray scene with the given sampler at a.res (a copy under OUT/scenes if it differs)."""
    with open(SCENE) as f:
        desc = json.load(f)
    if (
        desc.get("sampler", {}).get("type", "sobol") == sampler
        and desc["film"]["width"] == a.res
        and desc["film"]["height"] == a.res
    ):
        return SCENE
    desc.setdefault("sampler", {})["type"] = sampler
    desc["film"]["width"] = desc["film"]["height"] = a.res
    path = os.path.join(a.out, "scenes", f"glossy_checker_{sampler}_{a.res}.json")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        json.dump(desc, f, indent=1)
    return path


def covray_render(a, scene, spp, seed, out_exr, name):
    r = run(
        name,
        [
            a.covray_bin,
            "render",
            scene,
            "-o",
            out_exr,
            "--spp",
            str(spp),
            "--threads",
            str(a.threads),
            "--seed",
            str(seed),
        ],
        os.path.join(a.out, "logs"),
    )
    check_rc(r, name, ok=(0, 2))
    m = next((STATS_RE.search(x) for x in r["output"] if STATS_RE.search(x)), None)
    if m is None:
        sys.exit(f"peers.py: no statistics line in the output of {name}")
    samples, secs, thr = int(m.group(1)), float(m.group(2)), int(m.group(3))
    row = {
        "spp": spp,
        "seed": seed,
        "file": out_exr,
        "samples": samples,
        "seconds": secs,
        "threads": thr,
        "wall_s": r["wall_s"],
        "cpu_s": r["cpu_s"],
        "cores_used": r["cores_used"],
        "loadavg_before": r["loadavg_before"],
        "msps": samples / secs / 1e6,
        "msps_wall": samples / r["wall_s"] / 1e6,
        "warnings": [x for x in r["output"] if "warning" in x],
    }
    print(
        f"   [{name}] {secs:7.2f}s sampling, {r['wall_s']:7.2f}s wall, {row['msps']:.2f} Msamples/s "
        f"({r['cores_used']:.2f} cores busy)",
        flush=True,
    )
    return row


def run_covray(a, key):
    sampler = key.split("_", 1)[1]
    scene = covray_scene(a, sampler)
    d = os.path.join(a.out, "covray")
    os.makedirs(d, exist_ok=True)
    rows = [
        covray_render(a, scene, spp, 0, os.path.join(d, f"{key}_spp{spp}.exr"), f"{key}_spp{spp}")
        for spp in a.spp_list
    ]
    return {
        "scene": os.path.relpath(scene, REPO),
        "sampler": sampler,
        "renders": rows,
        "process": {"wall_s": sum(x["wall_s"] for x in rows), "cpu_s": sum(x["cpu_s"] for x in rows)},
    }


def peer_env(a):
    work = os.path.join(a.out, "peers-work")
    return dict(os.environ, PEERS_OUT=os.path.join(work, "out"), PEERS_ASSETS=os.path.join(work, "scene"))


def echo_peer(line):
    return line.startswith("[")


def run_peer(a, key):
    env = peer_env(a)
    common = [
        "--spp",
        ",".join(map(str, a.spp_list)),
        "--ref-spp",
        "0",
        "--threads",
        str(a.threads),
        "--res",
        str(a.res),
    ]
    if key == "cycles":
        tag = "cycles"
        cmd = [a.peer_python, os.path.join(a.peers_dir, "cycles_checker.py"), *common, "--tag", tag]
    else:
        variant = {"mitsuba_llvm": "llvm_ad_rgb", "mitsuba_scalar": "scalar_rgb"}[key]
        tag = f"mitsuba_{variant}"
        cmd = [
            a.peer_python,
            os.path.join(a.peers_dir, "mitsuba_checker.py"),
            "--variant",
            variant,
            *common,
            "--tag",
            tag,
        ]
    times = os.path.join(env["PEERS_OUT"], f"{tag}_times.json")
    if os.path.exists(times):
        os.remove(times)
    r = run(key, cmd, os.path.join(a.out, "logs"), env=env, echo=echo_peer)
    check_rc(r, key)
    with open(times) as f:
        info = json.load(f)
    npx = a.res * a.res
    rows = []
    for x in info.pop("renders"):
        rows.append(
            {
                "spp": x["spp"],
                "seed": x["seed"],
                "file": os.path.join(env["PEERS_OUT"], x["file"]),
                "samples": npx * x["spp"],
                "seconds": x["seconds"],
                "msps": npx * x["spp"] / x["seconds"] / 1e6,
            }
        )
    proc = {k: r[k] for k in ("cmd", "wall_s", "cpu_s", "cores_used", "loadavg_before")}
    return {"info": info, "renders": rows, "process": proc}


def reference(a):
    """Path and metadata of the converged reference, rendering it when it is not cached."""
    if a.ref_exr:
        return {"file": os.path.abspath(a.ref_exr), "source": "given (--ref-exr)", "cached": True}
    scripts = [os.path.join(a.peers_dir, n) for n in ("checker_scene.py", "mitsuba_checker.py")]
    key = {
        "variant": a.ref_variant,
        "spp": a.ref_spp,
        "res": a.res,
        "seed": 1,
        "scripts_sha256": sha256(scripts),
    }
    d = os.path.join(a.out, "ref")
    base = os.path.join(d, f"mitsuba_{a.ref_variant}_ref{a.ref_spp}_res{a.res}")
    meta_path = base + ".json"
    if not a.force_ref and os.path.exists(base + ".exr") and os.path.exists(meta_path):
        with open(meta_path) as f:
            meta = json.load(f)
        if all(meta.get(k) == v for k, v in key.items()):
            print(
                f"== reference: cached {os.path.relpath(base + '.exr', REPO)} "
                f"({meta['seconds']:.1f}s to render on {meta.get('date', '?')})",
                flush=True,
            )
            return dict(meta, file=base + ".exr", cached=True)
        print("== reference: cache does not match (scene scripts or settings changed), re-rendering")
    print(f"== reference: Mitsuba {a.ref_variant} at {a.ref_spp} spp (cached for later runs)", flush=True)
    env = peer_env(a)
    tag = f"ref_{a.ref_variant}_res{a.res}"
    cmd = [
        a.peer_python,
        os.path.join(a.peers_dir, "mitsuba_checker.py"),
        "--variant",
        a.ref_variant,
        "--spp",
        "",
        "--ref-spp",
        str(a.ref_spp),
        "--threads",
        str(a.threads),
        "--res",
        str(a.res),
        "--tag",
        tag,
    ]
    r = run("reference", cmd, os.path.join(a.out, "logs"), env=env, echo=echo_peer)
    check_rc(r, "reference render")
    with open(os.path.join(env["PEERS_OUT"], f"{tag}_times.json")) as f:
        info = json.load(f)
    rr = info.pop("renders")[0]
    os.makedirs(d, exist_ok=True)
    shutil.move(os.path.join(env["PEERS_OUT"], rr["file"]), base + ".exr")
    meta = dict(
        key,
        seconds=rr["seconds"],
        info=info,
        source=f"Mitsuba {a.ref_variant} {a.ref_spp} spp seed 1",
        date=datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
    )
    with open(meta_path, "w") as f:
        json.dump(meta, f, indent=1)
    return dict(meta, file=base + ".exr", cached=False)


# ---------------------------------------------------------------------------- analysis


def time_to_rmse(points, target):
    """points: (spp, seconds, rmse). Piecewise log-log interpolation of seconds vs RMSE between
    consecutive sweep points; outside the sweep, extrapolation along the nearest segment."""
    pts = sorted(p for p in points if p[1] > 0 and p[2] > 0)
    if len(pts) < 2 or not target or target <= 0:
        return None
    lt = [math.log(p[1]) for p in pts]
    le = [math.log(p[2]) for p in pts]
    g = math.log(target)
    seg = next((i for i in range(len(pts) - 1) if min(le[i], le[i + 1]) <= g <= max(le[i], le[i + 1])), None)
    extrapolated = seg is None
    if extrapolated:
        seg = 0 if g > max(le) else len(pts) - 2
    if le[seg + 1] == le[seg] or lt[seg + 1] == lt[seg]:
        return None
    slope = (le[seg + 1] - le[seg]) / (lt[seg + 1] - lt[seg])  # d log RMSE / d log t, ideally -0.5
    if extrapolated and g < min(le) and slope > -0.1:
        return {"seconds": None, "extrapolated": True, "slope": slope, "note": "error floor: not reached"}
    f = (g - le[seg]) / (le[seg + 1] - le[seg])
    return {
        "seconds": math.exp(lt[seg] + f * (lt[seg + 1] - lt[seg])),
        "extrapolated": extrapolated,
        "slope": slope,
    }


def analyse(a, results, ref_meta):
    import checker_scene as S
    import compare as C
    import numpy as np

    ref = S.read_exr_rgb(ref_meta["file"]).astype(np.float64)
    if ref.shape[:2] != (a.res, a.res):
        sys.exit(f"peers.py: reference is {ref.shape[1]}x{ref.shape[0]}, expected {a.res}x{a.res}")
    hz = C.horizon_row(a.res)
    ref_mean = float(ref.mean())
    rblk = C.blocks(ref)

    def stats(path):
        img = S.read_exr_rgb(path).astype(np.float64)
        e = C.rmse(img, ref)
        return {
            "rmse": e,
            "rel_rmse": e / ref_mean,
            "block8_rmse": C.rmse(C.blocks(img), rblk),
            "mean_ratio": float(img.mean() / ref_mean),
            "wall_mean_ratio": float(img[:hz].mean() / ref[:hz].mean()),
            "refl_mean_ratio": float(img[hz:].mean() / ref[hz:].mean()),
        }

    for res in results.values():
        for row in res["renders"]:
            row.update(stats(row["file"]))
        rows = res["renders"]
        res["msps"] = sum(x["samples"] for x in rows) / sum(x["seconds"] for x in rows) / 1e6
        if "wall_s" in rows[0]:
            res["msps_wall"] = sum(x["samples"] for x in rows) / sum(x["wall_s"] for x in rows) / 1e6
        # noise variance per sample, from the largest spp (MSE ~ s2 / N + reference noise)
        big = rows[-1]
        res["s2"] = big["rmse"] ** 2 * big["spp"]

    # target RMSE
    if a.target_rmse:
        target, src = a.target_rmse, "given (--target-rmse)"
    else:
        src_key = "mitsuba_llvm" if "mitsuba_llvm" in results else next(iter(results))
        rows = results[src_key]["renders"]
        pick = [x for x in rows if x["spp"] <= 256] or rows[:1]
        row = pick[-1]
        target, src = row["rmse"], f"{LABELS[src_key]} at {row['spp']} spp"
    for res in results.values():
        pts = [(x["spp"], x["seconds"], x["rmse"]) for x in res["renders"]]
        res["time_to_target"] = time_to_rmse(pts, target)
        if "msps_wall" in res:
            pts = [(x["spp"], x["wall_s"], x["rmse"]) for x in res["renders"]]
            res["time_to_target_wall"] = time_to_rmse(pts, target)

    ratios = {}
    for c in COVRAYS:
        if c not in results:
            continue
        for p in PEERS:
            if p not in results:
                continue
            tc, tp = results[c]["time_to_target"], results[p]["time_to_target"]
            ok = tc and tp and tc["seconds"] and tp["seconds"]
            ratios[f"{c}/{p}"] = {
                "msps_covray_over_peer": results[c]["msps"] / results[p]["msps"],
                "time_to_rmse_peer_over_covray": tp["seconds"] / tc["seconds"] if ok else None,
                "extrapolated": bool(ok and (tc["extrapolated"] or tp["extrapolated"])),
            }
    return {
        "ref_mean": ref_mean,
        "horizon_row": hz,
        "stats": stats,
        "target": {"rmse": target, "source": src},
        "ratios": ratios,
    }


def covray_check(a, results, ref_mean, stats):
    """covray at high spp (Sobol, seed 1) against the reference: agreement / bias check."""
    if a.check_spp <= 0 or "covray_sobol" not in a.renderer_list:
        return None
    print(f"== covray agreement check: sobol, {a.check_spp} spp, seed 1", flush=True)
    d = os.path.join(a.out, "covray")
    row = covray_render(
        a,
        covray_scene(a, "sobol"),
        a.check_spp,
        1,
        os.path.join(d, f"covray_check_spp{a.check_spp}.exr"),
        f"covray_check_spp{a.check_spp}",
    )
    row.update(stats(row["file"]))
    # noise-only RMSE to expect: per-sample variance from covray's independent sweep (an upper bound
    # for Sobol) and the reference's from the Mitsuba sweep of the same variant
    s2c = (results.get("covray_independent") or results.get("covray_sobol") or {}).get("s2")
    same = {"llvm_ad_rgb": "mitsuba_llvm", "scalar_rgb": "mitsuba_scalar"}.get(a.ref_variant)
    s2r = (results.get(same) or {}).get("s2")
    if s2c and s2r and not a.ref_exr:
        row["expected_noise_rmse"] = math.sqrt(s2c / a.check_spp + s2r / a.ref_spp)
        row["ref_noise_rmse"] = math.sqrt(s2r / a.ref_spp)
        # the scene is grey (R = G = B): a.res**2 independent pixel errors
        row["expected_noise_block8_rmse"] = row["expected_noise_rmse"] / 8
        row["mean_ratio_noise_sigma"] = row["expected_noise_rmse"] / a.res / ref_mean
    return row


# ---------------------------------------------------------------------------- report


def fmt(x, nd=3):
    if x is None:
        return "—"
    if isinstance(x, float):
        return f"{x:.{nd}f}"
    return str(x)


def fmt_t(t):
    if not t:
        return "—"
    if t.get("seconds") is None:
        return t.get("note", "—")
    return f"{t['seconds']:.2f}{'*' if t['extrapolated'] else ''}"


def report(a, doc):
    res = doc["renderers"]
    an = doc["analysis"]
    m = doc["machine"]
    spp = a.spp_list
    lines = [
        "# covray vs peer renderers: glossy checker",
        "",
        (
            f"- machine: {m['cpu_model']}, nproc {m['nproc']}, {m['mem_gib']} GiB; load average at start "
            f"{' '.join(map(str, m['loadavg_start']))}, at end {' '.join(map(str, m['loadavg_end']))}"
        ),
        f"- {a.threads} threads, {a.res}x{a.res}, spp sweep {','.join(map(str, spp))}; date {doc['date']}",
        f"- command: `{doc['command']}`",
        f"- reference: {doc['reference']['source']} (mean {an['ref_mean']:.4f})",
        f"- target RMSE {an['target']['rmse']:.4f} ({an['target']['source']})",
        "",
        "| renderer | Msamples/s | Msamples/s (process wall) | "
        + " | ".join(f"RMSE @{s}" for s in spp)
        + " | time to target RMSE (s) | mean ratio @max spp | cores busy |",
        "|---|" + "---:|" * (len(spp) + 5),
    ]
    for k in ALL_RENDERERS:
        if k not in res:
            continue
        r = res[k]
        by = {x["spp"]: x for x in r["renders"]}
        cores = r["process"]["cpu_s"] / r["process"]["wall_s"] if r["process"]["wall_s"] else None
        lines.append(
            f"| {LABELS[k]} | {r['msps']:.2f} | {fmt(r.get('msps_wall'), 2)} | "
            + " | ".join(fmt(by[s]["rmse"], 4) if s in by else "—" for s in spp)
            + f" | {fmt_t(r['time_to_target'])}"
            + (f" (wall {fmt_t(r['time_to_target_wall'])})" if r.get("time_to_target_wall") else "")
            + f" | {r['renders'][-1]['mean_ratio']:.4f} | {fmt(cores, 2)} |"
        )
    if an["ratios"]:
        lines += [
            "",
            "Ratios (above 1: covray ahead):",
            "",
            (
                "| peer | Msamples/s covray(sobol)/peer | covray(indep)/peer "
                "| time to RMSE peer/covray(sobol) | peer/covray(indep) |"
            ),
            "|---|---:|---:|---:|---:|",
        ]
        for p in PEERS:
            if p not in res:
                continue
            s = an["ratios"].get(f"covray_sobol/{p}", {})
            i = an["ratios"].get(f"covray_independent/{p}", {})

            def tr(d):
                v = d.get("time_to_rmse_peer_over_covray")
                return "—" if v is None else f"{v:.2f}{'*' if d['extrapolated'] else ''}"

            lines.append(
                f"| {LABELS[p]} | {fmt(s.get('msps_covray_over_peer'), 2)} | "
                f"{fmt(i.get('msps_covray_over_peer'), 2)} | {tr(s)} | {tr(i)} |"
            )
    c = doc.get("covray_check")
    if c:
        exp = c.get("expected_noise_rmse")
        lines += [
            "",
            f"covray agreement check ({c['spp']} spp sobol, seed 1, vs reference): mean ratio "
            f"{c['mean_ratio']:.4f} (wall seen directly {c['wall_mean_ratio']:.4f}, glossy reflection "
            f"{c['refl_mean_ratio']:.4f}), RMSE {c['rmse']:.4f} (rel. {c['rel_rmse']:.4f}"
            + (
                f"; noise alone: at most about {exp:.4f} (independent-sampler estimate), of which reference "
                f"{c['ref_noise_rmse']:.4f}"
                if exp
                else ""
            )
            + f"), 8x8-block RMSE {c['block8_rmse']:.4f}"
            + (
                f" (noise alone about {c['expected_noise_block8_rmse']:.4f}; mean ratio noise "
                f"±{c['mean_ratio_noise_sigma']:.4f})"
                if exp
                else ""
            )
            + f"; {c['msps']:.2f} Msamples/s.",
        ]
    lines += ["", NOTES.format(threads=a.threads)]
    return "\n".join(lines) + "\n"


NOTES = (
    "Msamples/s: width*height*spp summed over the sweep / render seconds summed (peers: as timed "
    "by the shared scripts, scene load and warm-up excluded; covray: its reported sampling time; "
    "process wall: covray-cli's whole process). Time to target RMSE: log-log interpolation of "
    "render seconds vs RMSE along the sweep; * = extrapolated outside the sweep. RMSE includes the "
    'reference\'s own noise. "cores busy": process CPU seconds / wall seconds '
    "(at most {threads}; less means waiting or competing processes; peers' processes include "
    "single-threaded start-up). Other processes on the machine add noise to all timings."
)


# ---------------------------------------------------------------------------- main


def main():
    a = parse_args(sys.argv[1:])
    if not have_analysis_modules():
        reexec_with_peer_python(a)
    for need in ("checker_scene.py", "cycles_checker.py", "mitsuba_checker.py", "compare.py"):
        if not os.path.exists(os.path.join(a.peers_dir, need)):
            sys.exit(f"peers.py: {need} not found in --peers-dir {a.peers_dir} (COVRAY_PEERS_DIR)")
    if any(r.startswith("covray") for r in a.renderer_list) and not os.access(a.covray_bin, os.X_OK):
        sys.exit(
            f"peers.py: covray binary {a.covray_bin} missing; build it with "
            "`cargo build --release -p covray-cli` (or pass --covray-bin)"
        )
    sys.path.insert(0, a.peers_dir)
    os.makedirs(a.out, exist_ok=True)
    ign = os.path.join(a.out, ".gitignore")
    if not os.path.exists(ign):
        with open(ign, "w") as f:
            f.write("# scratch output of bench/peers.py\n*\n")

    t_start = time.perf_counter()
    doc = {
        "command": command_line(),
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "machine": machine_info(),
        "threads": a.threads,
        "res": a.res,
        "spp": a.spp_list,
        "quick": a.quick,
        "renderers": {},
    }
    print(
        f"== peers benchmark: {a.threads} threads, {a.res}x{a.res}, spp {a.spp_list}, "
        f"{doc['machine']['cpu_model']} x{doc['machine']['nproc']}",
        flush=True,
    )
    ref_meta = reference(a)
    for key in a.renderer_list:
        print(f"== {LABELS[key]}", flush=True)
        doc["renderers"][key] = run_covray(a, key) if key.startswith("covray") else run_peer(a, key)
    an = analyse(a, doc["renderers"], ref_meta)
    stats = an.pop("stats")
    doc["covray_check"] = covray_check(a, doc["renderers"], an["ref_mean"], stats)
    doc["analysis"] = an
    doc["reference"] = ref_meta
    doc["machine"]["loadavg_end"] = loadavg()
    doc["versions"] = versions(a, doc)
    doc["total_wall_s"] = time.perf_counter() - t_start
    md = report(a, doc)
    for r in doc["renderers"].values():
        r["process"].pop("output", None)
    with open(os.path.join(a.out, "peers.json"), "w") as f:
        json.dump(doc, f, indent=1)
    with open(os.path.join(a.out, "peers.md"), "w") as f:
        f.write(md)
    print()
    print(md)
    print(f"wrote {os.path.join(a.out, 'peers.json')} and peers.md in {doc['total_wall_s']:.0f}s")


def versions(a, doc):
    import numpy
    import OpenImageIO

    v = {
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "openimageio": OpenImageIO.VERSION_STRING,
        "covray_git": git("rev-parse", "HEAD"),
        "covray_git_dirty": bool(git("status", "--porcelain")),
        "peers_scripts_sha256": sha256(
            [
                os.path.join(a.peers_dir, n)
                for n in ("checker_scene.py", "cycles_checker.py", "mitsuba_checker.py")
            ]
        ),
    }
    if os.path.exists(a.covray_bin):
        v["covray_bin_mtime"] = datetime.datetime.fromtimestamp(os.path.getmtime(a.covray_bin)).isoformat(
            timespec="seconds"
        )
    for r in doc["renderers"].values():
        info = r.get("info", {})
        if "blender" in info:
            v["blender"] = info["blender"]
        if "version" in info:
            v["mitsuba"], v["drjit"] = info["version"], info.get("drjit")
    return v


if __name__ == "__main__":
    main()
