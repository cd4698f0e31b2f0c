"""The benchmark harness's pure helpers (bench/metrics.py, bench/stage_io.py, bench/report.py):
metrics (FLIP included), time-to-error interpolation, Markdown tables, the plots, the `auto`
row, and one scene's USD stage round trip. matplotlib and flip-evaluator come from the bench
extra that scripts/test.sh installs."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench"
sys.path.insert(0, str(BENCH))

import bench_scenes  # noqa: E402
import block_world  # noqa: E402
import metrics  # noqa: E402
import report  # noqa: E402
import stage_io  # noqa: E402


def _checker(n: int = 64, cell: int = 8) -> np.ndarray:
    y, x = np.mgrid[0:n, 0:n]
    c = np.where(((x // cell) + (y // cell)) % 2 == 0, 0.8, 0.05)
    return np.repeat(c[..., None], 3, axis=2) * np.array([1.0, 0.9, 0.7])


def test_rmse_and_relmse() -> None:
    ref = np.full((4, 4, 3), 0.5)
    img = ref.copy()
    img[0, 0, 0] = 1.5  # one value off by 1 among 48
    assert metrics.rmse(img, ref) == pytest.approx(math.sqrt(1 / 48))
    assert metrics.relmse(img, ref) == pytest.approx(1 / 48 / (0.25 + metrics.REL_EPS))
    assert metrics.rmse(ref, ref) == 0.0
    with pytest.raises(ValueError, match="shape"):
        metrics.rmse(img[:2], ref)


def _sweep(c: float, slope: float) -> list[dict]:
    # error = c * t^slope at t = 1, 2, 4, 8
    return [{"spp": 4 * 2**k, "seconds": 2.0**k, "rmse": c * 2.0 ** (k * slope)} for k in range(4)]


def test_time_to_error_interpolates_and_extrapolates() -> None:
    pts = _sweep(0.4, -0.5)
    t, extra = metrics.time_to_error(pts, 0.4 * 3.0**-0.5)  # reached at t = 3, inside the sweep
    assert not extra
    assert t == pytest.approx(3.0, rel=1e-9)
    t, extra = metrics.time_to_error(pts, 0.4 * 16.0**-0.5)  # beyond: the last segment's 1/sqrt(t) law
    assert extra
    assert t == pytest.approx(16.0, rel=1e-9)
    flat = [{"spp": 1, "seconds": 1.0, "rmse": 0.1}, {"spp": 2, "seconds": 2.0, "rmse": 0.1}]
    assert metrics.time_to_error(flat, 0.01)[0] is None  # no decrease: no figure
    assert metrics.time_to_error(pts, 1e-9)[0] is None  # far beyond 100x the sweep
    # With a tail law, the nearest end point is extended with it, not the nearest segment:
    # MSE ∝ 1/t from (8, 0.4/sqrt(8)) and from (1, 0.4).
    t, extra = metrics.time_to_error(pts, 0.1, tail_slope=-1.0)
    assert extra
    assert t == pytest.approx(8.0 * 0.4 * 8.0**-0.5 / 0.1, rel=1e-9)
    t, _ = metrics.time_to_error(pts, 0.8, tail_slope=-1.0)
    assert t == pytest.approx(0.5, rel=1e-9)
    assert metrics.time_to_error(pts, 1e-9, tail_slope=-1.0)[0] is None


def test_error_at_time_and_equal_time_rows() -> None:
    pt = _sweep(0.4, -0.5)
    cpt = _sweep(0.2, -0.5)
    e, extra = metrics.error_at_time(pt, 2.0**1.5)
    assert not extra
    assert e == pytest.approx(0.4 * 2.0**-0.75)
    rows = metrics.equal_time_rows({"pt": pt, "cpt": cpt}, "pt")
    assert len(rows) == 4
    assert all(r["ratio"] == pytest.approx(2.0) for r in rows)  # cpt is 2x lower at equal time
    ee = metrics.equal_error_rows({"pt": pt, "cpt": cpt}, 0.2)
    assert ee["pt"]["seconds"] == pytest.approx(4.0)
    assert ee["cpt"]["seconds"] == pytest.approx(1.0)


def test_md_table_and_fmt() -> None:
    s = metrics.md_table(["a", "b"], [["x", metrics.fmt(0.123456)], ["y", metrics.fmt(None)]])
    assert s.splitlines() == ["| a | b |", "|---|---:|", "| x | 0.123 |", "| y | — |"]
    assert metrics.fmt(2.5, star=True) == "2.5*"
    assert metrics.fmt(1.5e-5) == "1.50e-05"
    with pytest.raises(ValueError, match="row 0"):
        metrics.md_table(["a", "b"], [["only one"]])


def test_stage_round_trip_keeps_counts(tmp_path: Path) -> None:
    src = bench_scenes.caustic(32)
    stage = stage_io.write_stage(src, tmp_path, "caustic")
    desc, unexpected = stage_io.read_stage(stage, 32)
    assert unexpected == []
    assert stage_io.counts(desc) == stage_io.counts(src)
    glass = [m for m in desc["materials"] if m["bsdf"]["type"] == "dielectric"]
    assert len(glass) == 1  # restored from the stage's bench:bsdf customData
    assert desc["integrator"]["max_depth"] == src["integrator"]["max_depth"]
    assert (tmp_path / "caustic_floor_tex.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_flip_is_zero_for_identical_images_and_positive_for_shifted_or_noisy_ones() -> None:
    ref = _checker()
    mean, fmap = metrics.flip(ref, ref)
    assert fmap.shape == ref.shape[:2]
    assert mean == pytest.approx(0.0, abs=1e-6)
    shifted, _ = metrics.flip(np.roll(ref, 4, axis=1), ref)  # half a checker cell
    rng = np.random.default_rng(7)
    noisy, nmap = metrics.flip(ref * rng.exponential(1.0, ref.shape), ref)  # 1-spp-like noise
    assert shifted > 0.3
    assert noisy > 0.2
    assert float(nmap.max()) <= 1.0
    assert float(nmap.min()) >= 0.0
    # the metric orders errors: mild noise scores below strong noise
    mild, _ = metrics.flip(ref * rng.normal(1.0, 0.02, ref.shape), ref)
    assert 0.0 < mild < 0.05 < noisy


def test_plots_are_written(tmp_path: Path) -> None:
    pt = _sweep(0.4, -0.5)
    cpt = _sweep(0.2, -0.5)
    for k, p in enumerate(pt + cpt):
        p["flip"] = p["rmse"] / 2
        p["spp"] = 4 * 2 ** (k % 4)
    r = {"sweeps": {"pt": pt, "cpt": cpt}}
    peers = {"cycles": {"points": [dict(p) for p in pt]}, "mitsuba_llvm": {"error": "not run"}}
    name = report.plot_curves("synthetic", r, peers, tmp_path)
    png = tmp_path / name
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 5000  # axes, two curves, a legend
    ref = _checker(32, 4)
    img_dir = tmp_path / "img"
    img_dir.mkdir()
    for integ, pts in r["sweeps"].items():
        for p in pts:
            np.save(img_dir / f"synthetic_{integ}_{p['spp']}.npy", ref.astype(np.float32))
            np.save(img_dir / f"synthetic_{integ}_{p['spp']}_flip.npy", np.zeros((32, 32), np.float32))
    crops = report.plot_crops("synthetic", r | {"_ref": ref}, tmp_path, tmp_path, quick=True)
    assert crops is not None
    assert (tmp_path / crops).stat().st_size > 5000


def test_auto_row_against_the_best_fixed_integrator() -> None:
    sweeps = {"auto": [{"integrator": "cpt", "integrator_reason": "auto chose cpt: textures"}]}
    ee = {
        "pt": {"seconds": 2.0, "extrapolated": False},
        "cpt": {"seconds": 1.0, "extrapolated": False},
        "bdpt": {"seconds": None, "extrapolated": False},
        "auto": {"seconds": 1.05, "extrapolated": False},
    }
    row = report.auto_row(sweeps, ee)
    assert (row["chosen"], row["best_fixed"]) == ("cpt", "cpt")
    assert row["ratio"] == pytest.approx(1.05)
    assert row["meets_bar"] is True
    ee["auto"]["seconds"] = 1.5  # as slow as a wrong choice
    assert report.auto_row(sweeps, ee)["meets_bar"] is False
    ee["bdpt"] = {"seconds": 1e-4, "extrapolated": True}  # far below its sweep: not the best
    assert report.auto_row(sweeps, ee)["best_fixed"] == "cpt"


def test_block_world_is_read_with_its_textures_and_cutouts(tmp_path) -> None:
    """BLOCK WORLD (bench/textured_assets.py's default stage) reads back through covray.usd:
    every mesh bound to its material, three 16x16 maps each, the plants cut out by alpha."""
    from covray.usd import read_stage

    stage = block_world.write_block_world(tmp_path, blocks=3, seed=2)
    t = read_stage(stage, resolution=(32, 24))
    d = t.desc
    assert len(d["meshes"]) == 1 + 3 + 6
    assert len(d["textures"]) == 3 * (1 + 3 + 6)
    cutouts = [m for m in d["materials"] if "opacity" in m]
    assert len(cutouts) == 6
    assert all(m.get("opacity_threshold") == 0.5 for m in cutouts)
    assert [lt["type"] for lt in d["lights"]] == ["distant"]
    assert d["lights"][0]["irradiance"] == pytest.approx([3.0] * 3)
