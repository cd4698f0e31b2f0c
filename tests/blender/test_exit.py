"""A headless Blender that registered covray ends when its script ends, on every Blender the
extension supports (the suite runs on the 4.2 and 4.5 LTS wheels and on 5.0, see
docs/blender.md).

Each case is a plain script run by Blender's Python, not through ``_bootstrap.py``: the
bootstrap resets Blender to empty factory settings before it returns, which would hide
anything a render or the registration leaves behind at interpreter exit. On Blender 4.5 a class
still registered at exit hung the process for ever after Blender's "Not freed memory blocks"
report; on 4.2 it crashed it. A case passes when the process exits with code 0 within
``EXIT_SECONDS`` of printing its last line.
"""

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXIT_SECONDS = 20.0  # from the script's last line to the process's end (under 1 s measured)
START_SECONDS = 180.0  # Blender's start, the render and the script itself

PRELUDE = f"""
import sys, threading, time
sys.path.insert(0, {str(ROOT)!r})
import bpy
import blender_addon
from blender_addon import engine
"""

# Blender's factory startup file (cube, light, camera) rendered with covray: the file a new
# user opens, not a scene made for the test.
RENDER_STARTUP = """
bpy.ops.wm.read_factory_settings()
blender_addon.register()
scene = bpy.context.scene
scene.render.engine = "COVRAY"
scene.render.resolution_x, scene.render.resolution_y = 32, 24
scene.render.resolution_percentage = 100
scene.render.image_settings.file_format = "PNG"
scene.render.filepath = sys.argv[1]
scene.render.use_file_extension = False
"""

CASES = {
    "register": "blender_addon.register()\n",
    # Twice: the exit handler must cope with an extension already unregistered.
    "register_unregister": "blender_addon.register()\n" + "blender_addon.unregister()\n" * 2,
    "render": RENDER_STARTUP
    + """
scene.covray.samples = 4
bpy.ops.render.render(write_still=True)
assert engine.last_stats and "done" in engine.last_stats[-1], engine.last_stats
""",
    "render_cancelled": RENDER_STARTUP
    + """
scene.covray.samples = 1_000_000
threading.Timer(1.0, engine.request_stop).start()
bpy.ops.render.render(write_still=True)
assert engine.last_stats and "cancelled" in engine.last_stats[-1], engine.last_stats
""",
    "render_unregister": RENDER_STARTUP
    + """
scene.covray.samples = 2
bpy.ops.render.render(write_still=True)
blender_addon.unregister()
assert not hasattr(bpy.types.Scene, "covray")
""",
}


def _blender_python() -> str:
    return os.environ.get("BLENDER_PYTHON", sys.executable)


def _needs_covray(name: str) -> bool:
    return name.startswith("render")


def _run(name: str, script: Path, image: Path) -> tuple[int, str, float]:
    """Runs the script; returns the exit code, its output's tail and the seconds from its last line to
    the process's end. Fails as soon as the process outlives its script by ``EXIT_SECONDS``."""
    errors = script.with_suffix(".stderr")
    with errors.open("w") as err:  # a file, not a pipe that could fill up and block Blender
        proc = subprocess.Popen(
            [_blender_python(), str(script), str(image)], stdout=subprocess.PIPE, stderr=err, text=True
        )
    out: list[str] = []
    ended = threading.Event()

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            out.append(line)
            if line.startswith("SCRIPT-END"):
                ended.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        return _wait(name, proc, reader, ended, out, errors)
    finally:
        reader.join(5.0)
        assert proc.stdout is not None
        proc.stdout.close()


def _wait(
    name: str,
    proc: subprocess.Popen,
    reader: threading.Thread,
    ended: threading.Event,
    out: list[str],
    errors: Path,
) -> tuple[int, str, float]:
    deadline = time.monotonic() + START_SECONDS
    while not ended.wait(0.1) and proc.poll() is None and time.monotonic() < deadline:
        pass
    t_end = time.monotonic()
    try:
        code = proc.wait(timeout=EXIT_SECONDS if ended.is_set() else 1.0)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        what = "its script ended" if ended.is_set() else f"it started ({START_SECONDS:.0f} s)"
        pytest.fail(f"{name}: Blender still running {EXIT_SECONDS:.0f} s after {what}{_tail(errors, out)}")
    exit_seconds = time.monotonic() - t_end
    reader.join(5.0)
    if not ended.is_set():
        pytest.fail(f"{name}: the script did not reach its end (exit code {code}){_tail(errors, out)}")
    return code, _tail(errors, out), exit_seconds


def _tail(errors: Path, out: list[str]) -> str:
    err = errors.read_text(errors="replace")
    return f"\n--- stdout\n{''.join(out)[-3000:]}\n--- stderr\n{err[-3000:]}"


@pytest.mark.parametrize("name", sorted(CASES))
def test_script_ends_and_blender_exits(name: str, tmp_path: Path) -> None:
    script = tmp_path / f"{name}.py"
    image = tmp_path / f"{name}.png"
    script.write_text(PRELUDE + CASES[name] + "print('SCRIPT-END', flush=True)\n")
    code, output, exit_seconds = _run(name, script, image)
    assert code == 0, f"{name}: exit code {code}{output}"
    assert exit_seconds < EXIT_SECONDS, f"{name}: {exit_seconds:.1f} s from the script's end to the exit"
    if _needs_covray(name):
        assert image.exists(), f"{name}: no image written"
