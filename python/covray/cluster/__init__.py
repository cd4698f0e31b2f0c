"""covray.cluster: frames and sample chunks of a batch render on a Dask cluster (``pip install
'covray[cluster]'``), or in this process.

::

    from distributed import Client
    import covray

    with Client("tcp://scheduler:8786") as client:
        reports = covray.render_stage("shot.usda", "out/shot.####.exr", frames="1:24", chunks=4,
                                      client=client)
    failed = [r for r in reports if r.error]

Each frame is a task; with ``chunks=K`` a frame is K tasks rendering disjoint sample-index
ranges of one sampler, whose sums a last task adds and writes: the frame equals the unchunked
render up to the order of the f64 sums, in every layer. Workers read the stage from the shared
file system (once per process), keep their textures in covray's texture cache, and write the
EXRs themselves, atomically. How to run it on a farm, and what a failure looks like:
docs/cluster.md.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from covray._jobs import CliError
from covray.cluster._driver import connect, local_cluster, run
from covray.cluster._tasks import FrameReport, chunk_ranges

__all__ = ["CliError", "FrameReport", "chunk_ranges", "connect", "local_cluster", "render_stage", "run"]


def render_stage(
    source: str | Path,
    output: str | None = None,
    *,
    frames: str | Sequence[float] | None = None,
    chunks: int = 1,
    client: Any = None,
    camera: str | None = None,
    settings: str | None = None,
    resolution: tuple[int, int] | None = None,
    spp: int | None = None,
    seed: int | None = None,
    integrator: str | None = None,
    aovs: Sequence[str] | None = None,
    threads: int = 0,
    png: bool = False,
    denoise: bool = False,
    resume: bool = False,
    retries: int = 2,
    strict: bool = False,
    texture_cache_mb: int = 2048,
    progress: Callable[[float], object] | None = None,
) -> list[FrameReport]:
    """Renders `frames` of a USD stage (or a SceneDesc JSON file) to EXR files named by
    `output` (``####`` is the frame number; default: the stage's RenderSettings product, else
    ``STAGE.####.exr``). With a ``distributed.Client`` as `client` every frame (or chunk) is a
    task on its cluster, retried `retries` times on an error and rescheduled if its worker dies;
    without one they render here, one after another.

    Returns one report per frame, in frame order: its output, samples, seconds, warnings, and
    `error` for a frame that failed on every try (the other frames still render). `resume` skips
    frames whose output is already on disk. `denoise` adds a `denoised` layer (Intel Open Image
    Denoise, `pip install pyoidn`) beside `beauty`, never in its place. `progress`, if given,
    is called with the fraction of samples done, over all workers.
    """
    from covray.cli import parse_frames

    if isinstance(frames, str):
        frame_list: list[float | None] = list(parse_frames(frames))
    elif frames is None:
        frame_list = [None]
    else:
        frame_list = [float(f) for f in frames]
    if chunks < 1:
        raise ValueError(f"chunks={chunks}: at least 1")
    from covray._jobs import is_usd

    if frames is not None and not is_usd(Path(source)):
        raise ValueError(f"{source}: frames apply to USD stages; a JSON scene has one frame")
    args = argparse.Namespace(
        output=output,
        camera=camera,
        settings=settings,
        res=list(resolution) if resolution else None,
        spp=spp,
        seed=seed,
        integrator=integrator,
        aov=",".join(aovs) if aovs else None,
        threads=threads,
        png=png,
        denoise=denoise,
        resume=resume,
        retries=retries,
        strict=strict,
        chunks=chunks,
        texture_cache_mb=texture_cache_mb,
        verbose=False,
        quiet=progress is None,
        frames=None,
    )
    stream = _Callback(progress) if progress else None
    try:
        return run(args, Path(source), frame_list, client, stream)  # type: ignore[arg-type]
    except _Abort as e:
        raise e.args[0] from None


class _Abort(BaseException):
    """Carries an exception of the `progress` callback past the per-frame error handling, so
    that it stops the run (as it stops `covray.render`) instead of failing one frame."""


class _Callback:
    """A stream stand-in that turns the bar's ``ALF_PROGRESS NN%`` lines into calls."""

    def __init__(self, fn: Callable[[float], object]) -> None:
        self.fn = fn

    def isatty(self) -> bool:
        return False

    def write(self, text: str) -> None:
        for line in text.splitlines():
            if line.startswith("ALF_PROGRESS "):
                try:
                    self.fn(int(line.split()[1].rstrip("%")) / 100.0)
                except Exception as e:
                    raise _Abort(e) from e

    def flush(self) -> None:
        sys.stderr.flush()
