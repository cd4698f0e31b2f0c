"""The client side: turns frames (and sample chunks) into tasks, runs them on a Dask cluster or
in this process, shows one progress bar over all of them, and reports every frame's outcome."""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import threading
import uuid
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TextIO

import covray
from covray import _jobs
from covray._jobs import CliError
from covray.cluster import _tasks
from covray.cluster._tasks import FrameReport, FrameSpec


class Bar:
    """Frames done and samples done, over every worker: a bar on a terminal; plain lines and
    ``ALF_PROGRESS NN%`` (what farm queues parse) otherwise."""

    def __init__(self, stream: TextIO | None, frames: int, samples: int, quiet: bool = False) -> None:
        self.frames, self.samples = frames, max(samples, 1)
        self.quiet = quiet or stream is None
        self.lines = _jobs.ProgressLines(stream)
        self.done_frames = 0
        self.by_task: dict[str, int] = {}
        self.lock = threading.Lock()

    def task(self, task: str, samples: int) -> None:
        with self.lock:
            self.by_task[task] = max(self.by_task.get(task, 0), samples)

    def frame_done(self) -> None:
        with self.lock:
            self.done_frames += 1

    def fraction(self) -> float:
        with self.lock:
            return min(1.0, sum(self.by_task.values()) / self.samples)

    def show(self, final: bool = False) -> None:
        if self.quiet:
            return
        pct = 100 if final else int(100 * self.fraction())
        text = f"frames {self.done_frames}/{self.frames}, samples {pct:3d}%"
        tty_line = f"covray: {_jobs.ProgressLines.bar(pct)} {text}" + ("\n" if final else "")
        self.lines.show(pct, tty_line, text, final)


def local_cluster(workers: int, quiet: bool = True) -> Any:
    """A LocalCluster of `workers` processes of one task thread each on 127.0.0.1 (the render
    inside a task is multi-threaded), its dashboard on a free port."""
    import logging

    from distributed import LocalCluster

    return LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=":0",
        silence_logs=logging.CRITICAL if quiet else logging.ERROR,
    )


