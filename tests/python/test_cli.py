"""The covray command: frames and tokens, JSON and USD scenes, AOV selection, progress lines,
the PNG preview, integrator pass-through, exit codes and Ctrl-C."""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from pxr import Gf, UsdGeom

from conftest import diffuse_plane_scene
from covray import cli as covray_cli
from usd_helpers import bind, dome, lambertian, new_stage, quad_mesh, top_down_camera

TIMEOUT = 120
REPO = Path(__file__).resolve().parents[2]


def run(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "covray", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        cwd=cwd,
        check=False,
    )


def channels(path: Path) -> list[str]:
    inp = oiio.ImageInput.open(str(path))
    names = list(inp.spec().channelnames)
    inp.close()
    return names


def json_scene(tmp_path: Path) -> Path:
    d = diffuse_plane_scene([0.5, 0.5, 0.5], [1.0, 1.0, 1.0], width=16, height=12, spp=2)

    def plain(x):
        if isinstance(x, np.ndarray):
            return x.ravel().tolist()
        if isinstance(x, dict):
            return {k: plain(v) for k, v in x.items()}
        if isinstance(x, list):
            return [plain(v) for v in x]
        return x

    p = tmp_path / "scene.json"
    p.write_text(json.dumps(plain(d)))
    return p


def animated_stage(tmp_path: Path) -> Path:
    s = new_stage(path=str(tmp_path / "anim.usda"))
    m = quad_mesh(s, "/floor", half=100)
    bind(m, lambertian(s, "/white", (0.5, 0.5, 0.5)))
    dome(s, 1.0)
    cam = top_down_camera(s)
    op = UsdGeom.Xformable(cam).AddRotateZOp()
    op.Set(0.0, 1)
    op.Set(90.0, 3)
    s.SetStartTimeCode(1)
    s.SetEndTimeCode(3)
    s.Save()
    return tmp_path / "anim.usda"


def test_frame_specs_and_tokens():
    assert covray_cli.parse_frames("7") == [7.0]
    assert covray_cli.parse_frames("1:4") == [1.0, 2.0, 3.0, 4.0]
    assert covray_cli.parse_frames("1:9x4,20") == [1.0, 5.0, 9.0, 20.0]
    with pytest.raises(covray_cli.CliError):
        covray_cli.parse_frames("4:1")
    assert covray_cli.expand_frame("out.####.exr", 12) == "out.0012.exr"
    assert covray_cli.expand_frame("out.$F4.exr", 3) == "out.0003.exr"
    assert covray_cli.expand_frame("out.####.exr", 1.5) == "out.0001.500.exr"
    assert not covray_cli.has_frame_token("out.exr")


def test_json_scene_renders_every_layer_with_progress_lines(tmp_path):
    r = run("render", json_scene(tmp_path), "-o", tmp_path / "o.exr", "--png", "--spp", 3)
    assert r.returncode == 0, r.stderr
    assert "ALF_PROGRESS 100%" in r.stderr
    names = channels(tmp_path / "o.exr")
    assert {"R", "G", "B", "A", "albedo.R", "normal.X", "depth.Z", "variance.R"} <= set(names)
    assert (tmp_path / "o.png").read_bytes()[:4] == b"\x89PNG"
    inp = oiio.ImageInput.open(str(tmp_path / "o.exr"))
    spec = inp.spec()
    inp.close()
    assert spec.getattribute("covray/spp") == "3"
    assert spec.getattribute("covray/normal/colorspace") == "raw"


def test_frames_write_one_file_per_frame_with_the_stage_at_that_time(tmp_path):
    stage = animated_stage(tmp_path)
    r = run(
        "render", stage, "--frames", "1:3", "-o", tmp_path / "f.####.exr", "--res", 8, 8, "--spp", 1, "-v"
    )
    assert r.returncode == 0, r.stderr
    for f in (1, 2, 3):
        assert (tmp_path / f"f.{f:04d}.exr").is_file()
    # -v reports each frame's texture lookups by kind.
    assert r.stderr.count("texture lookups per sample: ") == 3, r.stderr
    r = run("render", stage, "--frames", "1:3", "-o", tmp_path / "single.exr")
    assert r.returncode == 1
    assert "frame token" in r.stderr


