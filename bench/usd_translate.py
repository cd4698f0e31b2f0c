"""USD translation benchmark (not a test): a generated stage of 1,000 instanceable prims over 10
prototype meshes (1M unique triangles), and the same stage with every prim a separate copy.

    python bench/usd_translate.py [--instances 1000] [--prototypes 10] [--triangles 1000000]

Reports, for each variant: stage authoring, translation time (covray.usd.read_stage), peak
Python memory during translation (tracemalloc) and the process's peak RSS, Scene.from_dict +
build time, time to the first finished tile of a 1-spp render (time to first sample), and the
core's unique vs placed triangle counts. Instancing must not multiply memory: the instanced
variant's translation peak stays near one copy of the prototypes.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, Vt

import covray
from covray import usd


def grid(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An n x n quad grid (2 n^2 triangles) over [-1, 1]^2, as USD points/counts/indices."""
    xs = np.linspace(-1.0, 1.0, n + 1, dtype=np.float32)
    x, y = np.meshgrid(xs, xs)
    pts = np.stack([x, y, 0.1 * np.sin(4 * x) * np.cos(3 * y)], axis=-1).reshape(-1, 3)
    k = np.arange(n * n)
    v = (k // n) * (n + 1) + k % n
    idx = np.stack([v, v + 1, v + n + 2, v + n + 1], axis=-1).reshape(-1)
    return pts, np.full(n * n, 4, dtype=np.int32), idx.astype(np.int32)


def make_stage(path: Path, instances: int, prototypes: int, triangles: int, instanced: bool) -> float:
    t0 = time.perf_counter()
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, "Z")
    n = max(1, round((triangles / prototypes / 2) ** 0.5))
    pts, counts, idx = grid(n)
    for p in range(prototypes):
        m = UsdGeom.Mesh.Define(stage, f"/protos/p{p}/mesh")
        m.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts + np.float32(p * 0.01)))
        m.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(counts))
        m.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(idx))
        m.CreateSubdivisionSchemeAttr("none")
    stage.GetPrimAtPath("/protos").SetSpecifier(Sdf.SpecifierClass)
    side = int(np.ceil(instances**0.5))
    for i in range(instances):
        prim = stage.DefinePrim(f"/world/i{i}", "Xform")
        prim.GetReferences().AddInternalReference(f"/protos/p{i % prototypes}")
        prim.SetInstanceable(instanced)
        UsdGeom.XformCommonAPI(prim).SetTranslate(Gf.Vec3d(2.5 * (i % side), 2.5 * (i // side), 0))
    cam = UsdGeom.Camera.Define(stage, "/cam")
    UsdGeom.XformCommonAPI(cam).SetTranslate(Gf.Vec3d(side * 1.25, side * 1.25, side * 3.0))
    UsdLux.DomeLight.Define(stage, "/dome")
    stage.Save()
    return time.perf_counter() - t0


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run(path: Path) -> dict[str, float]:
    tracemalloc.start()
    t0 = time.perf_counter()
    tr = usd.read_stage(path, resolution=(256, 256), spp=1)
    translate = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    t1 = time.perf_counter()
    scene = covray.Scene.from_dict(tr.desc)
    build = time.perf_counter() - t1
    t2 = time.perf_counter()
    session = covray.RenderSession(scene, spp=1, threads=0)
    while session.poll() == 0.0 and not session.done:
        time.sleep(0.001)
    first = time.perf_counter() - t2
    session.wait()
    total = time.perf_counter() - t2
    return {
        "translate_s": translate,
        "translate_peak_python_mb": peak / 2**20,
        "scene_build_s": build,
        "time_to_first_tile_s": first,
        "render_1spp_s": total,
        "meshes": tr.stats["meshes"],
        "instances": tr.stats["instances"],
        "unique_triangles": scene.stats["unique_triangles"],
        "placed_triangles": scene.stats["placed_triangles"],
        "process_peak_rss_mb": peak_rss_mb(),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", type=int, default=1000)
    ap.add_argument("--prototypes", type=int, default=10)
    ap.add_argument("--triangles", type=int, default=1_000_000, help="unique triangles over all prototypes")
    ap.add_argument("--copies", action="store_true", help="also run the non-instanced variant")
    a = ap.parse_args()
    out = {}
    with tempfile.TemporaryDirectory() as d:
        for instanced in (True, False) if a.copies else (True,):
            path = Path(d) / f"bench_{'inst' if instanced else 'copies'}.usdc"
            author = make_stage(path, a.instances, a.prototypes, a.triangles, instanced)
            r = run(path)
            r["author_s"] = author
            r["stage_mb"] = path.stat().st_size / 2**20
            out["instanced" if instanced else "copies"] = r
    json.dump(out, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
