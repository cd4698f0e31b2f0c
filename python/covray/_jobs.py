"""One frame of a batch render, from its source to its files: translation (a USD stage at a time
code, or a SceneDesc JSON file), the scene, and the EXR written atomically.

Shared by the ``covray`` command (python/covray/cli.py) and the cluster workers
(python/covray/cluster/), so a frame renders the same way in either.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import covray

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


USD_SUFFIXES = (".usd", ".usda", ".usdc", ".usdz")


class CliError(Exception):
    """A user-facing error: printed as ``covray: error: ...``, exit code 1."""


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
    # The output name before its frame token was expanded.
    output_pattern: str = ""


class ProgressLines:
    """Progress on `stream`: a line redrawn in place on a terminal; otherwise a plain line and
    ``ALF_PROGRESS NN%`` (what render farm queues parse) each time 10% more is done, measured
    from the last line written (not the last update), and once at the end."""

    def __init__(self, stream: Any) -> None:
        self.stream = stream
        self.tty = bool(stream is not None and stream.isatty())
        self.last = -1

    @staticmethod
    def bar(pct: int) -> str:
        n = pct * 30 // 100
        return f"[{'#' * n}{'.' * (30 - n)}]"

    def show(self, pct: int, tty_line: str, plain: str, at_end: bool) -> None:
        if self.tty:
            self.stream.write("\r" + tty_line)
        elif self.last < 0 or pct >= self.last + 10 or (at_end and self.last != 100):
            self.stream.write(f"covray: {plain}\nALF_PROGRESS {pct}%\n")
        else:
            return
        self.stream.flush()
        self.last = pct


def log(msg: str) -> None:
    print(f"covray: {msg}", file=sys.stderr)


def is_usd(path: Path) -> bool:
    return path.suffix.lower() in USD_SUFFIXES


def apply_overrides(desc: dict[str, Any], args: argparse.Namespace) -> None:
    """Flags override the scene's own settings (JSON scenes; USD gets them at translation)."""
    if args.res:
        desc.setdefault("film", {}).update({"width": args.res[0], "height": args.res[1]})
    if args.spp is not None:
        desc.setdefault("sampler", {})["spp"] = args.spp
    if args.seed is not None:
        desc.setdefault("sampler", {})["seed"] = args.seed
    if args.integrator is not None:
        desc.setdefault("integrator", {})["type"] = args.integrator


def selected_aovs(args: argparse.Namespace, stage_aovs: list[str]) -> list[str] | None:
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


def build_scene(desc: dict[str, Any], what: str) -> Any:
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


