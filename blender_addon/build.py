"""Packages the extension: puts the abi3 covray wheel under ``wheels/`` and writes the
installable zip (Blender > Edit > Preferences > Get Extensions > Install from Disk).

    python blender_addon/build.py                       # build the wheel with maturin, then zip
    python blender_addon/build.py --wheel path/to.whl   # zip with a wheel built elsewhere
    python blender_addon/build.py --wheel-only DIR      # only build the wheel, into DIR

On Linux the wheel is built with ``maturin build --release --zig --compatibility
manylinux_2_28``: zig (the ``ziglang`` package from PyPI, installed into this Python when
missing) links against glibc 2.28 whatever the build machine's glibc, so the wheel loads in
Blender's bundled Python on any Linux with glibc 2.28 or newer. Without zig (``--zig no``, or
when it cannot be installed) maturin tags the wheel for the build machine's own glibc, and the
script says so. ``wheels/`` is ignored by git. The zipped ``blender_manifest.toml`` names the
bundled wheel and its platform; the repository copy keeps an empty ``wheels`` list.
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


def _have_ziglang() -> bool:
    probe = [sys.executable, "-c", "import ziglang"]
    return subprocess.run(probe, capture_output=True, check=False).returncode == 0


def zig_available(install: bool) -> tuple[bool, str]:
    """Whether maturin can link with zig here (installing ``ziglang`` when ``install``), and why not."""
    if not sys.platform.startswith("linux"):
        return False, "zig linking is only used for Linux wheels"
    if _have_ziglang():
        return True, ""
    if not install:
        return False, "the ziglang package is not installed"
    pip = [sys.executable, "-m", "pip", "install", "-q", "--disable-pip-version-check", "ziglang"]
    proc = subprocess.run(pip, capture_output=True, text=True, check=False)
    if proc.returncode != 0 or not _have_ziglang():
        last = proc.stderr.strip().splitlines()[-1:] or [f"exit code {proc.returncode}"]
        return False, f"pip could not install ziglang ({last[0]})"
    return True, ""


def wheel_tag(wheel: Path) -> str:
    """The platform tag of a wheel file name."""
    return wheel.stem.split("-")[-1]


def build_wheel(out: Path, compatibility: str, zig: str = "auto") -> Path:
    """Builds the covray wheel with maturin into ``out`` and returns its path. ``zig`` is
    ``auto`` (use zig when it is installed or installable), ``yes`` (required) or ``no``."""
    out.mkdir(parents=True, exist_ok=True)
    before = set(out.glob("covray-*.whl"))
    use_zig, why = (False, "--zig no") if zig == "no" else zig_available(install=True)
    if zig == "yes" and not use_zig:
        raise SystemExit(f"--zig yes, but zig is not usable: {why}")
    cmd = [sys.executable, "-m", "maturin", "build", "--release", "--out", str(out)]
    if use_zig:
        cmd += ["--zig", "--compatibility", compatibility]
    elif sys.platform.startswith("linux"):
        print(
            f"build.py: building without zig ({why}): the wheel is tagged for this machine's glibc, "
            f"not {compatibility}, and Blender on an older Linux will refuse it",
            file=sys.stderr,
        )

    env = dict(os.environ)
    env.setdefault("CARGO_BUILD_JOBS", "1")
    # maturin finds the ziglang package through the `python3` on PATH: make it this one.
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    proc = subprocess.run(cmd, cwd=ROOT, env=env, check=False)
    if proc.returncode != 0:
        raise SystemExit(f"maturin failed ({proc.returncode}); see its output above")
    new = sorted(set(out.glob("covray-*.whl")) - before) or sorted(out.glob("covray-*.whl"))
    if not new:
        raise SystemExit(f"maturin wrote no covray wheel to {out}")
    if use_zig and compatibility not in wheel_tag(new[-1]):
        raise SystemExit(f"{new[-1].name}: expected a {compatibility} wheel")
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
    ap.add_argument("--compatibility", default="manylinux_2_28", help="maturin --compatibility (with zig)")
    ap.add_argument(
        "--zig",
        choices=("auto", "yes", "no"),
        default="auto",
        help="link with zig for the --compatibility glibc (auto: when ziglang is installed or installable)",
    )
    ap.add_argument("--wheel-only", type=Path, metavar="DIR", help="build the wheel into DIR and stop")
    ap.add_argument("--out", type=Path, default=ROOT / "dist", help="folder for the zip")
    args = ap.parse_args(argv)
    if args.wheel_only:
        wheel = build_wheel(args.wheel_only, args.compatibility, args.zig)
        print(wheel)
        return
    wheel = args.wheel or build_wheel(ROOT / "target" / "wheels", args.compatibility, args.zig)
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
