"""What a worker runs: a whole frame, or one sample chunk of a frame and the merge of a frame's
chunks. The same functions run in the calling process when there is no cluster.

A worker keeps the stage it last opened (until one of its layer files changes) and the scene it
last built (chunks of one frame on one worker share it, within one run), and turns on covray's
texture cache, so frame after frame of one stage decodes each unchanged texture once per
process.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import itertools
import os
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import covray
from covray import _jobs
from covray._jobs import CliError

PROGRESS_TOPIC = "covray-progress"
# How often a running render reports its samples (seconds).
REPORT_EVERY = 0.5


class FrameError(RuntimeError):
    """A frame task's failure, as its message only: whatever a task raises reaches the client as
    this (some exceptions of native code do not pickle)."""


def _plain_errors(fn: Callable[..., Any]) -> Callable[..., Any]:
    @functools.wraps(fn)
    def run(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except FrameError:
            raise
        except Exception as e:
            raise FrameError(str(e) or type(e).__name__) from None

    return run


@dataclass(frozen=True)
class FrameSpec:
    """One frame, as the client describes it to a worker (everything in it pickles)."""

    source: str
    frame: float | None
    n_frames: int
    args: argparse.Namespace
    output: str
    texture_cache_bytes: int = 2 << 30
    # The run this frame belongs to: its cancel event, and a scene built in an earlier run is
    # never reused (files may have changed between runs of a long-lived worker).
    run_id: str = ""

    @property
    def label(self) -> str:
        return f"frame {self.frame:g}" if self.frame is not None else Path(self.source).name


@dataclass
class FrameReport:
    """What happened to one frame."""

    frame: float | None
    output: str
    samples: int = 0
    seconds: float = 0.0
    chunks: int = 1
    merge_seconds: float = 0.0
    warnings: list[str] = field(default_factory=list)
    missing: bool = False
    skipped: bool = False
    error: str | None = None
    host: str = ""
    textures_loaded: int = 0
    textures_cached: int = 0


# ---- per-process state ---------------------------------------------------------------------

_lock = threading.Lock()
_stage: tuple[Any, Any] | None = None
_scene: tuple[Any, Any, Any] | None = None


def _stamp(path: str) -> tuple[str, int, int]:
    st = os.stat(path)
    return (os.path.abspath(path), st.st_size, st.st_mtime_ns)


def _layer_stamps(stage: Any) -> tuple[Any, ...]:
    """Size and mtime of every layer file the stage uses (root, sublayers, references)."""
    out = []
    for layer in stage.GetUsedLayers():
        p = layer.realPath
        if p and os.path.isfile(p):
            out.append(_stamp(p))
    return tuple(sorted(out))


def _open_stage(path: str) -> Any:
    """The stage at `path`, opened again when any of its layer files changed."""
    global _stage
    key = os.path.abspath(path)
    if _stage is not None and _stage[0][0] == key and _stage[0][1] == _layer_stamps(_stage[1]):
        return _stage[1]
    stage = _jobs.open_usd(Path(path))
    _stage = ((key, _layer_stamps(stage)), stage)
    return stage


def _prepare(spec: FrameSpec) -> tuple[Any, Any, list[str]]:
    """The frame's job and scene (cached for the next chunk of the same frame) and warnings."""
    global _scene
    covray.texture_cache(spec.texture_cache_bytes)
    a = spec.args
    key = (spec.run_id, _stamp(spec.source), spec.frame, a.camera, a.settings, a.res, a.spp, a.seed)
    key += (a.integrator, a.aov)
    if _scene is not None and _scene[0] == key:
        job, scene = _scene[1], _scene[2]
    else:
        _scene = None  # release the previous frame's scene before building the next
        src = Path(spec.source)
        if _jobs.is_usd(src):
            job = _jobs.usd_job(a, src, _open_stage(spec.source), spec.frame, spec.n_frames)
        else:
            job = _jobs.json_job(a, src)
            assert job.desc is not None
            _jobs.resolve_json_paths(job.desc, src.parent)
        assert job.desc is not None
        scene = _jobs.build_scene(job.desc, spec.source)
        _scene = (key, job, scene)
    job.output = Path(spec.output)
    warnings = list(job.summary_lines) + list(scene.warnings)
    if a.strict and warnings:
        raise CliError(f"{spec.source}: {spec.label}: --strict: " + "; ".join(warnings))
    return job, scene, warnings


def _reporter(task: str) -> Callable[[int], None]:
    """Sends `samples done` of this task to the client (a Dask event); nothing off a worker."""
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):
        return lambda _n: None
    return lambda n: worker.log_event(PROGRESS_TOPIC, {"task": task, "samples": n})


