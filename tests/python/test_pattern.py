"""covray.pattern.evaluate: a material's pattern graph at chosen points, outside a render.
The values are checked against closed forms computed here (numpy), and the errors name the
node; Cycles' own evaluation of the same nodes is compared in tests/blender/test_pattern_cycles.py."""

import math

import numpy as np
import pytest

import covray
from covray.pattern import evaluate


def test_math_and_ramp_at_points_are_their_closed_forms():
    nodes = [
        {"id": "tc", "type": "texture_coordinate"},
        {"id": "u", "type": "separate_xyz", "inputs": {"vector": {"node": "tc", "output": "uv"}}},
        {
            "id": "p",
            "type": "math",
            "inputs": {"a": {"node": "u", "output": "x"}, "b": 2.0},
            "params": {"operation": "power"},
        },
        {
            "id": "r",
            "type": "color_ramp",
            "inputs": {"fac": {"node": "p"}},
            "params": {"stops": [[0.25, 0.0, 0.0, 0.0, 1.0], [0.75, 1.0, 0.5, 0.25, 1.0]]},
        },
    ]
    u = np.linspace(0.0, 1.0, 11, dtype=np.float32)
    uv = np.stack([u, np.zeros_like(u)], axis=1)
    mean, var = evaluate(nodes, {"node": "r", "output": "color"}, uv=uv)
    t = np.clip((u.astype(np.float64) ** 2 - 0.25) / 0.5, 0.0, 1.0)
    np.testing.assert_allclose(mean, np.stack([t, 0.5 * t, 0.25 * t], axis=1), atol=1e-6)
    assert np.all(var == 0.0)  # no footprint: a point evaluation


def test_a_footprint_averages_a_ramp_over_its_gaussian():
    """A step (constant ramp at 0.5) of u over a uv footprint of standard deviation s is the
    normal distribution function of (u - 0.5) / s."""
    nodes = [
        {"id": "tc", "type": "texture_coordinate"},
        {"id": "u", "type": "separate_xyz", "inputs": {"vector": {"node": "tc", "output": "uv"}}},
        {
            "id": "r",
            "type": "color_ramp",
            "inputs": {"fac": {"node": "u", "output": "x"}},
            "params": {"interpolation": "constant", "stops": [[0.0, 0, 0, 0, 1], [0.5, 1, 1, 1, 1]]},
        },
    ]
    u = np.linspace(0.3, 0.7, 9, dtype=np.float32)
    s = 0.05
    uv = np.stack([u, np.zeros_like(u)], axis=1)
    cov = np.tile(np.array([s * s, 0.0, 0.0], np.float32), (len(u), 1))
    mean, var = evaluate(nodes, {"node": "r", "output": "color"}, uv=uv, uv_cov=cov)
    want = np.array([0.5 * (1.0 + math.erf((x - 0.5) / (s * math.sqrt(2.0)))) for x in u])
    np.testing.assert_allclose(mean[:, 0], want, atol=1e-4)
    np.testing.assert_allclose(var[:, 0], want * (1.0 - want), atol=1e-4)


def test_noise_is_in_range_and_filtered_noise_keeps_its_mean_and_variance():
    rng = np.random.default_rng(1)
    p = rng.uniform(-50, 50, (4000, 3)).astype(np.float32)
    nodes = [
        {"id": "tc", "type": "texture_coordinate"},
        {
            "id": "n",
            "type": "noise",
            "inputs": {"vector": {"node": "tc", "output": "position"}, "scale": 2.0},
        },
    ]
    mean, _ = evaluate(nodes, {"node": "n", "output": "fac"}, position=p)
    assert mean.shape == (4000, 1)
    assert mean.min() >= 0.0
    assert mean.max() <= 1.0
    assert abs(float(mean.mean()) - 0.5) < 0.01
    # A footprint of many cells: the mean stays 0.5 and the detail moves into the variance.
    wide = np.tile(np.array([25.0, 0, 0, 25.0, 0, 0], np.float32), (len(p), 1))
    m2, v2 = evaluate(nodes, {"node": "n", "output": "fac"}, position=p, position_cov=wide)
    assert float(m2.std()) < 0.25 * float(mean.std())
    assert float(v2.mean()) == pytest.approx(float(mean.var()), rel=0.35)


