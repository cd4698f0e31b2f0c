"""Harness for the Blender tests: every test drives a headless Blender (the ``bpy`` module) in a
subprocess under a timeout, so a hang or crash fails one test instead of the suite.

``run_blender(name, **kwargs)`` runs ``bside.<name>(out_dir, **kwargs)`` (``module:name`` for
another module here) inside Blender with the in-repo extension registered, and returns the
JSON-able dict that function returns. Files it writes (EXRs) are in ``out_dir``.
``BLENDER_PYTHON`` picks the interpreter (default: this one).
"""

import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

HERE = Path(__file__).resolve().parent
BOOTSTRAP = HERE / "_bootstrap.py"
DEFAULT_TIMEOUT = 240.0


def _run(out_dir: Path, name: str, timeout: float, kwargs: dict[str, Any]) -> dict[str, Any]:
    python = os.environ.get("BLENDER_PYTHON", sys.executable)
    out_dir.mkdir(parents=True, exist_ok=True)
    result = out_dir / f"{name.rpartition(':')[2]}.json"
    result.unlink(missing_ok=True)
    cmd = [python, str(BOOTSTRAP), name, str(out_dir), json.dumps(kwargs)]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"Blender ({name}) did not finish within {timeout:.0f} s:\n{e.stdout}\n{e.stderr}")
    if proc.returncode != 0 or not result.exists():
        pytest.fail(
            f"Blender ({name}) exited with {proc.returncode}:\n--- stdout\n{proc.stdout[-6000:]}"
            f"\n--- stderr\n{proc.stderr[-6000:]}"
        )
    return json.loads(result.read_text())


def nodes_in_blender(
    tmp_path_factory: Any, points: dict[str, Any], cases: list[tuple[str, dict[str, Any]]]
) -> dict[str, dict[int, tuple[Any, Any]]]:
    """Blender's own value of each case's node at the points of its set (``bside_nodes:
    pattern_nodes_in_blender``, one Blender run per point set): ``{set: {id(case): (values,
    curve table or None)}}``."""
    out: dict[str, dict[int, tuple[Any, Any]]] = {}
    for name, pts in points.items():
        mine = [c for where, c in cases if where == name]
        r = _run(
            tmp_path_factory.mktemp(name),
            "bside_nodes:pattern_nodes_in_blender",
            600.0,
            {"cases": mine, "points": pts.tolist()},
        )
        out[name] = dict(zip(map(id, mine), zip(r["values"], r["tables"], strict=True), strict=True))
    return out


@pytest.fixture
def run_blender(tmp_path: Path) -> Callable[..., dict[str, Any]]:
    def run(name: str, timeout: float = DEFAULT_TIMEOUT, **kwargs: Any) -> dict[str, Any]:
        return _run(tmp_path, name, timeout, kwargs)

    run.out_dir = tmp_path  # type: ignore[attr-defined]
    return run


def read_exr_layers(path: Path) -> dict[str, Any]:
    """Every channel of a (multi-part) EXR as a float32 (H, W) array, by full channel name."""
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    assert inp is not None, f"cannot open {path}: {oiio.geterror()}"
    channels: dict[str, Any] = {}
    sub = 0
    while inp.seek_subimage(sub, 0):
        spec = inp.spec()
        pixels = inp.read_image("float")
        for k, c in enumerate(spec.channelnames):
            channels[c] = pixels[..., k]
        sub += 1
    inp.close()
    return channels
