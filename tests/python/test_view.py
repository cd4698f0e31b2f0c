"""Scene.with_view: a built scene seen through another camera or film shares everything built,
and renders exactly what a scene built from scratch with that camera renders (the same
sampler and seed, so pixel for pixel: the reference is a full build, not the code under test)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import covray

DEMO = Path(__file__).resolve().parents[2] / "scenes" / "demo.json"


def demo(width: int = 48, height: int = 27) -> dict:
    d = json.loads(DEMO.read_text())
    d["film"].update(width=width, height=height)
    return d


MOVED = {
    "placement": {"look_at": {"origin": [2.5, -5.0, 2.2], "target": [0.0, 0.0, 0.4], "up": [0, 0, 1]}},
    "fov_deg": 45.0,
    "fov_axis": "x",
}


@pytest.mark.parametrize("integrator", ["pt", "cpt", "cbdpt"])
def test_a_moved_camera_renders_as_a_scene_built_with_it(integrator):
    d = demo()
    d["integrator"]["type"] = integrator
    base = covray.Scene.from_dict(d)
    viewed = base.with_view(camera=MOVED)
    ref = covray.Scene.from_dict({**d, "camera": MOVED})
    a = covray.render(viewed, spp=4, threads=2)
    b = covray.render(ref, spp=4, threads=2)
    for name in b.layers:
        np.testing.assert_array_equal(a.layers[name], b.layers[name], err_msg=name)
    # ... and it is another image than the original view's.
    c = covray.render(base, spp=4, threads=2)
    assert not np.array_equal(a.layers["beauty"], c.layers["beauty"])
    assert base.stats["build_seconds"] == viewed.stats["build_seconds"]  # nothing was rebuilt


def test_a_resized_film_renders_as_a_scene_built_with_it():
    d = demo()
    base = covray.Scene.from_dict(d)
    film = {**d["film"], "width": 32, "height": 18}
    viewed = base.with_view(film=film)
    assert (viewed.width, viewed.height) == (32, 18)
    ref = covray.Scene.from_dict({**d, "film": film})
    a, b = covray.render(viewed, spp=2), covray.render(ref, spp=2)
    np.testing.assert_array_equal(a.layers["beauty"], b.layers["beauty"])
    # The original is untouched.
    assert (base.width, base.height) == (48, 27)


def test_an_orthographic_view_of_a_bidirectional_scene_asks_for_a_rebuild():
    d = demo()
    d["integrator"]["type"] = "cbdpt"
    base = covray.Scene.from_dict(d)
    ortho = {**MOVED, "projection": "orthographic", "ortho_size": 6.0}
    with pytest.raises(covray.SceneError, match=r"/integrator/type|/camera/projection"):
        base.with_view(camera=ortho)
    d["integrator"]["type"] = "cpt"
    covray.Scene.from_dict(d).with_view(camera=ortho)  # a unidirectional scene takes it


def test_a_cancelled_sample_range_keeps_no_sums():
    scene = covray.Scene.from_dict(demo(96, 54))
    s = covray.RenderSession(scene, spp=100000, samples=(0, 100000), threads=2)
    s.cancel()
    r = s.wait()
    assert r.stats["cancelled"]
    assert r.sample_ranges is None
    with pytest.raises(ValueError, match="render with samples"):
        covray.RenderResult.merged([r])


def test_bad_views_are_scene_errors_naming_the_field():
    base = covray.Scene.from_dict(demo())
    with pytest.raises(covray.SceneError, match="/camera/fov_deg"):
        base.with_view(camera={**MOVED, "fov_deg": -3.0})
    with pytest.raises(covray.SceneError, match="/film: resolution 0x4"):
        base.with_view(film={"width": 0, "height": 4})
    with pytest.raises(covray.SceneError, match="/camera"):
        base.with_view(camera={"fov": 30})
