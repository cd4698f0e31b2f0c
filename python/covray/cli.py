"""The ``covray`` command: batch-render USD stages and SceneDesc JSON files to multi-layer EXR.

::

    covray render STAGE.usd[a|c|z]|SCENE.json [-o OUT.####.exr] [--camera /path] [--frames 1:24]
                  [--res W H] [--spp N] [--integrator auto|pt|cpt|bdpt|cbdpt] [--settings /Render/rs]
                  [--aov beauty,footprint0,...] [--threads N] [--seed N] [--png] [--strict] [-v]
    covray demo [-o OUT.exr] [--spp N] [--res W H] [--png]

Conventions follow usdrecord and husk: ``#`` runs (``####``) or ``$F``/``$F4`` in the output
name are the zero-padded frame number; the stage's RenderSettings apply first, then the flags.
Exit codes: 0 success, 1 error (nothing trustworthy written), 2 rendered but with missing assets
or invalid data (the summary says which prims), 130 cancelled with Ctrl-C (143 on SIGTERM).

Progress is a bar on a terminal; otherwise plain lines and ``ALF_PROGRESS NN%`` (what render
farm queues parse).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import re
import signal
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import covray

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_MISSING = 2
EXIT_CANCELLED = 130
EXIT_TERMINATED = 143

# Pass names of DESIGN.md §4 / docs/aovs.md (some come only with the covariance integrators).
KNOWN_AOVS = (
    "beauty",
    "albedo",
    "normal",
    "depth",
    "variance",
    "footprint0",
    "footprint1",
    "footprint_texels",
    "filtered_depth",
)
INTEGRATORS = ("auto", "pt", "cpt", "bdpt", "cbdpt")
USD_SUFFIXES = (".usd", ".usda", ".usdc", ".usdz")


class CliError(Exception):
    """A user-facing error: printed as ``covray: error: ...``, exit code 1."""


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


_HASHES = re.compile(r"#+")
_DOLLAR_F = re.compile(r"\$F(\d*)")


def has_frame_token(name: str) -> bool:
    return bool(_HASHES.search(name) or _DOLLAR_F.search(name))


def expand_frame(name: str, frame: float) -> str:
    """Replaces ``####`` (width = count) and ``$F``/``$F4`` by the frame number."""
    whole = float(frame).is_integer()

    def num(width: int) -> str:
        if whole:
            return f"{int(frame):0{width}d}"
        return f"{frame:0{width + 4}.3f}"

    out = _HASHES.sub(lambda m: num(len(m.group(0))), name)
    return _DOLLAR_F.sub(lambda m: num(int(m.group(1) or 1)), out)


# ---- progress --------------------------------------------------------------------------------


class Progress:
    """A bar on a terminal; plain lines and ``ALF_PROGRESS NN%`` otherwise."""

    def __init__(self, stream: TextIO, label: str, quiet: bool = False) -> None:
        self.stream = stream
        self.label = label
        self.tty = stream.isatty()
        self.quiet = quiet
        self.last = -1

    def update(self, fraction: float) -> None:
        if self.quiet:
            return
        pct = max(0, min(100, int(fraction * 100)))
        if self.tty:
            n = pct * 30 // 100
            self.stream.write(f"\r{self.label} [{'#' * n}{'.' * (30 - n)}] {pct:3d}%")
            self.stream.flush()
        elif self.last < 0 or pct >= self.last + 10 or (pct == 100 and self.last != 100):
            self.stream.write(f"covray: {self.label}: {pct}%\nALF_PROGRESS {pct}%\n")
            self.stream.flush()
        self.last = pct

    def done(self) -> None:
        if self.tty and not self.quiet:
            self.stream.write("\n")
            self.stream.flush()


# ---- rendering -------------------------------------------------------------------------------


@dataclass
class Job:
    """One frame to render."""

    desc: dict[str, Any] | None
    scene_file: Path | None
    frame: float | None
    output: Path
    summary_lines: list[str]
    missing: bool
    metadata: dict[str, str]
    aovs: list[str] | None


def _log(args: argparse.Namespace, msg: str) -> None:
    print(f"covray: {msg}", file=sys.stderr)


def _is_usd(path: Path) -> bool:
    return path.suffix.lower() in USD_SUFFIXES


def _apply_overrides(desc: dict[str, Any], args: argparse.Namespace) -> None:
    """Flags override the scene's own settings (JSON scenes; USD gets them at translation)."""
    if args.res:
        desc.setdefault("film", {}).update({"width": args.res[0], "height": args.res[1]})
    if args.spp is not None:
        desc.setdefault("sampler", {})["spp"] = args.spp
    if args.seed is not None:
        desc.setdefault("sampler", {})["seed"] = args.seed
    if args.integrator is not None:
        desc.setdefault("integrator", {})["type"] = args.integrator