def test_an_invalid_graph_names_the_node():
    with pytest.raises(covray.SceneError, match=r"/0/params/operation.*node `m`"):
        evaluate([{"id": "m", "type": "math", "params": {"operation": "cube"}}], {"node": "m"})
    with pytest.raises(covray.SceneError, match="unknown node `nowhere`"):
        evaluate([{"id": "m", "type": "math"}], {"node": "nowhere"})
    with pytest.raises(ValueError, match="disagree"):
        evaluate([{"id": "m", "type": "math"}], {"node": "m"}, uv=np.zeros((3, 2)), position=np.zeros((4, 3)))


def test_a_bump_tilts_by_the_height_gradient_and_a_footprint_hands_on_slope_variance():
    # h = 0.5 u on a plane with dp/du = (2, 0, 0): the surface gradient is (0.25, 0, 0), and
    # the normal N - d grad h with distance d = 2.
    nodes = [
        {"id": "tc", "type": "texture_coordinate"},
        {"id": "uv", "type": "separate_xyz", "inputs": {"vector": {"node": "tc", "output": "uv"}}},
        {"id": "h", "type": "math", "inputs": {"a": {"node": "uv", "output": "x"}, "b": 0.5},
         "params": {"operation": "multiply"}},
        {"id": "b", "type": "bump", "inputs": {"height": {"node": "h"}, "distance": 2.0}},
    ]  # fmt: skip
    uv = np.array([[0.3, 0.6], [0.7, 0.1]], np.float32)
    mean, var = evaluate(
        nodes,
        {"node": "b"},
        uv=uv,
        dpdu=np.tile([2.0, 0.0, 0.0], (2, 1)),
        dpdv=np.tile([0.0, 2.0, 0.0], (2, 1)),
    )
    want = np.array([-0.5, 0.0, 1.0]) / np.sqrt(1.25)
    np.testing.assert_allclose(mean, np.tile(want, (2, 1)), atol=1e-3)
    assert np.all(var == 0.0)
    # Fine noise under a footprint of many cells: the normal stays near the surface's and the
    # slopes the footprint averaged away come back as variance on the tangent plane.
    fine = [
        {"id": "tc", "type": "texture_coordinate"},
        {
            "id": "n",
            "type": "noise",
            "inputs": {"vector": {"node": "tc", "output": "position"}, "scale": 50.0},
        },
        {"id": "b", "type": "bump", "inputs": {"height": {"node": "n"}, "distance": 0.01}},
    ]
    p = np.random.default_rng(3).uniform(-1, 1, (64, 3)).astype(np.float32)
    p[:, 2] = 0.0
    cov = np.tile(np.array([0.04, 0, 0, 0.04, 0, 0], np.float32), (64, 1))
    m, v = evaluate(fine, {"node": "b"}, position=p, position_cov=cov)
    assert float(m[:, 2].min()) > 0.99
    assert float(v[:, 0].min()) > 0.0
    assert float(np.abs(v[:, 2]).max()) < 1e-6  # no variance along the normal
    with pytest.raises(ValueError, match="dpdu"):
        evaluate(fine, {"node": "b"}, position=p, dpdu=np.zeros((64, 2)))


def test_a_texture_node_reads_the_named_scene_texture():
    textures = [
        {
            "type": "image",
            "name": "two",
            "color_space": "raw",
            "filter": "nearest",
            "source": {"inline": {"width": 2, "height": 1, "channels": 1, "data": [0.2, 0.9]}},
        }
    ]
    nodes = [{"id": "t", "type": "texture", "params": {"texture": "two"}}]
    uv = np.array([[0.25, 0.5], [0.75, 0.5]], np.float32)
    mean, _ = evaluate(nodes, {"node": "t", "output": "color"}, uv=uv, textures=textures)
    np.testing.assert_allclose(mean[:, 0], [0.2, 0.9], atol=1e-6)
    alpha, _ = evaluate(nodes, {"node": "t", "output": "alpha"}, uv=uv, textures=textures)
    np.testing.assert_allclose(alpha[:, 0], [1.0, 1.0])
    with pytest.raises(covray.SceneError, match="texture `two` is not in the scene"):
        evaluate(nodes, {"node": "t"}, uv=uv)
