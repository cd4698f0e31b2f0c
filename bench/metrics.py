"""Pure helpers of the benchmark harness: image error metrics, time-to-error interpolation
along a sweep, and Markdown tables. No renderer here, so tests/python/test_bench_harness.py
can check them in milliseconds.

Conventions: images are (H, W, 3) linear float arrays; a sweep is a list of dicts with at least
``seconds`` and the metric named by ``key`` (``rmse``, ``relmse``, ``flip``), in increasing time.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

REL_EPS = 1e-2  # relMSE denominator offset: (x - r)^2 / (r^2 + eps), as bench/cpt.py


def rmse(img: np.ndarray, ref: np.ndarray) -> float:
    """Root mean squared error over pixels and channels."""
    a, b = np.asarray(img, dtype=np.float64), np.asarray(ref, dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"rmse: image shape {a.shape} differs from the reference's {b.shape}")
    return float(np.sqrt(np.mean((a - b) ** 2)))


def relmse(img: np.ndarray, ref: np.ndarray, eps: float = REL_EPS) -> float:
    """Relative MSE: mean of (x - r)^2 / (r^2 + eps)."""
    a, b = np.asarray(img, dtype=np.float64), np.asarray(ref, dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"relmse: image shape {a.shape} differs from the reference's {b.shape}")
    return float(np.mean((a - b) ** 2 / (b**2 + eps)))


def flip(img: np.ndarray, ref: np.ndarray) -> tuple[float, np.ndarray]:
    """Mean HDR-FLIP (NVIDIA's flip-evaluator, PyPI ``flip-evaluator``) and its error map."""
    import flip_evaluator

    a = np.ascontiguousarray(np.clip(np.nan_to_num(img, nan=0.0, posinf=0.0), 0, None), dtype=np.float32)
    b = np.ascontiguousarray(np.clip(ref, 0, None), dtype=np.float32)
    err, mean, _ = flip_evaluator.evaluate(b, a, "HDR", applyMagma=False)
    return float(mean), np.asarray(err, dtype=np.float32).reshape(a.shape[:2])


def _loglog(points: Sequence[dict], key: str) -> tuple[np.ndarray, np.ndarray]:
    pts = [p for p in points if p.get(key) is not None and p[key] > 0 and p["seconds"] > 0]
    if not pts:
        raise ValueError(f"no sweep point has a positive {key!r} and time")
    pts = sorted(pts, key=lambda p: p["seconds"])
    return np.log([p["seconds"] for p in pts]), np.log([p[key] for p in pts])


def error_at_time(points: Sequence[dict], t: float, key: str = "rmse") -> tuple[float, bool]:
    """The error of a sweep at time `t`, log-log interpolated between its points; outside the
    sweep the nearest segment is extended (a single point: error ~ t^-1/2 for RMSE/FLIP-like
    metrics, t^-1 for MSE-like ones). Returns (error, extrapolated)."""
    ts, es = _loglog(points, key)
    lt = math.log(t)
    if len(ts) == 1:
        slope = -1.0 if key in ("mse", "relmse") else -0.5
        return float(math.exp(es[0] + slope * (lt - ts[0]))), True
    if ts[0] <= lt <= ts[-1]:
        return float(math.exp(np.interp(lt, ts, es))), False
    i = 0 if lt < ts[0] else len(ts) - 2
    slope = (es[i + 1] - es[i]) / (ts[i + 1] - ts[i]) if ts[i + 1] > ts[i] else 0.0
    return float(math.exp(es[i] + slope * (lt - ts[i]))), True


def time_to_error(
    points: Sequence[dict], target: float, key: str = "rmse", tail_slope: float | None = None
) -> tuple[float | None, bool]:
    """The time at which a sweep reaches error `target`: log-log interpolation between the two
    points around it (the first crossing in time), else the nearest segment extended when it
    decreases, or, with `tail_slope`, the nearest end point extended with that log-log slope
    (-1: error ∝ 1/t). Returns (seconds, or None when the sweep does not decrease there or the
    figure would lie beyond 100x its longest render; extrapolated)."""
    ts, es = _loglog(points, key)
    lg = math.log(target)
    for i in range(len(ts) - 1):
        lo, hi = sorted((es[i], es[i + 1]))
        if lo <= lg <= hi and es[i + 1] != es[i]:
            f = (lg - es[i]) / (es[i + 1] - es[i])
            return float(math.exp(ts[i] + f * (ts[i + 1] - ts[i]))), False
    if len(ts) == 1:
        slope = -1.0 if key in ("mse", "relmse") else -0.5
        return float(math.exp(ts[0] + (lg - es[0]) / slope)), True
    if tail_slope is not None:
        k = 0 if lg > es[0] else len(ts) - 1
        t = math.exp(ts[k] + (lg - es[k]) / tail_slope)
    else:
        i = 0 if lg > es[0] else len(ts) - 2
        de, dt = es[i + 1] - es[i], ts[i + 1] - ts[i]
        if de >= 0 or dt <= 0:
            return None, True
        t = math.exp(ts[i] + (lg - es[i]) * dt / de)
    # Beyond 100x the sweep's longest render the extrapolation says nothing: no figure.
    return (float(t), True) if t <= 100.0 * math.exp(ts[-1]) else (None, True)


def fmt(x: float | None, digits: int = 3, star: bool = False) -> str:
    """A number for a table: significant digits, '—' for missing, '*' for extrapolated."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    if x == 0:
        s = "0"
    elif abs(x) >= 1e4 or abs(x) < 1e-3:
        s = f"{x:.{digits - 1}e}"
    else:
        s = f"{x:.{digits}g}"
    return s + ("*" if star else "")


def md_table(header: Sequence[str], rows: Sequence[Sequence[object]], align: str | None = None) -> str:
    """A Markdown table; `align` is one character per column ('l' or 'r', default: first column
    left, the others right). Every row must have as many cells as the header."""
    n = len(header)
    align = align or ("l" + "r" * (n - 1))
    if len(align) != n:
        raise ValueError(f"md_table: {len(align)} alignments for {n} columns")
    lines = ["| " + " | ".join(str(h) for h in header) + " |"]
    lines.append("|" + "|".join("---" if a == "l" else "---:" for a in align) + "|")
    for k, r in enumerate(rows):
        if len(r) != n:
            raise ValueError(f"md_table: row {k} has {len(r)} cells, the header {n}")
        lines.append("| " + " | ".join(str(c) for c in r) + " |")
    return "\n".join(lines)


def equal_time_rows(sweeps: dict[str, list[dict]], base: str, key: str = "rmse") -> list[dict]:
    """For each point of every other integrator's sweep: `base`'s error at the same time and the
    ratio base/other (above 1: the other integrator is ahead at equal time)."""
    rows = []
    for name, pts in sweeps.items():
        if name == base or not pts or not sweeps.get(base):
            continue
        for p in pts:
            e_base, extra = error_at_time(sweeps[base], p["seconds"], key)
            rows.append(
                {
                    "integrator": name,
                    "spp": p["spp"],
                    "seconds": p["seconds"],
                    "error": p[key],
                    "base_error": e_base,
                    "ratio": e_base / p[key] if p[key] > 0 else None,
                    "extrapolated": extra,
                }
            )
    return rows


def equal_error_rows(sweeps: dict[str, list[dict]], target: float, key: str = "rmse") -> dict[str, dict]:
    """Time of every sweep to reach `target`."""
    out = {}
    for name, pts in sweeps.items():
        if not pts:
            continue
        t, extra = time_to_error(pts, target, key)
        out[name] = {"seconds": t, "extrapolated": extra}
    return out
