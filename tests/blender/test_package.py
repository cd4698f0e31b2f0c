"""The packaged extension: build.py's zip passes Blender's manifest validation, installs with
Blender's own extension installer into a scratch user folder, enables, and renders."""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
INSTALL = """
import sys, bpy
bpy.ops.extensions.package_install_files(filepath=sys.argv[1], repo="user_default", enable_on_install=True)
assert "bl_ext.user_default.covray" in bpy.context.preferences.addons.keys()
scene = bpy.context.scene
bpy.ops.mesh.primitive_plane_add(size=4)
bpy.ops.object.camera_add(location=(0, -5, 3), rotation=(1.05, 0, 0))
scene.camera = bpy.context.active_object
scene.render.engine = "COVRAY"
scene.render.resolution_x = scene.render.resolution_y = 16
scene.covray.samples = 2
scene.render.filepath = sys.argv[2]
bpy.ops.render.render(write_still=True)
print("INSTALLED-AND-RENDERED")
"""


def _wheel() -> Path:
    env = os.environ.get("COVRAY_WHEEL")
    if env:
        return Path(env)
    found = sorted((ROOT / "target" / "blender-wheel").glob("covray-*-abi3-*.whl"))
    if not found:
        pytest.fail("no covray wheel: set COVRAY_WHEEL or build one into target/blender-wheel")
    return found[-1]


def test_zip_validates_installs_and_renders(tmp_path):
    wheel = _wheel()
    py = os.environ.get("BLENDER_PYTHON", sys.executable)
    subprocess.run(
        [py, str(ROOT / "blender_addon" / "build.py"), "--wheel", str(wheel), "--out", str(tmp_path)],
        check=True,
        timeout=120,
    )
    (zip_path,) = tmp_path.glob("covray-blender-*.zip")
    names = zipfile.ZipFile(zip_path).namelist()
    assert f"wheels/{wheel.name}" in names
    assert "blender_manifest.toml" in names
    assert not any("__pycache__" in n or n.endswith("build.py") for n in names)
    validator = _blender_ext(py)
    check = subprocess.run(
        [py, str(validator), "validate", str(zip_path)], capture_output=True, text=True, timeout=60
    )
    assert check.returncode == 0, check.stdout + check.stderr
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "user"))
    out = tmp_path / "installed.png"
    run = subprocess.run(
        [py, "-c", INSTALL, str(zip_path), str(out)], capture_output=True, text=True, timeout=180, env=env
    )
    assert "INSTALLED-AND-RENDERED" in run.stdout, run.stdout[-3000:] + run.stderr[-3000:]
    assert out.exists()


def _blender_ext(py: str) -> Path:
    """Blender's extension command-line tool, shipped inside the bpy module."""
    code = "import bpy; print(bpy.utils.system_resource('SCRIPTS'))"
    scripts = Path(
        subprocess.run([py, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    )
    tool = scripts / "addons_core" / "bl_pkg" / "cli" / "blender_ext.py"
    assert tool.exists(), f"{tool} not found"
    return tool


def test_wheel_is_manylinux_2_28_and_needs_no_newer_glibc():
    """The bundled wheel (built by build.py with zig) is tagged manylinux_2_28 and its native
    module asks for no glibc symbol version above 2.28, so Blender loads it on any Linux with
    glibc 2.28 or newer. The versions are the GLIBC_2.x names in the module's dynamic string
    table (what `objdump -T` lists)."""
    import re

    wheel = _wheel()
    if not sys.platform.startswith("linux"):
        pytest.fail("the manylinux check is for Linux builds")
    assert wheel.name.endswith("-manylinux_2_28_x86_64.whl") or wheel.name.endswith(
        "-manylinux_2_28_aarch64.whl"
    ), f"{wheel.name}: build.py should build a manylinux_2_28 wheel (with zig)"
    with zipfile.ZipFile(wheel) as z:
        (so,) = [n for n in z.namelist() if n.endswith(".so")]
        data = z.read(so)
    versions = {tuple(int(x) for x in m.group(1).split(b".")) for m in re.finditer(rb"GLIBC_(2\.\d+)", data)}
    assert versions, f"{so}: no GLIBC symbol versions found"
    assert max(versions) <= (2, 28), f"{so} needs GLIBC_{'.'.join(map(str, max(versions)))}"