def _selected_aovs(args: argparse.Namespace, stage_aovs: list[str]) -> list[str] | None:
    if args.aov:
        names = [a.strip() for a in args.aov.split(",") if a.strip()]
    elif stage_aovs:
        names = stage_aovs
    else:
        return None
    unknown = [n for n in names if n not in KNOWN_AOVS]
    if unknown and args.aov:
        raise CliError(f"--aov: unknown pass {', '.join(unknown)} (covray passes: {', '.join(KNOWN_AOVS)})")
    return names


def _build_scene(desc: dict[str, Any], what: str) -> Any:
    try:
        return covray.Scene.from_dict(desc)
    except covray.SceneError as e:
        text = str(e)
        if "/integrator" in text:
            kind = desc.get("integrator", {}).get("type")
            raise CliError(
                f"{what}: the integrator {kind!r} is not available in this covray build "
                f"({text.splitlines()[-1]})"
            ) from e
        raise CliError(f"{what}: invalid scene: {text}") from e
    except covray.FileError as e:
        raise CliError(f"{what}: {e}") from e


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


def _write(result: Any, job: Job, args: argparse.Namespace) -> list[str]:
    """Writes the EXR (and PNG); returns warnings about AOVs the integrator did not produce."""
    warnings: list[str] = []
    layers = result.layers
    if job.aovs is None:
        chosen = dict(layers)
    else:
        chosen = {}
        for name in job.aovs:
            if name in layers:
                chosen[name] = layers[name]
            else:
                warnings.append(
                    f"AOV {name} is not produced by this integrator "
                    f"(it produced {', '.join(layers)}); not written"
                )
        if not chosen:
            raise CliError("none of the requested AOVs were produced: " + "; ".join(warnings))
    job.output.parent.mkdir(parents=True, exist_ok=True)
    meta = dict(job.metadata)
    st = result.stats
    meta["covray/samples"] = str(st.get("samples"))
    meta["covray/render_seconds"] = f"{st.get('seconds', 0.0):.3f}"
    meta["covray/threads"] = str(st.get("threads"))
    try:
        covray.write_exr(job.output, chosen, meta)
        if args.png:
            result.write_png(job.output.with_suffix(".png"))
    except covray.FileError as e:
        raise CliError(str(e)) from e
    return warnings


def _lookup_summary(st: dict[str, Any]) -> str:
    """Texture lookups per sample by kind, and the taps an EWA lookup weighs on average."""
    per = max(int(st.get("samples", 0)), 1)
    ewa = int(st.get("lookups_ewa", 0))
    taps = int(st.get("ewa_taps", 0)) / max(ewa, 1)
    kinds = ", ".join(
        f"{int(st.get('lookups_' + k, 0)) / per:.2f} {k}" for k in ("trilinear", "bilinear", "nearest")
    )
    return f"texture lookups per sample: {ewa / per:.2f} EWA ({taps:.1f} taps each), {kinds}"


def _usd_jobs(args: argparse.Namespace, stage_path: Path, frames: list[float | None]) -> list[Job]:
    try:
        from covray import usd
    except ImportError as e:
        raise CliError(f"{stage_path}: reading USD needs usd-core: pip install 'covray[usd]' ({e})") from e
    jobs = []
    try:
        stage = usd.open_stage(stage_path)
    except usd.UsdReadError as e:
        raise CliError(str(e)) from e
    for frame in frames:
        try:
            tr = usd.read_stage(
                stage,
                time=frame,
                camera=args.camera,
                settings=args.settings,
                resolution=tuple(args.res) if args.res else None,
                spp=args.spp,
                seed=args.seed,
                integrator=args.integrator,
            )
        except usd.UsdReadError as e:
            raise CliError(str(e)) from e
        out = (
            args.output
            or tr.settings.output
            or str(stage_path.with_suffix("")) + (".####.exr" if len(frames) > 1 else ".exr")
        )
        meta = _metadata(args, stage_path)
        meta["covray/units"] = "1 scene unit = 1 m; " + tr.frame.describe()
        if tr.camera:
            meta["covray/camera"] = tr.camera
        if tr.settings.path:
            meta["covray/render_settings"] = tr.settings.path
        if frame is not None:
            meta["covray/frame"] = f"{frame:g}"
        if tr.time is not None:
            meta["covray/time_code"] = f"{tr.time:g}"
        jobs.append(
            Job(
                tr.desc,
                None,
                frame,
                Path(expand_frame(out, frame if frame is not None else (tr.time or 0.0))),
                tr.summary.lines(),
                tr.summary.has_missing,
                meta,
                _selected_aovs(args, tr.aovs),
            )
        )
        if args.verbose:
            _log(args, f"translated {stage_path} in {tr.seconds:.3f}s: {json.dumps(tr.stats)}")
    return jobs