def connect(spec: str, threads: int = 0) -> tuple[Any, Callable[[], None], int]:
    """A Dask client for `--cluster` `spec`: ``local[:N]`` (a LocalCluster of N worker processes
    on 127.0.0.1, default 2), ``tcp://HOST:PORT`` (a running scheduler), ``slurm[:N]`` or
    ``pbs[:N]`` (N batch jobs through dask-jobqueue, configured by its jobqueue.yaml). Returns
    the client, what closes it, and the render threads each worker should use (0: all its
    cores)."""
    try:
        from distributed import Client
    except ImportError as e:
        raise CliError(f"--cluster needs Dask: pip install 'covray[cluster]' ({e})") from e
    kind, _, count = spec.partition(":")
    if spec.startswith("tcp://") or spec.startswith("tls://"):
        try:
            client = Client(spec, timeout="30s")
        except (OSError, TimeoutError) as e:
            raise CliError(f"--cluster {spec}: cannot reach the scheduler: {e}") from e
        return client, client.close, threads
    try:
        n = int(count) if count else 2
    except ValueError:
        raise CliError(
            f"--cluster {spec}: expected local[:N], slurm[:N], pbs[:N] or tcp://HOST:PORT"
        ) from None
    if n < 1:
        raise CliError(f"--cluster {spec}: at least one worker")
    if kind == "local":
        try:
            cluster = local_cluster(n, quiet=False)
        except (OSError, RuntimeError, TimeoutError) as e:
            raise CliError(f"--cluster {spec}: cannot start the local workers: {e}") from e
        per_worker = threads or max(1, (os.cpu_count() or 1) // n)
    elif kind in ("slurm", "pbs"):
        try:
            import dask_jobqueue
        except ImportError as e:
            raise CliError(f"--cluster {kind}: needs dask-jobqueue: pip install dask-jobqueue ({e})") from e
        make = dask_jobqueue.SLURMCluster if kind == "slurm" else dask_jobqueue.PBSCluster
        try:
            cluster = make()
        except ValueError as e:  # missing cores/memory in the jobqueue configuration
            raise CliError(f"--cluster {kind}: {e} (see docs/cluster.md, 'SLURM and PBS')") from e
        cluster.scale(jobs=n)
        per_worker = threads
    else:
        raise CliError(f"--cluster {spec}: expected local[:N], slurm[:N], pbs[:N] or tcp://HOST:PORT")
    client = Client(cluster)

    def close() -> None:
        client.close()
        cluster.close()

    return client, close, per_worker


def _specs(
    args: argparse.Namespace, source: Path, frames: Sequence[float | None]
) -> tuple[list[FrameSpec], int]:
    """Frame specs (outputs resolved on the client, so `--resume` can look) and the samples of
    one frame (for the progress bar). The first frame is translated here: a stage that cannot
    be read fails before any task starts."""
    if _jobs.is_usd(source):
        first = _jobs.usd_job(args, source, _tasks._open_stage(str(source)), frames[0], len(frames))
    else:
        first = _jobs.json_job(args, source)
    pattern = first.output_pattern
    desc = first.desc or {}
    film, sampler = desc.get("film", {}), desc.get("sampler", {})
    samples = int(film.get("width", 0)) * int(film.get("height", 0)) * int(sampler.get("spp", 1))
    budget = int(getattr(args, "texture_cache_mb", 2048)) << 20
    run_id = uuid.uuid4().hex[:12]
    specs = []
    for f in frames:
        # Without --frames the name is the one a single-process render writes (its time code).
        out = os.path.abspath(first.output if f is None else _jobs.expand_frame(pattern, f))
        specs.append(FrameSpec(str(source.resolve()), f, len(frames), args, out, budget, run_id))
    return specs, samples


def _failed(spec: FrameSpec, e: BaseException | None) -> FrameReport:
    if e is None:  # a cancelled future: the scheduler dropped it (a lost connection, say)
        return FrameReport(
            frame=spec.frame, output=spec.output, error="the task was cancelled by the scheduler"
        )
    text = str(e) or type(e).__name__
    if type(e).__name__ == "KilledWorker":
        text = f"the worker died every time it ran this frame ({text})"
    return FrameReport(frame=spec.frame, output=spec.output, error=text)


def _run_local(specs: list[FrameSpec], chunks: int, bar: Bar) -> list[FrameReport]:
    reports = []
    for spec in specs:
        try:
            if chunks > 1:
                parts = []
                for k in range(chunks):
                    task = f"{spec.output}#{k}"
                    parts.append(
                        _tasks.render_chunk(spec, k, chunks, task, lambda n, t=task: _tick(bar, t, n))
                    )
                reports.append(_tasks.finish_frame(spec, *parts))
            else:
                tick = lambda n, t=spec.output: _tick(bar, t, n)  # noqa: E731
                reports.append(_tasks.render_frame(spec, spec.output, tick))
        except Exception as e:  # one frame's failure is its report; the others go on
            reports.append(_failed(spec, e))
        bar.frame_done()
        bar.show()
    return reports


def _tick(bar: Bar, task: str, n: int) -> None:
    bar.task(task, n)
    bar.show()


def _run_dask(client: Any, specs: list[FrameSpec], chunks: int, retries: int, bar: Bar) -> list[FrameReport]:
    from distributed import wait

    def on_event(event: Any) -> None:
        msg = event[1] if isinstance(event, tuple) else event
        if isinstance(msg, dict) and "task" in msg:
            bar.task(str(msg["task"]), int(msg.get("samples", 0)))

    client.subscribe_topic(_tasks.PROGRESS_TOPIC, on_event)
    run = specs[0].run_id if specs else uuid.uuid4().hex[:12]
    finals = []
    for i, spec in enumerate(specs):
        if chunks > 1:
            parts = []
            for k in range(chunks):
                key = f"covray-chunk-{run}-{i}-{k}"
                parts.append(
                    client.submit(
                        _tasks.render_chunk, spec, k, chunks, key, key=key, retries=retries, pure=False
                    )
                )
            key = f"covray-merge-{run}-{i}"
            finals.append(
                client.submit(_tasks.finish_frame, spec, *parts, key=key, retries=retries, pure=False)
            )
        else:
            key = f"covray-frame-{run}-{i}"
            finals.append(client.submit(_tasks.render_frame, spec, key, key=key, retries=retries, pure=False))
    pending = set(finals)
    try:
        while pending:
            with contextlib.suppress(TimeoutError):  # a timeout only means: show progress
                wait(list(pending), timeout=0.5, return_when="FIRST_COMPLETED")
            for f in [f for f in pending if f.done()]:
                pending.discard(f)
                bar.frame_done()
            bar.show()
    except BaseException:
        # Ctrl-C, SIGTERM: renders already running stop at their next poll, the rest never start.
        from distributed import Event

        with contextlib.suppress(Exception):
            Event(_tasks.CANCEL_EVENT.format(run), client=client).set()
        client.cancel(finals)
        raise
    finally:
        client.unsubscribe_topic(_tasks.PROGRESS_TOPIC)
    reports = []
    for spec, fut in zip(specs, finals, strict=True):
        if fut.status == "finished":
            reports.append(fut.result())
        elif fut.status == "cancelled":
            reports.append(_failed(spec, None))
        else:
            reports.append(_failed(spec, fut.exception()))
    return reports


def run(
    args: argparse.Namespace,
    source: Path,
    frames: Sequence[float | None],
    client: Any = None,
    stream: TextIO | None = sys.stderr,
) -> list[FrameReport]:
    """Renders `frames` of `source` as `args` (the command line's flags) say: on `client`'s
    cluster, or here when it is None. Frames whose output is already on disk are skipped with
    `args.resume`. Never raises for one frame's failure: its report carries the error."""
    specs, frame_samples = _specs(args, source, list(frames))
    chunks = max(1, int(getattr(args, "chunks", 1) or 1))
    done: dict[int, FrameReport] = {}
    if getattr(args, "resume", False):
        for i, s in enumerate(specs):
            if _jobs.is_done(Path(s.output)):
                done[i] = FrameReport(frame=s.frame, output=s.output, skipped=True)
    todo = [i for i in range(len(specs)) if i not in done]
    work = [specs[i] for i in todo]
    bar = Bar(stream, len(work), frame_samples * len(work), quiet=getattr(args, "quiet", False))
    bar.show()
    if client is None:
        # This process is the worker: its texture cache is on for the run, then as it was.
        before = covray.texture_cache()["max_bytes"]
        try:
            reports = _run_local(work, chunks, bar)
        finally:
            covray.texture_cache(before)
    else:
        reports = _run_dask(client, work, chunks, int(getattr(args, "retries", 2)), bar)
    bar.show(final=True)
    done.update(zip(todo, reports, strict=True))
    return [done[i] for i in range(len(specs))]