def write_atomic(path: Path, write: Any) -> None:
    """Calls `write(tmp)` for a temporary file beside `path`, then renames it onto `path`: a
    reader (or `--resume`) never sees a partial file, and a failed write leaves none."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp{path.suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_outputs(result: Any, job: Job, args: argparse.Namespace) -> list[str]:
    """Writes the EXR (and PNG) atomically, with a `denoised` layer beside beauty when
    `args.denoise` asks for one. Returns warnings about AOVs the integrator did not produce."""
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
    if getattr(args, "denoise", False):
        from covray import denoise

        chosen["denoised"] = denoise.denoise_layers(layers)
    meta = dict(job.metadata)
    st = result.stats
    meta["covray/samples"] = str(st.get("samples"))
    meta["covray/render_seconds"] = f"{st.get('seconds', 0.0):.3f}"
    meta["covray/threads"] = str(st.get("threads"))
    ranges = result.sample_ranges
    if ranges and len(ranges) > 1:
        meta["covray/sample_chunks"] = str(len(ranges))
    try:
        write_atomic(job.output, lambda tmp: covray.write_exr(tmp, chosen, meta))
        if getattr(args, "png", False):
            write_atomic(job.output.with_suffix(".png"), result.write_png)
    except covray.FileError as e:
        raise CliError(str(e)) from e
    except OSError as e:
        raise CliError(f"{job.output}: cannot write: {e}") from e
    return warnings


def is_done(path: Path) -> bool:
    """True when `path` holds an EXR (`--resume`): outputs are written atomically, so one that
    is there and starts with the OpenEXR magic number is whole."""
    try:
        with path.open("rb") as f:
            return f.read(4) == b"\x76\x2f\x31\x01"
    except OSError:
        return False


def lookup_summary(st: dict[str, Any]) -> str:
    """Texture lookups per sample by kind, and the taps an EWA lookup weighs on average."""
    per = max(int(st.get("samples", 0)), 1)
    ewa = int(st.get("lookups_ewa", 0))
    taps = int(st.get("ewa_taps", 0)) / max(ewa, 1)
    kinds = ", ".join(
        f"{int(st.get('lookups_' + k, 0)) / per:.2f} {k}" for k in ("trilinear", "bilinear", "nearest")
    )
    return f"texture lookups per sample: {ewa / per:.2f} EWA ({taps:.1f} taps each), {kinds}"


def open_usd(stage_path: Path) -> Any:
    """The stage at `stage_path` (CliError when usd-core is missing or the stage cannot open)."""
    try:
        from covray import usd
    except ImportError as e:
        raise CliError(f"{stage_path}: reading USD needs usd-core: pip install 'covray[usd]' ({e})") from e
    try:
        return usd.open_stage(stage_path)
    except usd.UsdReadError as e:
        raise CliError(str(e)) from e


def usd_job(
    args: argparse.Namespace, stage_path: Path, stage: Any, frame: float | None, n_frames: int
) -> Job:
    """Translates `frame` of an open stage into a job (`n_frames` > 1 gives the default output
    name a frame token)."""
    from covray import usd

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
        or str(stage_path.with_suffix("")) + (".####.exr" if n_frames > 1 else ".exr")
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
    if args.verbose:
        log(f"translated {stage_path} in {tr.seconds:.3f}s: {json.dumps(tr.stats)}")
    return Job(
        tr.desc,
        None,
        frame,
        Path(expand_frame(out, frame if frame is not None else (tr.time or 0.0))),
        tr.summary.lines(),
        tr.summary.has_missing,
        meta,
        selected_aovs(args, tr.aovs),
        out,
    )


def usd_jobs(args: argparse.Namespace, stage_path: Path, frames: list[float | None]) -> list[Job]:
    stage = open_usd(stage_path)
    return [usd_job(args, stage_path, stage, f, len(frames)) for f in frames]


def _metadata(args: argparse.Namespace, source: Path) -> dict[str, str]:
    meta = {"covray/source": str(source)}
    if args.integrator:
        meta["covray/integrator"] = args.integrator
    if args.spp is not None:
        meta["covray/spp"] = str(args.spp)
    if args.seed is not None:
        meta["covray/seed"] = str(args.seed)
    return meta


def json_job(args: argparse.Namespace, path: Path) -> Job:
    try:
        desc = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise CliError(f"{path}: cannot read the scene: {e}") from e
    if not isinstance(desc, dict):
        raise CliError(f"{path}: a scene file holds a JSON object")
    apply_overrides(desc, args)
    meta = _metadata(args, path)
    meta["covray/units"] = "scene units of the JSON file"
    out = args.output or str(path.with_suffix(".exr"))
    return Job(desc, path, None, Path(expand_frame(out, 0)), [], False, meta, selected_aovs(args, []), out)


def resolve_json_paths(desc: dict[str, Any], base: Path) -> None:
    """Texture paths in a JSON scene are relative to its folder (as Scene.load does)."""

    def resolve(src: Any) -> None:
        if isinstance(src, dict) and isinstance(src.get("path"), str) and not os.path.isabs(src["path"]):
            src["path"] = str(base / src["path"])

    for t in desc.get("textures", []):
        if not isinstance(t, dict):
            continue
        resolve(t.get("source"))
        for tile in t.get("tiles", []) if isinstance(t.get("tiles"), list) else []:
            if isinstance(tile, dict):
                resolve(tile.get("source"))  # UDIM tiles, as Scene.load resolves them