def _metadata(args: argparse.Namespace, source: Path) -> dict[str, str]:
    meta = {"covray/source": str(source)}
    if args.integrator:
        meta["covray/integrator"] = args.integrator
    if args.spp is not None:
        meta["covray/spp"] = str(args.spp)
    if args.seed is not None:
        meta["covray/seed"] = str(args.seed)
    return meta


def _json_job(args: argparse.Namespace, path: Path) -> Job:
    try:
        desc = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise CliError(f"{path}: cannot read the scene: {e}") from e
    if not isinstance(desc, dict):
        raise CliError(f"{path}: a scene file holds a JSON object")
    _apply_overrides(desc, args)
    meta = _metadata(args, path)
    meta["covray/units"] = "scene units of the JSON file"
    out = args.output or str(path.with_suffix(".exr"))
    return Job(desc, path, None, Path(expand_frame(out, 0)), [], False, meta, _selected_aovs(args, []))


def _resolve_json_paths(desc: dict[str, Any], base: Path) -> None:
    """Texture paths in a JSON scene are relative to its folder (as Scene.load does)."""
    for t in desc.get("textures", []):
        src = t.get("source") if isinstance(t, dict) else None
        if isinstance(src, dict) and isinstance(src.get("path"), str) and not os.path.isabs(src["path"]):
            src["path"] = str(base / src["path"])


def run_render(args: argparse.Namespace) -> int:
    scene_path = Path(args.scene) if args.scene else demo_stage()
    if not scene_path.is_file():
        raise CliError(f"{scene_path}: no such file")
    if args.res and (args.res[0] < 1 or args.res[1] < 1):
        raise CliError(f"--res {args.res[0]} {args.res[1]}: both sides must be at least 1")
    if args.spp is not None and args.spp < 1:
        raise CliError(f"--spp {args.spp}: must be at least 1")
    frames: list[float | None] = list(parse_frames(args.frames)) if args.frames else [None]
    if len(frames) > 1 and args.output and not has_frame_token(args.output):
        raise CliError(f"-o {args.output}: rendering {len(frames)} frames needs a frame token (#### or $F4)")
    if _is_usd(scene_path):
        jobs = _usd_jobs(args, scene_path, frames)
    else:
        if args.frames:
            raise CliError("--frames applies to USD stages; a JSON scene has one frame")
        for flag in ("camera", "settings"):
            if getattr(args, flag):
                raise CliError(f"--{flag} applies to USD stages, not {scene_path.suffix or 'JSON'} scenes")
        jobs = [_json_job(args, scene_path)]
    exit_code = EXIT_OK
    for job in jobs:
        label = f"frame {job.frame:g}" if job.frame is not None else scene_path.name
        for line in job.summary_lines:
            _log(args, "warning: " + line)
        if args.strict and job.summary_lines:
            raise CliError(
                f"{scene_path}: --strict: {len(job.summary_lines)} kind(s) of problem listed above"
            )
        assert job.desc is not None
        if job.scene_file is not None:
            _resolve_json_paths(job.desc, job.scene_file.parent)
        scene = _build_scene(job.desc, str(scene_path))
        for w in scene.warnings:
            _log(args, "warning: " + w)
        if args.strict and scene.warnings:
            raise CliError(f"{scene_path}: --strict: the scene has warnings")
        if args.verbose:
            _log(args, f"scene: {json.dumps(scene.stats)}")
        t0 = time.perf_counter()
        result = _render(scene, args, label)
        aov_warnings = _write(result, job, args)
        for w in aov_warnings:
            _log(args, "warning: " + w)
        if not args.quiet:
            st = result.stats
            _log(
                args,
                f"{label}: {st['samples']} samples in {st['seconds']:.2f}s "
                f"({time.perf_counter() - t0:.2f}s with output); wrote {job.output}",
            )
            if args.verbose:
                _log(args, f"{label}: {_lookup_summary(st)}")
        if job.missing or scene.warnings or aov_warnings:
            exit_code = EXIT_MISSING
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
