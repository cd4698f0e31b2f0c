"""The benchmark harness's pure helpers (bench/metrics.py, bench/stage_io.py): metrics,
time-to-error interpolation, Markdown tables, and one scene's USD stage round trip."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench"
sys.path.insert(0, str(BENCH))

import bench_scenes  # noqa: E402
import metrics  # noqa: E402
import stage_io  # noqa: E402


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
