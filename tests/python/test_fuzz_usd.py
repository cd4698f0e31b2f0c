"""A bounded run of the USD mutation fuzzer (tests/fuzz/usd_fuzz.py) with fixed seeds: damaged
stages end in a finite image (exit 0 or 2) or in covray's own one-line error (exit 1), never in
a traceback, a panic, a signal, a hang or a NaN pixel. Long campaigns run the script itself
(``python tests/fuzz/usd_fuzz.py --cases 1000``); every failure it finds becomes a regression
test in test_usd_bad_input.py."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fuzz"))

import usd_fuzz

CI_SEEDS = range(24)


def test_fixed_seeds_of_damaged_stages_fail_cleanly() -> None:
    failures = usd_fuzz.campaign(CI_SEEDS, jobs=2)
    report = "\n".join(
        f"seed {c.seed} ({c.integrator}, {c.spp} spp): {'; '.join(c.mutations)}\n  {why[-1200:]}"
        for c, why in failures
    )
    assert not failures, report


def test_the_judge_fails_what_it_must(tmp_path: Path) -> None:
    """The pass/fail rule itself: tracebacks, panics, signals, exit 1 without covray's message
    and a missing image fail; covray's error and a finite image pass."""
    missing = tmp_path / "none.exr"
    assert usd_fuzz.judge(1, "Traceback (most recent call last):\n ValueError", missing)
    assert usd_fuzz.judge(2, "thread 'main' panicked at src/x.rs", missing)
    assert usd_fuzz.judge(-11, "", missing)
    assert usd_fuzz.judge(1, "something broke", missing)
    assert usd_fuzz.judge(0, "", missing)
    assert usd_fuzz.judge(1, "covray: error: s.usda: cannot open the stage", missing) == ""
