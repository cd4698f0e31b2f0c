"""covray's pattern nodes against Blender's own evaluation of the same nodes at the same points.

Blender evaluates each node on a point cloud through Geometry Nodes, whose Noise Texture, Math,
Color Ramp, Map Range, Clamp and Mix share Cycles' definitions (the same Perlin noise and fBm,
the same guarded math); covray evaluates the equivalent graph with ``covray.pattern.evaluate``
at the same points, without footprints. Both read the point's position as the input (x, y, z
as the a, b, c of Math and Clamp)."""

import numpy as np
import pytest

import covray
from covray.pattern import evaluate

RNG = np.random.default_rng(7)
POINTS = {
    "wide": RNG.uniform(-2.5, 2.5, (160, 3)).astype(np.float32),
    "unit": RNG.uniform(-0.15, 1.15, (160, 3)).astype(np.float32),
}

BLENDER_MATH = {"TRUNC": "truncate", "FRACT": "fraction"}
MATH_OPS = [
    "ADD", "SUBTRACT", "MULTIPLY", "DIVIDE", "MULTIPLY_ADD", "POWER", "LOGARITHM", "SQRT",
    "INVERSE_SQRT", "ABSOLUTE", "EXPONENT", "MINIMUM", "MAXIMUM", "LESS_THAN", "GREATER_THAN",
    "SIGN", "COMPARE", "SMOOTH_MIN", "SMOOTH_MAX", "ROUND", "FLOOR", "CEIL", "TRUNC", "FRACT",
    "MODULO", "FLOORED_MODULO", "WRAP", "SNAP", "PINGPONG", "SINE", "COSINE", "TANGENT",
    "ARCSINE", "ARCCOSINE", "ARCTANGENT", "ARCTAN2", "SINH", "COSH", "TANH", "RADIANS", "DEGREES",
]  # fmt: skip
BLENDS = [
    "MIX", "DARKEN", "MULTIPLY", "BURN", "LIGHTEN", "SCREEN", "DODGE", "ADD", "OVERLAY",
    "SOFT_LIGHT", "LINEAR_LIGHT", "DIFFERENCE", "EXCLUSION", "SUBTRACT", "DIVIDE", "HUE",
    "SATURATION", "COLOR", "VALUE",
]  # fmt: skip
STOPS = [[0.2, 0.9, 0.1, 0.0, 1.0], [0.45, 0.1, 0.6, 0.3, 0.5], [0.8, 0.0, 0.2, 1.0, 0.0]]

_NOISE_KEYS = ("dims", "normalize", "w", "scale", "detail", "roughness", "lacunarity", "distortion")
NOISE = [
    dict(zip(_NOISE_KEYS, v, strict=True))
    for v in (
        ("3D", True, 0.0, 1.7, 2.0, 0.5, 2.0, 0.0),
        ("3D", False, 0.0, 3.1, 4.5, 0.62, 2.3, 0.0),
        ("3D", True, 0.0, 2.0, 1.0, 0.5, 2.0, 0.7),
        ("2D", True, 0.0, 4.0, 3.0, 0.4, 1.9, 0.2),
        ("1D", True, 0.37, 6.0, 2.5, 0.5, 2.0, 0.3),
        ("4D", True, 1.3, 1.5, 2.0, 0.55, 2.0, 0.4),
    )
]  # fmt: skip


def _position_nodes():
    return [
        {"id": "tc", "type": "texture_coordinate"},
        {"id": "xyz", "type": "separate_xyz", "inputs": {"vector": {"node": "tc", "output": "position"}}},
    ]


def _xyz(k):
    return {"node": "xyz", "output": "xyz"[k]}


