"""A bounded run of the Blender export fuzzer (tests/fuzz/blender_fuzz.py) with fixed seeds:
Blender's factory startup file plus textured, grouped, subdivided and emissive content, damaged
by one to four seeded mutations, renders to a finite image or stops at covray's own one-line
error; never an exporter exception, a caught panic, a crash, a hang or a NaN pixel. Campaigns run
the script itself (``python tests/fuzz/blender_fuzz.py --cases 1000``); what they find becomes a
regression test in test_export.py."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fuzz"))

import blender_fuzz

CI_SEEDS = list(range(40))


def test_fixed_seeds_of_damaged_blender_data_fail_cleanly() -> None:
    failing = blender_fuzz.run(sys.executable, CI_SEEDS)
    report = "\n".join(
        f"seed {c['seed']}: {c['mutations']}\n  " + "\n  ".join(c["failures"]) for c in failing
    )
    assert not failing, report


def test_the_judge_fails_what_it_must() -> None:
    ok = [("WARNING", "covray: light 'L': non-finite power (skipped)")]
    assert blender_fuzz.judge(ok, [], True, True, True) == []
    assert (
        blender_fuzz.judge([("ERROR", "covray: the scene has no active camera")], ["x"], True, False, None)
        == []
    )
    assert blender_fuzz.judge([], ["Error: Image too small"], False, False, None) == []  # Blender refused
    assert blender_fuzz.judge([("ERROR", "covray: internal error: KeyError: 'x'")], [], True, False, None)
    assert blender_fuzz.judge([("ERROR", "covray: InternalError: covray panicked")], [], True, False, None)
    assert blender_fuzz.judge([("ERROR", "covray: SceneError: 2 errors:\n /a\n /b")], [], True, False, None)
    assert blender_fuzz.judge(ok, [], True, True, False)  # NaN pixels
    assert blender_fuzz.judge(ok, [], True, True, None)  # unreadable image
    assert blender_fuzz.judge(ok, [], True, False, None)  # no image and no error
