"""Frames and sample chunks on a Dask LocalCluster of two worker processes on 127.0.0.1
(covray.cluster): frames equal single-process renders, a chunked frame equals the unchunked one
in every layer, a killed worker loses nothing, a frame that fails on every try is reported
while the others are written, --resume skips what is on disk, textures load once per worker.

The references are covray's own single-process renders: what is tested is that distribution
changes nothing (the renderer itself is validated against analytic answers and peers elsewhere).
"""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from pxr import Sdf, UsdGeom, UsdShade

import covray
from covray import cluster
from usd_helpers import dome, new_stage, quad_mesh, top_down_camera

distributed = pytest.importorskip("distributed", reason="the cluster extra: pip install '.[cluster]'")

RES = (24, 16)

# Dask's own sockets and event loops are closed on its schedule, not the test's: its resource
# warnings say nothing about covray (the suite turns every other warning into an error).
pytestmark = [
    pytest.mark.filterwarnings("ignore::ResourceWarning"),
    pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning"),
    pytest.mark.filterwarnings("ignore:Port .* is already in use:UserWarning"),
]


def read_exr(path: Path) -> dict[str, np.ndarray]:
    """Every channel of an EXR by name."""
    inp = oiio.ImageInput.open(str(path))
    assert inp, oiio.geterror()
    spec = inp.spec()
    px = inp.read_image(0, 0, 0, spec.nchannels, "float")
    inp.close()
    return {name: px[..., i] for i, name in enumerate(spec.channelnames)}


def textured_stage(folder: Path, frames: int = 4) -> Path:
    """A checker-textured floor under a dome, seen by a camera turning over `frames` frames."""
    tex = folder / "checker.png"
    checks = (np.indices((32, 32)).sum(axis=0) // 4 % 2).astype(np.float32)
    rgb = np.stack([checks * 0.8 + 0.1, checks * 0.3 + 0.2, 0.9 - checks * 0.7], axis=-1)
    out = oiio.ImageOutput.create(str(tex))
    out.open(str(tex), oiio.ImageSpec(32, 32, 3, "uint8"))
    out.write_image(rgb)
    out.close()
    s = new_stage(path=str(folder / "shot.usda"))
    m = quad_mesh(s, "/floor", half=2.0)
    UsdGeom.PrimvarsAPI(m).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, "vertex").Set(
        [(0, 0), (4, 0), (4, 4), (0, 4)]
    )
    mat = UsdShade.Material.Define(s, "/mat")
    sh = UsdShade.Shader.Define(s, "/mat/pbs")
    sh.CreateIdAttr("UsdPreviewSurface")
    rd = UsdShade.Shader.Define(s, "/mat/uv")
    rd.CreateIdAttr("UsdPrimvarReader_float2")
    rd.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
    t = UsdShade.Shader.Define(s, "/mat/tex")
    t.CreateIdAttr("UsdUVTexture")
    t.CreateInput("file", Sdf.ValueTypeNames.Asset).Set("checker.png")
    t.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(rd.ConnectableAPI(), "result")
    sh.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(t.ConnectableAPI(), "rgb")
    mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
    UsdShade.MaterialBindingAPI.Apply(m.GetPrim()).Bind(mat)
    dome(s, 1.0)
    cam = top_down_camera(s, height=1.5)
    op = UsdGeom.Xformable(cam).AddRotateZOp()
    op.Set(0.0, 1)
    op.Set(30.0 * (frames - 1), frames)
    s.SetStartTimeCode(1)
    s.SetEndTimeCode(frames)
    s.Save()
    return folder / "shot.usda"


@pytest.fixture(scope="module")
def client():
    lc = cluster.local_cluster(2)
    c = distributed.Client(lc)
    yield c
    c.close()
    lc.close()


def assert_same_layers(a: Path, b: Path, rtol: float = 0.0, atol: float = 0.0) -> None:
    ea, eb = read_exr(a), read_exr(b)
    assert sorted(ea) == sorted(eb)
    for name in ea:
        np.testing.assert_allclose(ea[name], eb[name], rtol=rtol, atol=atol, err_msg=f"{a.name} {name}")