def _covray_graph(case):
    nodes = _position_nodes()
    kind = case["kind"]
    if kind == "noise":
        inputs = {k: case[k] for k in ("w", "scale", "detail", "roughness", "lacunarity", "distortion")}
        inputs["vector"] = {"node": "tc", "output": "position"}
        params = {"dimensions": case["dims"].lower(), "normalize": case["normalize"]}
        nodes.append({"id": "out", "type": "noise", "inputs": inputs, "params": params})
        return nodes, {"node": "out", "output": case["output"].lower()}
    if kind == "math":
        op = BLENDER_MATH.get(case["op"], case["op"].lower())
        inputs = {"a": _xyz(0), "b": _xyz(1), "c": _xyz(2)}
        nodes.append(
            {
                "id": "out",
                "type": "math",
                "inputs": inputs,
                "params": {"operation": op, "clamp": case["clamp"]},
            }
        )
    elif kind == "ramp":
        params = {"interpolation": case["interp"].lower(), "stops": case["stops"]}
        nodes.append({"id": "out", "type": "color_ramp", "inputs": {"fac": _xyz(0)}, "params": params})
        return nodes, {"node": "out", "output": case["output"]}
    elif kind == "map_range":
        names = ("from_min", "from_max", "to_min", "to_max", "steps")
        inputs = {"value": _xyz(0), **dict(zip(names, case["args"], strict=True))}
        params = {"interpolation": case["interp"].lower(), "clamp": case["clamp"]}
        nodes.append({"id": "out", "type": "map_range", "inputs": inputs, "params": params})
    elif kind == "clamp":
        inputs = {"value": _xyz(0), "min": _xyz(1), "max": _xyz(2)}
        mode = {"MINMAX": "min_max", "RANGE": "range"}[case["mode"]]
        nodes.append({"id": "out", "type": "clamp", "inputs": inputs, "params": {"mode": mode}})
    elif kind == "mix":
        nodes.append({"id": "b", "type": "combine_xyz", "inputs": {"x": _xyz(2), "y": _xyz(0), "z": _xyz(1)}})
        inputs = {"factor": _xyz(0), "a": {"node": "tc", "output": "position"}, "b": {"node": "b"}}
        params = {"blend": case["blend"].lower(), "clamp_result": case["clamp_result"]}
        nodes.append({"id": "out", "type": "mix", "inputs": inputs, "params": params})
    return nodes, {"node": "out"}


CASES = (
    [("wide", {"kind": "noise", "output": o, **n}) for n in NOISE for o in ("Fac", "Color")]
    + [("wide", {"kind": "math", "op": op, "clamp": False}) for op in MATH_OPS]
    + [("wide", {"kind": "math", "op": "MULTIPLY", "clamp": True})]
    + [("unit", {"kind": "ramp", "interp": i, "stops": STOPS, "output": o})
       for i in ("LINEAR", "CONSTANT", "EASE") for o in ("color", "alpha")]
    + [("unit", {"kind": "map_range", "interp": i, "clamp": c, "args": [0.2, 0.8, -1.0, 2.0, 3.0]})
       for i in ("LINEAR", "STEPPED", "SMOOTHSTEP", "SMOOTHERSTEP") for c in (True, False)]
    + [("unit", {"kind": "clamp", "mode": m}) for m in ("MINMAX", "RANGE")]
    + [("unit", {"kind": "mix", "blend": b, "clamp_result": False}) for b in BLENDS]
    + [("unit", {"kind": "mix", "blend": "ADD", "clamp_result": True})]
)  # fmt: skip


@pytest.fixture(scope="module")
def blender_values(tmp_path_factory):
    from conftest import nodes_in_blender

    return nodes_in_blender(tmp_path_factory, POINTS, CASES)


def _label(case):
    return "-".join(
        str(v) for k, v in case.items() if k in ("kind", "op", "blend", "interp", "dims", "output", "mode")
    )


@pytest.mark.parametrize(
    ("where", "case"), CASES, ids=[_label(c) + f"-{i}" for i, (_, c) in enumerate(CASES)]
)
def test_node_matches_blender(blender_values, where, case):
    want = np.asarray(blender_values[where][id(case)][0], dtype=np.float64)
    nodes, output = _covray_graph(case)
    got, var = evaluate(nodes, output, position=POINTS[where])
    if want.ndim == 1:
        got = got[:, 0]
    assert np.all(var == 0.0)
    tol = 2e-4 if case["kind"] == "noise" else 2e-5
    scale = np.maximum(1.0, np.abs(want))
    bad = np.abs(got - want) > tol * scale
    assert not bad.any(), (
        f"{int(bad.sum())} of {bad.size} values differ; first at point "
        f"{POINTS[where][np.argwhere(bad)[0][0]]}: covray {got[bad][0]}, Blender {want[bad][0]}"
    )


def test_covray_is_importable_here():
    assert covray.__version__


def test_node_groups_are_flattened(run_blender):
    """A material built through nested node groups (an input fed from outside, one left at the
    group node's value, a reroute inside, the BSDF itself inside a group) exports exactly as the
    same material built flat."""
    r = run_blender("bside_graph:node_groups")
    assert not any("Group" in w for w in r["warnings"]), r["warnings"]
    flat, grouped = r["flat"], r["grouped"]
    for m in (flat, grouped):
        m.pop("name")
    assert grouped == flat, (grouped, flat)
    assert flat["nodes"], flat  # the pattern is there (not the sockets' own values)