CANCEL_EVENT = "covray-cancel-{}"


def _cancel_check(run_id: str) -> Callable[[], bool]:
    """True once the client cancelled run `run_id` (a Dask event); never off a worker."""
    try:
        from distributed import Event, get_worker

        get_worker()
    except (ImportError, ValueError):
        return lambda: False
    if not run_id:
        return lambda: False
    event = Event(CANCEL_EVENT.format(run_id))
    return lambda: bool(event.is_set())


def _render(
    scene: Any,
    args: argparse.Namespace,
    samples: tuple[int, int] | None,
    report: Callable[[int], None],
    cancelled: Callable[[], bool] = lambda: False,
) -> Any:
    session = covray.RenderSession(
        scene, spp=None, threads=args.threads or 0, seed=None, **({"samples": samples} if samples else {})
    )
    # Samples this render takes (the crop window, if any, takes fewer: progress only).
    total = scene.width * scene.height * (samples[1] if samples else scene.spp)
    while True:
        try:
            result = session.wait(timeout=REPORT_EVERY)
            break
        except TimeoutError:
            if cancelled():
                session.cancel()
            report(int(session.poll() * total))
        except BaseException:
            session.cancel()  # Ctrl-C here, or a progress callback that raised
            raise
    if result.stats.get("cancelled"):
        raise CliError("the render was cancelled")
    report(int(result.stats["samples"]))
    return result


def _report(spec: FrameSpec, job: Any, scene: Any, warnings: list[str]) -> FrameReport:
    st = scene.stats
    return FrameReport(
        frame=spec.frame,
        output=spec.output,
        warnings=warnings,
        missing=job.missing,
        host=socket.gethostname(),
        textures_loaded=int(st.get("textures_loaded", 0)),
        textures_cached=int(st.get("textures_cached", 0)),
    )


def _write(spec: FrameSpec, job: Any, result: Any, out: FrameReport) -> FrameReport:
    """Writes the frame's files and completes its report with what they hold."""
    out.warnings += _jobs.write_outputs(result, job, spec.args)
    out.samples, out.seconds = int(result.stats["samples"]), float(result.stats["seconds"])
    return out


@_plain_errors
def render_frame(spec: FrameSpec, task: str = "", report: Callable[[int], None] | None = None) -> FrameReport:
    """Renders and writes one whole frame."""
    with _lock:
        job, scene, warnings = _prepare(spec)
        result = _render(scene, spec.args, None, report or _reporter(task), _cancel_check(spec.run_id))
        return _write(spec, job, result, _report(spec, job, scene, warnings))


@_plain_errors
def render_chunk(
    spec: FrameSpec, k: int, chunks: int, task: str = "", report: Callable[[int], None] | None = None
) -> tuple[Any, FrameReport, Any]:
    """Renders chunk `k` of `chunks` of a frame: its share of the sample indices of the frame's
    spp (`chunk_ranges`). Returns the result with its sums, the frame's report so far, and its
    job without the scene (what the merge needs to write the frame)."""
    with _lock:
        job, scene, warnings = _prepare(spec)
        ranges = chunk_ranges(int(scene.spp), chunks)
        if k >= len(ranges):  # more chunks than samples: this one has none
            return None, _report(spec, job, scene, warnings), dataclasses.replace(job, desc=None)
        result = _render(scene, spec.args, ranges[k], report or _reporter(task), _cancel_check(spec.run_id))
        return result, _report(spec, job, scene, warnings), dataclasses.replace(job, desc=None)


@_plain_errors
def finish_frame(spec: FrameSpec, *chunks: tuple[Any, FrameReport, Any]) -> FrameReport:
    """Merges a frame's chunks (exact sums, in chunk order) and writes the frame."""
    with _lock:
        t0 = time.perf_counter()
        result = covray.RenderResult.merged([c[0] for c in chunks if c[0] is not None])
        merge_seconds = time.perf_counter() - t0
        _, out, job = chunks[0]
        out.chunks, out.merge_seconds = sum(c[0] is not None for c in chunks), merge_seconds
        return _write(spec, job, result, out)


def chunk_ranges(spp: int, chunks: int) -> list[tuple[int, int]]:
    """`chunks` disjoint sample ranges covering [0, spp), sizes differing by at most one."""
    k = max(1, min(chunks, spp))
    edges = [i * spp // k for i in range(k + 1)]
    return [(a, b - a) for a, b in itertools.pairwise(edges)]