def test_four_frames_on_two_workers_equal_four_single_process_renders(client, tmp_path):
    stage = textured_stage(tmp_path)
    loads_before = client.run(lambda: covray.texture_cache()["loads"])
    kw = dict(frames="1:4", resolution=RES, spp=8, integrator="cpt", threads=1)
    reports = covray.render_stage(stage, str(tmp_path / "c.####.exr"), client=client, **kw)
    assert [r.frame for r in reports] == [1.0, 2.0, 3.0, 4.0]
    assert all(r.error is None and not r.skipped for r in reports), reports
    single = covray.render_stage(stage, str(tmp_path / "s.####.exr"), **kw)
    assert all(r.error is None for r in single)
    for f in (1, 2, 3, 4):
        # Bit for bit: the same sampler, whichever process or thread count.
        assert_same_layers(tmp_path / f"c.{f:04d}.exr", tmp_path / f"s.{f:04d}.exr")
    names = read_exr(tmp_path / "c.0001.exr")
    assert "footprint0.major" in names or any(n.startswith("footprint0") for n in names)
    # The frames differ (the camera turns), so equality is not of four copies of one image.
    assert not np.array_equal(read_exr(tmp_path / "c.0001.exr")["R"], read_exr(tmp_path / "c.0004.exr")["R"])
    # Textures load once per worker process: one texture, at most one load on each worker.
    loads_after = client.run(lambda: covray.texture_cache()["loads"])
    for w, n in loads_after.items():
        assert n - loads_before.get(w, 0) <= 1, (w, loads_before, loads_after)
    assert sum(r.textures_cached for r in reports) >= 2  # 4 frames, 2 workers, 1 texture


@pytest.mark.parametrize("integrator", ["cpt", "cbdpt"])
def test_a_four_chunk_frame_equals_the_one_chunk_frame_in_every_layer(client, tmp_path, integrator):
    stage = textured_stage(tmp_path, frames=1)
    kw = dict(resolution=RES, spp=8, integrator=integrator, threads=1, seed=3)
    one = covray.render_stage(stage, str(tmp_path / "one.exr"), client=client, **kw)
    four = covray.render_stage(stage, str(tmp_path / "four.exr"), client=client, chunks=4, **kw)
    assert one[0].error is None, one
    assert four[0].error is None, four
    assert (one[0].chunks, four[0].chunks) == (1, 4)
    assert four[0].samples == one[0].samples == RES[0] * RES[1] * 8
    # Up to the order of the f64 sums (then rounded to f32): a relative 1e-6 at most.
    assert_same_layers(tmp_path / "one.exr", tmp_path / "four.exr", rtol=1e-6, atol=1e-12)
    ch = read_exr(tmp_path / "four.exr")
    assert any(n.startswith("variance") for n in ch)
    assert any(n.startswith("footprint") for n in ch)
    # The comparison can tell frames apart: 2 samples of the same sampler are not the 8.
    part = covray.render_stage(stage, str(tmp_path / "part.exr"), client=client, **{**kw, "spp": 2})
    assert part[0].error is None
    assert not np.allclose(read_exr(tmp_path / "part.exr")["R"], ch["R"])


def test_a_worker_killed_mid_render_loses_nothing(tmp_path):
    stage = textured_stage(tmp_path)
    # About a second a frame on one thread, so that a kill 0.4 s into a task lands mid-render.
    kw = dict(frames="1:4", resolution=(64, 48), spp=384, integrator="cpt", threads=1)
    lc = cluster.local_cluster(2)
    c = distributed.Client(lc)
    try:
        pids = c.run(os.getpid)
        out: dict[str, object] = {}

        def job() -> None:
            out["reports"] = covray.render_stage(stage, str(tmp_path / "k.####.exr"), client=c, **kw)

        th = threading.Thread(target=job)
        th.start()
        killed = None
        deadline = time.monotonic() + 60
        while killed is None and time.monotonic() < deadline:
            busy = {w: ks for w, ks in c.processing().items() if any("covray-frame" in str(k) for k in ks)}
            if busy:
                time.sleep(0.4)  # into the render
                w = next(iter(busy))
                os.kill(pids[w], signal.SIGKILL)
                killed = w
            time.sleep(0.05)
        th.join(timeout=300)
        assert killed is not None, "no frame task was seen running"
        assert not th.is_alive()
        # The worker did die (its nanny started a new one, at another address).
        assert killed not in c.scheduler_info()["workers"]
    finally:
        c.close()
        lc.close()
    reports = out["reports"]
    assert all(r.error is None for r in reports), reports  # type: ignore[union-attr]
    ref = covray.render_stage(stage, str(tmp_path / "r.####.exr"), **{**kw, "threads": 2})
    assert all(r.error is None for r in ref)
    for f in (1, 2, 3, 4):
        assert_same_layers(tmp_path / f"k.{f:04d}.exr", tmp_path / f"r.{f:04d}.exr")


