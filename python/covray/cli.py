"""The ``covray`` command: batch-render USD stages and SceneDesc JSON files to multi-layer EXR.

::

    covray render STAGE.usd[a|c|z]|SCENE.json [-o OUT.####.exr] [--camera /path] [--frames 1:24]
                  [--res W H] [--spp N] [--integrator auto|pt|cpt|bdpt|cbdpt] [--settings /Render/rs]
                  [--aov beauty,footprint0,...] [--threads N] [--seed N] [--png] [--strict] [-v]
                  [--resume] [--denoise] [--cluster local[:N]|tcp://HOST:PORT|slurm[:N]|pbs[:N]]
                  [--chunks K] [--retries N] [--texture-cache-mb MB]
    covray demo [-o OUT.exr] [--spp N] [--res W H] [--png]

Conventions follow usdrecord and husk: ``#`` runs (``####``) or ``$F``/``$F4`` in the output
name are the zero-padded frame number; the stage's RenderSettings apply first, then the flags.
Exit codes: 0 success, 1 error (nothing trustworthy written), 2 rendered but with missing assets
or invalid data (the summary says which prims), 130 cancelled with Ctrl-C (143 on SIGTERM).

Progress is a bar on a terminal; otherwise plain lines and ``ALF_PROGRESS NN%`` (what render
farm queues parse). ``--cluster`` runs each frame (``--chunks K``: each sample chunk) as a Dask
task and exits 1 if a frame failed on every try, after the others are written; outputs are
always written atomically, and ``--resume`` skips frames already on disk (docs/cluster.md).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import re
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, TextIO

import covray
from covray._jobs import (
    KNOWN_AOVS,
    CliError,
    ProgressLines,
    build_scene,
    expand_frame,
    has_frame_token,
    is_done,
    is_usd,
    json_job,
    log,
    lookup_summary,
    resolve_json_paths,
    usd_jobs,
    write_outputs,
)

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_MISSING = 2
EXIT_CANCELLED = 130
EXIT_TERMINATED = 143

INTEGRATORS = ("auto", "pt", "cpt", "bdpt", "cbdpt")
__all__ = ["KNOWN_AOVS", "CliError", "expand_frame", "has_frame_token", "main", "parse_frames"]

# ---- frames and output names ----------------------------------------------------------------


def parse_frames(spec: str) -> list[float]:
    """``12``, ``1:24``, ``1:24x2`` (stride), ``1,5,9`` or a mix, as in usdrecord."""
    frames: list[float] = []
    for part in spec.split(","):
        part = part.strip()
        m = re.fullmatch(r"(-?[\d.]+)(?::(-?[\d.]+)(?:x([\d.]+))?)?", part)
        if not m:
            raise CliError(f"--frames {spec!r}: expected N, A:B or A:BxS (comma-separated)")
        a = float(m.group(1))
        if m.group(2) is None:
            frames.append(a)
            continue
        b, step = float(m.group(2)), float(m.group(3) or 1.0)
        if step <= 0 or b < a:
            raise CliError(f"--frames {part!r}: the range must go up with a positive stride")
        n = math.floor((b - a) / step + 1e-9) + 1
        frames.extend(a + k * step for k in range(n))
    return frames


# ---- progress --------------------------------------------------------------------------------


class Progress:
    """A bar on a terminal; plain lines and ``ALF_PROGRESS NN%`` otherwise."""

    def __init__(self, stream: TextIO, label: str, quiet: bool = False) -> None:
        self.stream = stream
        self.label = label
        self.lines = ProgressLines(stream)
        self.quiet = quiet

    def update(self, fraction: float) -> None:
        if self.quiet:
            return
        pct = max(0, min(100, int(fraction * 100)))
        bar = ProgressLines.bar(pct)
        self.lines.show(pct, f"{self.label} {bar} {pct:3d}%", f"{self.label}: {pct}%", pct == 100)

    def done(self) -> None:
        if self.lines.tty and not self.quiet:
            self.stream.write("\n")
            self.stream.flush()


# ---- rendering -------------------------------------------------------------------------------


def _render(scene: Any, args: argparse.Namespace, label: str) -> Any:
    session = covray.RenderSession(scene, spp=None, threads=args.threads or 0, seed=None)
    bar = Progress(sys.stderr, label, quiet=args.quiet)
    bar.update(0.0)
    try:
        while True:
            # wait() itself turns Ctrl-C into a cancel: it stops the render, then raises.
            try:
                result = session.wait(timeout=0.1)
                break
            except TimeoutError:
                bar.update(session.poll())
    except KeyboardInterrupt:
        session.cancel()
        with contextlib.suppress(Exception):  # the render is being abandoned
            session.wait(timeout=10.0)
        bar.done()
        raise
    bar.update(1.0)
    bar.done()
    return result


def _check(args: argparse.Namespace) -> tuple[Path, list[float | None]]:
    scene_path = Path(args.scene) if args.scene else demo_stage()
    if not scene_path.is_file():
        raise CliError(f"{scene_path}: no such file")
    if args.res and (args.res[0] < 1 or args.res[1] < 1):
        raise CliError(f"--res {args.res[0]} {args.res[1]}: both sides must be at least 1")
    if args.spp is not None and args.spp < 1:
        raise CliError(f"--spp {args.spp}: must be at least 1")
    if args.chunks < 1:
        raise CliError(f"--chunks {args.chunks}: must be at least 1")
    if args.retries < 0:
        raise CliError(f"--retries {args.retries}: must be at least 0")
    if args.texture_cache_mb < 0:
        raise CliError(f"--texture-cache-mb {args.texture_cache_mb}: must be at least 0 (0: no cache)")
    frames: list[float | None] = list(parse_frames(args.frames)) if args.frames else [None]
    if len(frames) > 1 and args.output and not has_frame_token(args.output):
        raise CliError(f"-o {args.output}: rendering {len(frames)} frames needs a frame token (#### or $F4)")
    if not is_usd(scene_path):
        if args.frames:
            raise CliError("--frames applies to USD stages; a JSON scene has one frame")
        for flag in ("camera", "settings"):
            if getattr(args, flag):
                raise CliError(f"--{flag} applies to USD stages, not {scene_path.suffix or 'JSON'} scenes")
    if args.denoise:
        from covray import denoise

        if not denoise.available():
            raise CliError("--denoise needs Intel Open Image Denoise: pip install pyoidn")
    return scene_path, frames


def run_render(args: argparse.Namespace) -> int:
    scene_path, frames = _check(args)
    if args.cluster or args.chunks > 1:
        return _run_cluster(args, scene_path, frames)
    jobs = usd_jobs(args, scene_path, frames) if is_usd(scene_path) else [json_job(args, scene_path)]
    exit_code = EXIT_OK
    for job in jobs:
        label = f"frame {job.frame:g}" if job.frame is not None else scene_path.name
        if args.resume and is_done(job.output):
            log(f"{label}: {job.output} is there (--resume); skipped")
            continue
        for line in job.summary_lines:
            log("warning: " + line)
        if args.strict and job.summary_lines:
            raise CliError(
                f"{scene_path}: --strict: {len(job.summary_lines)} kind(s) of problem listed above"
            )
        assert job.desc is not None
        if job.scene_file is not None:
            resolve_json_paths(job.desc, job.scene_file.parent)
        scene = build_scene(job.desc, str(scene_path))
        for w in scene.warnings:
            log("warning: " + w)
        if args.strict and scene.warnings:
            raise CliError(f"{scene_path}: --strict: the scene has warnings")
        if args.verbose:
            log(f"scene: {json.dumps(scene.stats)}")
        t0 = time.perf_counter()
        result = _render(scene, args, label)
        aov_warnings = write_outputs(result, job, args)
        for w in aov_warnings:
            log("warning: " + w)
        if not args.quiet:
            st = result.stats
            log(
                f"{label}: {st['samples']} samples in {st['seconds']:.2f}s "
                f"({time.perf_counter() - t0:.2f}s with output); wrote {job.output}"
            )
            if args.verbose:
                log(f"{label}: {lookup_summary(st)}")
        if job.missing or scene.warnings or aov_warnings:
            exit_code = EXIT_MISSING
    return exit_code


def _run_cluster(args: argparse.Namespace, scene_path: Path, frames: list[float | None]) -> int:
    """Frames (and chunks) as tasks: on `--cluster`, or in this process for `--chunks` alone.
    Every frame is tried; the job exits 1 if any failed, after the others are written."""
    from covray import cluster

    client, close, threads = (None, lambda: None, args.threads)
    if args.cluster:
        client, close, threads = cluster.connect(args.cluster, args.threads)
    args.threads = threads
    try:
        reports = cluster.run(args, scene_path, frames, client, sys.stderr)
    finally:
        close()
    seen: set[str] = set()
    failed = 0
    exit_code = EXIT_OK
    for r in reports:
        label = f"frame {r.frame:g}" if r.frame is not None else scene_path.name
        for w in r.warnings:
            if w not in seen:  # every frame of a stage tends to say the same
                seen.add(w)
                log("warning: " + w)
        if r.warnings or r.missing:
            exit_code = EXIT_MISSING
        if r.skipped:
            log(f"{label}: {r.output} is there (--resume); skipped")
        elif r.error:
            failed += 1
            log(f"error: {label}: {r.error}")
        elif not args.quiet:
            chunks = (
                f" in {r.chunks} chunks (merged in {r.merge_seconds * 1e3:.1f} ms)" if r.chunks > 1 else ""
            )
            log(f"{label}: {r.samples} samples in {r.seconds:.2f}s{chunks} on {r.host}; wrote {r.output}")
    if failed:
        log(f"error: {failed} of {len(reports)} frame(s) failed")
        return EXIT_ERROR
    return exit_code


# ---- the demo --------------------------------------------------------------------------------


def demo_stage() -> Path:
    """The bundled demo stage: scenes/demo.usda of a source checkout, else generated once."""
    here = Path(__file__).resolve()
    for root in (here.parents[2], Path.cwd()):
        p = root / "scenes" / "demo.usda"
        if p.is_file():
            return p
    from covray.usd import demo

    folder = Path(tempfile.gettempdir()) / f"covray-demo-{covray.__version__}"
    p = folder / "demo.usda"
    if not p.is_file():
        demo.write_demo(folder)
    return p


# ---- argument parsing ------------------------------------------------------------------------


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="covray", description="Render USD stages and covray scenes to EXR.")
    p.add_argument("--version", action="version", version=f"covray {covray.__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    def common(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("-o", "--output", help="output EXR (frame tokens: ####, $F4)")
        sp.add_argument(
            "--res", type=int, nargs=2, metavar=("W", "H"), help="resolution (overrides settings)"
        )
        sp.add_argument("--spp", type=int, help="samples per pixel")
        sp.add_argument(
            "--integrator", help=f"light transport ({', '.join(INTEGRATORS)}); passed to the core"
        )
        sp.add_argument("--aov", help="comma-separated passes to write (default: all the integrator makes)")
        sp.add_argument("--threads", type=int, default=0, help="render threads (0 = all cores)")
        sp.add_argument("--seed", type=int, help="sampler seed")
        sp.add_argument("--png", action="store_true", help="also write an sRGB PNG preview next to the EXR")
        sp.add_argument("--strict", action="store_true", help="any warning is an error (exit 1)")
        sp.add_argument("-v", "--verbose", action="store_true", help="translation and scene statistics")
        sp.add_argument("-q", "--quiet", action="store_true", help="no progress output")
        sp.add_argument("--resume", action="store_true", help="skip frames whose output is already written")
        sp.add_argument(
            "--denoise", action="store_true", help="add a `denoised` layer (Open Image Denoise; needs pyoidn)"
        )
        sp.add_argument(
            "--cluster",
            help="render on Dask: local[:N] (N worker processes here), tcp://HOST:PORT, slurm[:N], pbs[:N]",
        )
        sp.add_argument("--chunks", type=int, default=1, help="split each frame into K sample chunks")
        sp.add_argument("--retries", type=int, default=2, help="tries again a failed frame task N times")
        sp.add_argument(
            "--texture-cache-mb", type=int, default=2048, help="texture cache per worker process (MiB)"
        )

    r = sub.add_parser("render", help="render a USD stage or a SceneDesc JSON file")
    r.add_argument("scene", nargs="?", help="STAGE.usd[a|c|z] or SCENE.json (default: the demo stage)")
    r.add_argument("--camera", help="camera prim path")
    r.add_argument("--frames", help="frames: N, A:B, A:BxS, comma-separated")
    r.add_argument("--settings", help="RenderSettings prim path")
    common(r)
    d = sub.add_parser("demo", help="render the bundled demo stage")
    common(d)
    return p


class _Terminated(KeyboardInterrupt):
    """SIGTERM (a render farm stopping the job): cancelled like Ctrl-C, exit code 143."""


def _install_signal_handlers() -> None:
    """Ctrl-C and SIGTERM cancel the render. Installed explicitly: a process started from a
    non-interactive shell in the background inherits SIGINT as ignored."""
    if threading.current_thread() is not threading.main_thread():
        return

    def term(_sig: int, _frame: object) -> None:
        raise _Terminated

    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, term)


def main(argv: list[str] | None = None) -> int:
    _install_signal_handlers()
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # argparse exits 2 on usage errors; covray's usage errors are 1
        return EXIT_OK if e.code == 0 else EXIT_ERROR
    if args.command == "demo":
        args.scene = None
        args.camera = args.frames = args.settings = None
        if args.output is None:
            args.output = "demo.exr"
    try:
        return run_render(args)
    except CliError as e:
        print(f"covray: error: {e}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt as e:
        print("\ncovray: cancelled", file=sys.stderr)
        return EXIT_TERMINATED if isinstance(e, _Terminated) else EXIT_CANCELLED
    except (covray.RenderError, covray.InternalError) as e:
        print(f"covray: error: {e}", file=sys.stderr)
        return EXIT_ERROR


if __name__ == "__main__":
    raise SystemExit(main())
