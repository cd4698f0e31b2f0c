"""Packages the extension: puts the abi3 covray wheel under ``wheels/`` and writes the
installable zip (Blender > Edit > Preferences > Get Extensions > Install from Disk).

    python blender_addon/build.py                       # build the wheel with maturin, then zip
    python blender_addon/build.py --wheel path/to.whl   # zip with a wheel built elsewhere

The wheel is built with ``maturin build --release --compatibility manylinux_2_28`` so it loads
in Blender's bundled Python on any Linux with glibc 2.28 or newer. ``wheels/`` is ignored by
git. The zipped ``blender_manifest.toml`` names the bundled wheel and its platform; the
repository copy keeps an empty ``wheels`` list.
"""

import argparse
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ADDON = Path(__file__).resolve().parent
ROOT = ADDON.parent
WHEELS = ADDON / "wheels"
SKIP_DIRS = {"__pycache__", "wheels"}
SKIP_FILES = {"build.py"}


def build_wheel(out: Path, compatibility: str) -> Path:
    """Builds the covray wheel with maturin into ``out`` and returns its path."""
    out.mkdir(parents=True, exist_ok=True)
    before = set(out.glob("covray-*.whl"))
    cmd = [
        sys.executable, "-m", "maturin", "build", "--release",
        "--compatibility", compatibility, "--out", str(out),
    ]  # fmt: skip
    env = dict(os.environ)
    env.setdefault("CARGO_BUILD_JOBS", "1")
    proc = subprocess.run(cmd, cwd=ROOT, env=env, check=False)
    if proc.returncode != 0:
        raise SystemExit(f"maturin failed ({proc.returncode}); see its output above")
    new = sorted(set(out.glob("covray-*.whl")) - before) or sorted(out.glob("covray-*.whl"))
    if not new:
        raise SystemExit(f"maturin wrote no covray wheel to {out}")
    return new[-1]


def platform_of(wheel: Path) -> str:
    """The Blender platform name for a wheel's platform tag."""
    tag = wheel.stem.split("-")[-1]
    if "x86_64" in tag and ("linux" in tag):
        return "linux-x64"
    if "aarch64" in tag and "linux" in tag:
        return "linux-arm64"
    if tag.startswith("macosx") and "arm64" in tag:
        return "macos-arm64"
    if tag.startswith("macosx"):
        return "macos-x64"
    if tag == "win_amd64":
        return "windows-x64"
    if tag == "win_arm64":
        return "windows-arm64"
    raise SystemExit(f"unknown wheel platform tag {tag!r} ({wheel.name})")


def manifest_for(wheels: list[Path]) -> str:
    text = (ADDON / "blender_manifest.toml").read_text()
    names = ", ".join(f'"./wheels/{w.name}"' for w in wheels)
    platforms = ", ".join(f'"{p}"' for p in sorted({platform_of(w) for w in wheels}))
    text, n1 = re.subn(r"(?m)^wheels = \[.*\]$", f"wheels = [{names}]", text)
    text, n2 = re.subn(r"(?m)^platforms = \[.*\]$", f"platforms = [{platforms}]", text)
    if n1 != 1 or n2 != 1:
        raise SystemExit("blender_manifest.toml needs one `wheels = [...]` and one `platforms = [...]` line")
    return text


def version() -> str:
    m = re.search(r'(?m)^version = "([^"]+)"', (ADDON / "blender_manifest.toml").read_text())
    return m.group(1) if m else "0"


def write_zip(wheels: list[Path], out: Path) -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        for path in sorted(ADDON.rglob("*")):
            rel = path.relative_to(ADDON)
            if path.is_dir() or SKIP_DIRS & set(rel.parts) or rel.name in SKIP_FILES or path.suffix == ".pyc":
                continue
            if rel.name == "blender_manifest.toml":
                z.writestr(str(rel), manifest_for(wheels))
            else:
                z.write(path, str(rel))
        for w in wheels:
            z.write(w, f"wheels/{w.name}")
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--wheel", type=Path, help="use this covray wheel instead of building one")
    ap.add_argument("--compatibility", default="manylinux_2_28", help="maturin --compatibility")
    ap.add_argument("--out", type=Path, default=ROOT / "dist", help="folder for the zip")
    args = ap.parse_args(argv)
    wheel = args.wheel if args.wheel else build_wheel(ROOT / "target" / "wheels", args.compatibility)
    if not wheel.name.startswith("covray-") or "-abi3-" not in wheel.name:
        raise SystemExit(f"{wheel.name} is not an abi3 covray wheel")
    WHEELS.mkdir(exist_ok=True)
    for old in WHEELS.glob("*.whl"):
        old.unlink()
    bundled = WHEELS / wheel.name
    shutil.copy2(wheel, bundled)
    z = write_zip([bundled], args.out / f"covray-blender-{version()}.zip")
    print(f"{z} ({z.stat().st_size / 1e6:.1f} MB) with {bundled.name}")


if __name__ == "__main__":
    main()