def test_a_frame_failing_on_every_try_is_reported_and_the_others_are_written(tmp_path):
    stage = textured_stage(tmp_path, frames=3)
    (tmp_path / "x.0002.exr").mkdir()  # frame 2 cannot be written: a folder holds its name
    r = subprocess.run(
        [sys.executable, "-m", "covray", "render", str(stage), "--frames", "1:3",
         "-o", str(tmp_path / "x.####.exr"), "--res", "16", "12", "--spp", "2",
         "--cluster", "local:2", "--retries", "1"],
        capture_output=True, text=True, timeout=180, check=False,
    )  # fmt: skip
    assert r.returncode == 1, r.stderr
    assert "error: frame 2:" in r.stderr, r.stderr
    assert "1 of 3 frame(s) failed" in r.stderr, r.stderr
    assert (tmp_path / "x.0001.exr").is_file()
    assert (tmp_path / "x.0003.exr").is_file()
    # Atomic writes: nothing half-written or temporary is left behind.
    assert sorted(p.name for p in tmp_path.iterdir() if "tmp" in p.name) == []


def test_resume_skips_frames_on_disk_and_redoes_partial_ones(tmp_path):
    stage = textured_stage(tmp_path, frames=3)
    kw = dict(frames="1:3", resolution=(16, 12), spp=2)
    first = covray.render_stage(stage, str(tmp_path / "f.####.exr"), **kw)
    assert all(r.error is None for r in first)
    stamp = {f: (tmp_path / f"f.{f:04d}.exr").stat().st_mtime_ns for f in (1, 3)}
    (tmp_path / "f.0002.exr").write_bytes(b"not an EXR: a copy cut short")
    again = covray.render_stage(stage, str(tmp_path / "f.####.exr"), resume=True, **kw)
    assert [r.skipped for r in again] == [True, False, True]
    assert {f: (tmp_path / f"f.{f:04d}.exr").stat().st_mtime_ns for f in (1, 3)} == stamp
    assert cluster_exr_ok(tmp_path / "f.0002.exr")


def cluster_exr_ok(p: Path) -> bool:
    return "R" in read_exr(p)


def test_a_cancelled_run_stops_the_renders_already_running_on_workers(client, tmp_path):
    """A client that stops (Ctrl-C; here its progress callback raising) cancels its queued
    tasks, and the renders already running on workers stop at their next poll instead of
    running on and writing their frames afterwards."""
    stage = textured_stage(tmp_path, frames=2)

    def progress(f: float) -> None:
        if f > 0:
            raise KeyboardInterrupt

    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        covray.render_stage(stage, str(tmp_path / "c.####.exr"), frames="1:2", resolution=(96, 64), spp=160,
                            integrator="cpt", threads=1, client=client, progress=progress)  # fmt: skip
    assert time.monotonic() - t0 < 30
    time.sleep(6.0)  # a frame takes ~3 s: were it not stopped, it would be written by now
    assert sorted(p.name for p in tmp_path.glob("c.*")) == []


def test_an_exception_of_the_progress_callback_stops_the_run(tmp_path):
    stage = textured_stage(tmp_path, frames=3)
    calls = []

    def progress(f: float) -> None:
        calls.append(f)
        if f > 0:
            raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        covray.render_stage(stage, str(tmp_path / "p.####.exr"), frames="1:3", resolution=(16, 12), spp=64,
                            progress=progress)  # fmt: skip
    assert not (tmp_path / "p.0003.exr").exists()


def test_chunk_ranges_cover_the_samples_once():
    for spp in (1, 2, 7, 64):
        for k in (1, 3, 4, 100):
            r = cluster.chunk_ranges(spp, k)
            assert sum(c for _, c in r) == spp
            assert all(c > 0 for _, c in r)
            assert r[0][0] == 0
            assert all(a0 + c0 == a1 for (a0, c0), (a1, _) in itertools.pairwise(r))


def test_cluster_specs_that_do_not_parse_are_errors():
    for bad in ("local:x", "local:0", "k8s"):
        with pytest.raises(cluster.CliError, match="--cluster"):
            cluster.connect(bad)


def test_more_chunks_than_samples_still_give_the_frame(tmp_path):
    stage = textured_stage(tmp_path, frames=1)
    kw = dict(resolution=(16, 12), spp=3, integrator="cpt")
    a = covray.render_stage(stage, str(tmp_path / "a.exr"), chunks=7, **kw)
    b = covray.render_stage(stage, str(tmp_path / "b.exr"), **kw)
    assert a[0].error is None, a
    assert b[0].error is None, b
    assert a[0].chunks == 3  # one chunk a sample; the other four have none
    assert_same_layers(tmp_path / "a.exr", tmp_path / "b.exr", rtol=1e-6, atol=1e-12)
    # In this process the texture cache was on for the run only.
    assert covray.texture_cache()["max_bytes"] == 0
