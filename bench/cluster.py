"""Throughput of frames on a Dask LocalCluster against one process, side by side in one run, and
the cost of splitting frames into sample chunks and merging them.

    pip install ".[usd,cluster]"
    python bench/cluster.py [--stage scenes/demo.usda] [--frames 8] [--res 320 180] [--spp 16]
        [--workers 2] [--chunks 4] [--integrator cpt] [--repeats 2] [--out bench/out/cluster]

Three ways to render the same frames, interleaved `--repeats` times (the best wall time of each
counts):
- **one process** with as many render threads as workers (`covray.render_stage`, no client);
- **N workers** of one render thread each (a LocalCluster on 127.0.0.1), a task per frame;
- **N workers, K chunks**: every frame split into K sample chunks and merged by a last task.
Wall time covers translation, scene builds, rendering and writing the EXRs: what a user waits
for. The merge cost is the merge tasks' own time (adding the sums and developing the layers)
against the chunks' rendering time, and the bytes a chunk ships.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from pathlib import Path

import covray

REPO = Path(__file__).resolve().parents[1]


def timed(fn):  # type: ignore[no-untyped-def]
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stage", default=str(REPO / "scenes" / "demo.usda"))
    ap.add_argument("--frames", type=int, default=8)
    ap.add_argument("--res", type=int, nargs=2, default=[320, 180])
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--chunks", type=int, default=4)
    ap.add_argument("--integrator", default="cpt")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", default=str(REPO / "bench" / "out" / "cluster"))
    a = ap.parse_args()
    from distributed import Client

    from covray.cluster import local_cluster

    out = Path(a.out)
    frames = f"1:{a.frames}"
    kw = dict(frames=frames, resolution=tuple(a.res), spp=a.spp, integrator=a.integrator)
    cluster = local_cluster(a.workers)
    client = Client(cluster)
    runs: dict[str, list[float]] = {"single": [], "workers": [], "chunks": []}
    merge: list[float] = []
    chunk_render: list[float] = []
    try:
        for rep in range(a.repeats):
            for name in runs:
                folder = out / f"{name}-{rep}"
                shutil.rmtree(folder, ignore_errors=True)
                target = str(folder / "f.####.exr")
                if name == "single":
                    t, reports = timed(
                        lambda t=target: covray.render_stage(a.stage, t, threads=a.workers, **kw)
                    )
                elif name == "workers":
                    t, reports = timed(
                        lambda t=target: covray.render_stage(a.stage, t, client=client, threads=1, **kw)
                    )
                else:
                    t, reports = timed(
                        lambda t=target: covray.render_stage(
                            a.stage, t, client=client, threads=1, chunks=a.chunks, **kw
                        )
                    )
                    merge.extend(r.merge_seconds for r in reports)
                    chunk_render.extend(r.seconds for r in reports)
                bad = [r for r in reports if r.error]
                if bad:
                    raise SystemExit(f"{name}: {bad[0].error}")
                runs[name].append(t)
                print(f"{name:8s} repeat {rep}: {t:.2f}s for {a.frames} frames", flush=True)
        from covray import usd

        tr = usd.read_stage(a.stage, resolution=tuple(a.res), spp=a.spp, integrator=a.integrator)
        scene = covray.Scene.from_dict(tr.desc)
        part = covray.render(scene, spp=a.spp, threads=2, samples=(0, max(1, a.spp // a.chunks)))
        chunk_bytes = len(part.to_bytes())
    finally:
        client.close()
        cluster.close()
    best = {k: min(v) for k, v in runs.items()}
    result = {
        "command": " ".join(["python", "bench/cluster.py", *sys.argv[1:]]),
        "stage": os.path.relpath(a.stage, REPO),
        "cpus": os.cpu_count(),
        "best_seconds": best,
        "workers_vs_single": best["single"] / best["workers"],
        "chunks_vs_single": best["single"] / best["chunks"],
        "merge_ms_per_frame": 1e3 * sum(merge) / max(len(merge), 1),
        "merge_share_of_render": sum(merge) / max(sum(chunk_render), 1e-9),
        "chunk_bytes": chunk_bytes,
    }
    out.mkdir(parents=True, exist_ok=True)
    (out / "cluster.json").write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
