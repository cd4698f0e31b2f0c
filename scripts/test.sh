#!/usr/bin/env bash
# Every check covray has: formatting, lints and all test suites. Sets up what it needs
# (a Python venv with the linters) on a fresh machine; safe to re-run.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n== %s\n' "$*"; }

# On CI the machine's disk can be nearly full: keep no pip cache (three bpy wheels alone are
# ~1 GB), say how much room there is, and free each Blender venv and build folder once used.
if [ "${CI:-}" = true ]; then
  export PIP_NO_CACHE_DIR=1
  df -h . | tail -1 | awk '{print "disk: " $4 " free of " $2}'
fi
ci_free() { if [ "${CI:-}" = true ]; then rm -rf "$@"; fi; }

step "python tools (.venv)"
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/python -m pip install -q --disable-pip-version-check ruff pytest numpy

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy (warnings are errors)"
cargo clippy --workspace --all-targets --quiet -- -D warnings

step "ruff"
.venv/bin/ruff check .

step "cargo test (release: the statistical suites render images)"
cargo test --workspace --release

step "python package (pip install . builds the abi3 wheel with maturin) and its tests"
.venv/bin/python -m pip install -q --disable-pip-version-check ".[usd,bench,cluster,denoise]" dask-jobqueue openjd-cli
.venv/bin/python -m pytest -q tests/python

step "Blender extension (.venv-blender: bpy 5.0.1 pins numpy<2, which needs OpenImageIO 3.0.x) and its tests"
if [ ! -x .venv-blender/bin/python ]; then
  python3 -m venv .venv-blender
fi
.venv-blender/bin/python -m pip install -q --disable-pip-version-check "bpy==5.0.1" "openimageio>=3.0,<3.1" "numpy<2" pytest
rm -rf target/blender-wheel  # the extension's wheel: manylinux_2_28, linked by zig (a second release build)
.venv/bin/python -m pip install -q --disable-pip-version-check maturin ziglang
.venv/bin/python blender_addon/build.py --zig yes --wheel-only target/blender-wheel
ci_free target/x86_64-unknown-linux-gnu
.venv-blender/bin/python -m pip install -q --disable-pip-version-check --force-reinstall --no-deps target/blender-wheel/covray-*.whl
.venv-blender/bin/python -m pytest -q tests/blender
ci_free .venv-blender

# The LTS releases the manifest supports (4.2+): the exit tests, which a headless Blender that
# registered covray failed there (4.5 hung at exit, 4.2 crashed; docs/blender.md says why), and
# the export and render smoke tests against that Blender's Cycles: the startup file as it opens
# and with a procedural material, the Principled/Glossy probe, node groups, Voronoi's cells.
lts_tests=(
  tests/blender/test_exit.py
  tests/blender/test_principled_cycles.py
  tests/blender/test_startup_procedural.py
  tests/blender/test_pattern_cycles.py::test_node_groups_are_flattened
)
for lts in 4.2.23 4.5.18; do
  step "Blender ${lts} LTS (.venv-blender-${lts}): exits, exports and renders as Cycles does"
  venv=".venv-blender-${lts}"
  if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
  fi
  "$venv/bin/python" -m pip install -q --disable-pip-version-check "bpy==${lts}" "numpy<2" pytest "openimageio>=3.0,<3.1"
  "$venv/bin/python" -m pip install -q --disable-pip-version-check --force-reinstall --no-deps target/blender-wheel/covray-*.whl
  "$venv/bin/python" -m pytest -q "${lts_tests[@]}"
  # Voronoi hashes its cells as that Blender does (float coordinates before 5.0).
  "$venv/bin/python" -m pytest -q tests/blender/test_nodes_cycles.py -k voronoi
  ci_free "$venv"
done
