"""Farms that exist already, without covray code of their own: the Open Job Description template
(docs/farm/covray-render.openjd.yaml) checked and run on this machine by the openjd CLI, and the
SLURM and PBS adapters (dask-jobqueue), whose submissions are caught by stand-in sbatch/qsub
commands; and the optional denoised layer (Intel Open Image Denoise)."""

from __future__ import annotations

import io
import itertools
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import covray
from covray import cli, cluster
from test_cluster import read_exr, textured_stage

REPO = Path(__file__).resolve().parents[2]
TEMPLATE = REPO / "docs" / "farm" / "covray-render.openjd.yaml"
BIN = Path(sys.executable).parent

pytestmark = [
    pytest.mark.filterwarnings("ignore::ResourceWarning"),
    pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning"),
    pytest.mark.filterwarnings("ignore::DeprecationWarning"),
]


def openjd() -> Path:
    exe = BIN / "openjd"
    if not exe.is_file():
        pytest.fail("openjd-cli is not installed (scripts/test.sh installs it)")
    return exe


def test_the_openjd_template_passes_the_spec_checks():
    r = subprocess.run([openjd(), "check", TEMPLATE], capture_output=True, text=True, timeout=60, check=False)
    assert r.returncode == 0, r.stdout + r.stderr


def test_the_openjd_template_renders_every_frame_as_a_task(tmp_path):
    stage = textured_stage(tmp_path, frames=3)
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ['PATH']}"}
    args = [openjd(), "run", TEMPLATE, "--step", "Render", "-p", f"Stage={stage}",
            "-p", f"Output={tmp_path / 'oj' / 'f.####.exr'}", "-p", "Frames=1-3",
            "-p", "Options=--res 16 12 --spp 2"]  # fmt: skip
    r = subprocess.run(args, capture_output=True, text=True, timeout=300, check=False, env=env)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "Chunks run: 3" in r.stdout or r.stdout.count("wrote ") == 3, r.stdout[-3000:]
    for f in (1, 2, 3):
        assert read_exr(tmp_path / "oj" / f"f.{f:04d}.exr")["R"].shape == (12, 16)
    # A rerun (a farm retrying the job) skips the frames on disk (--resume in the template).
    r = subprocess.run(args, capture_output=True, text=True, timeout=300, check=False, env=env)
    assert r.returncode == 0, r.stdout[-3000:]
    assert r.stdout.count("(--resume); skipped") == 3, r.stdout[-3000:]


def fake_batch_system(folder: Path, submit: str, cancel: str) -> Path:
    """`submit` records the job script it is given and prints a job id; `cancel` does nothing."""
    folder.mkdir()
    script = f'#!/bin/sh\nfor a; do last="$a"; done\ncp "$last" "{folder}/job-$$.sh"\n'
    (folder / submit).write_text(script + 'echo "Submitted batch job 4242"\n')
    (folder / cancel).write_text("#!/bin/sh\nexit 0\n")
    for f in (submit, cancel):
        (folder / f).chmod(0o755)
    return folder


@pytest.mark.parametrize(
    ("kind", "submit", "cancel"), [("slurm", "sbatch", "scancel"), ("pbs", "qsub", "qdel")]
)
def test_slurm_and_pbs_submit_dask_workers_for_the_scheduler(tmp_path, monkeypatch, kind, submit, cancel):
    pytest.importorskip("dask_jobqueue", reason="dask-jobqueue (scripts/test.sh installs it)")
    import dask

    bin_dir = fake_batch_system(tmp_path / "bin", submit, cancel)
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    with dask.config.set({f"jobqueue.{kind}.cores": 2, f"jobqueue.{kind}.memory": "4GiB"}):
        client, close, _threads = cluster.connect(f"{kind}:2")
        try:
            deadline = time.monotonic() + 30
            while len(list(bin_dir.glob("job-*.sh"))) < 2 and time.monotonic() < deadline:
                time.sleep(0.1)
            scripts = [p.read_text() for p in bin_dir.glob("job-*.sh")]
            address = client.scheduler.address
        finally:
            close()
    assert len(scripts) == 2, "two batch jobs for --cluster {kind}:2"
    for s in scripts:
        assert "distributed.cli.dask_worker" in s, s
        assert address in s, s
        assert ("#SBATCH" if kind == "slurm" else "#PBS") in s


def test_cli_progress_lines_come_every_ten_percent_of_small_steps():
    out = io.StringIO()
    bar = cli.Progress(out, "frame 1")
    for k in range(0, 101, 3):
        bar.update(k / 100)
    bar.update(1.0)
    pcts = [
        int(line.split()[1][:-1]) for line in out.getvalue().splitlines() if line.startswith("ALF_PROGRESS")
    ]
    assert (pcts[0], pcts[-1]) == (0, 100)
    # A line each time 10% more is done (the last step, to 100%, may be shorter).
    assert all(10 <= b - a <= 12 for a, b in itertools.pairwise(pcts[:-1])), pcts
    assert len(pcts) >= 10


@pytest.fixture
def denoisable(tmp_path):
    pytest.importorskip("pyoidn", reason="the denoise extra: pip install '.[denoise]'")
    return textured_stage(tmp_path, frames=1)


def test_denoise_adds_a_layer_that_is_closer_to_the_converged_image(denoisable, tmp_path):
    kw = dict(resolution=(48, 32), integrator="pt", threads=2, seed=1)
    ref = covray.render_stage(denoisable, str(tmp_path / "ref.exr"), spp=1024, **kw)
    noisy = covray.render_stage(denoisable, str(tmp_path / "noisy.exr"), spp=4, denoise=True, **kw)
    plain = covray.render_stage(denoisable, str(tmp_path / "plain.exr"), spp=4, **kw)
    assert all(r[0].error is None for r in (ref, noisy, plain))
    r, n, p = (read_exr(tmp_path / f"{x}.exr") for x in ("ref", "noisy", "plain"))
    assert {"denoised.R", "denoised.G", "denoised.B", "denoised.A"} <= set(n)
    # beauty is untouched: the render without --denoise, bit for bit.
    for c in "RGBA":
        np.testing.assert_array_equal(n[c], p[c])
    ref_rgb = np.stack([r[c] for c in "RGB"], -1)
    mse = lambda img: float(np.mean((img - ref_rgb) ** 2))  # noqa: E731
    beauty, denoised = (np.stack([n[f"{pre}{c}"] for c in "RGB"], -1) for pre in ("", "denoised."))
    assert mse(denoised) < 0.5 * mse(beauty), (mse(denoised), mse(beauty))
    np.testing.assert_array_equal(n["denoised.A"], n["A"])


def test_the_cli_says_what_denoise_needs(tmp_path, monkeypatch):
    monkeypatch.setattr("covray.denoise.available", lambda: False)
    code = cli.main(
        ["render", str(textured_stage(tmp_path, frames=1)), "--denoise", "-o", str(tmp_path / "d.exr")]
    )
    assert code == cli.EXIT_ERROR