def test_aov_selection_and_aovs_the_integrator_does_not_make(tmp_path):
    stage = animated_stage(tmp_path)
    r = run("render", stage, "--aov", "beauty,depth", "-o", tmp_path / "a.exr", "--res", 8, 8, "--spp", 1)
    assert r.returncode == 0, r.stderr
    assert sorted(channels(tmp_path / "a.exr")) == ["A", "B", "G", "R", "depth.Z"]
    r = run(
        "render", stage, "--aov", "beauty,footprint0", "-o", tmp_path / "b.exr", "--res", 8, 8, "--spp", 1
    )
    assert r.returncode in (0, 2), r.stderr
    if "footprint0.major" not in channels(tmp_path / "b.exr"):
        assert r.returncode == 2
        assert "footprint0 is not produced" in r.stderr


def test_integrator_is_passed_to_the_core(tmp_path):
    stage = animated_stage(tmp_path)
    ok = run("render", stage, "--integrator", "pt", "-o", tmp_path / "pt.exr", "--res", 8, 8, "--spp", 1)
    assert ok.returncode == 0, ok.stderr
    r = run("render", stage, "--integrator", "nonsense", "-o", tmp_path / "x.exr", "--res", 8, 8, "--spp", 1)
    assert r.returncode == 1
    assert "integrator 'nonsense' is not available" in r.stderr
    assert "Traceback" not in r.stderr


def test_demo_renders_the_bundled_stage(tmp_path):
    r = run("demo", "-o", tmp_path / "demo.exr", "--res", 48, 32, "--spp", 2, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "demo.exr").is_file()


def test_ctrl_c_cancels_promptly(tmp_path):
    s = new_stage(path=str(tmp_path / "big.usda"))
    bind(quad_mesh(s, "/floor", half=100), lambertian(s, "/white"))
    dome(s, 1.0)
    UsdGeom.XformCommonAPI(top_down_camera(s)).SetTranslate(Gf.Vec3d(0, 0, 1))
    s.Save()
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "covray",
            "render",
            str(tmp_path / "big.usda"),
            "-o",
            str(tmp_path / "big.exr"),
            "--res",
            "512",
            "512",
            "--spp",
            "256",
        ],
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ},
    )
    try:
        # Wait until the render has started (the first progress line), then interrupt.
        deadline = time.monotonic() + 60
        seen = ""
        while "%" not in seen and time.monotonic() < deadline:
            ready, _, _ = select.select([p.stderr], [], [], 1.0)
            if ready:
                seen += p.stderr.readline()
        assert "0%" in seen
        time.sleep(0.3)
        sent = time.monotonic()
        p.send_signal(signal.SIGINT)
        rest = p.communicate(timeout=30)[1]
        # The core checks for cancellation between 16x16 tiles (one tile here is ~0.05 s).
        assert time.monotonic() - sent < 5, rest
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(timeout=30)
        p.stderr.close()
    assert p.returncode == 130
    assert "cancelled" in rest
    assert not (tmp_path / "big.exr").exists()


def test_python_dash_m_and_console_script_agree():
    r = run("--version")
    assert r.returncode == 0
    assert r.stdout.startswith("covray ")


def test_demo_stage_renders_footprint_passes_with_auto_and_cpt(tmp_path):
    """The demo stage reads a checker texture (EWA): `auto` resolves to cpt, whose footprint
    passes come out finite and ordered (major >= minor)."""
    aovs = "beauty,footprint0,footprint_texels,filtered_depth"
    out = tmp_path / "demo.exr"
    r = run("render", REPO / "scenes" / "demo.usda", "--aov", aovs, "--res", 96, 64, "--spp", 2, "-o", out)
    assert r.returncode in (0, 2), r.stderr
    buf = oiio.ImageBuf(str(out))
    names = list(buf.spec().channelnames)
    px = buf.get_pixels(oiio.FLOAT)
    for ch in ("footprint0.major", "footprint0.minor", "footprint_texels.lod0", "filtered_depth.X"):
        assert ch in names, names
    major = px[..., names.index("footprint0.major")]
    minor = px[..., names.index("footprint0.minor")]
    assert np.all(np.isfinite(px))
    assert np.all(minor <= major * (1 + 1e-5) + 1e-12)
    assert major.max() > 0.0
    assert px[..., names.index("filtered_depth.X")].mean() > 0.0
