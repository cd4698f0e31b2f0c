"""covray's Vector Math, Gradient and Wave textures, RGB Curves, Separate/Combine Color (HSV,
HSL), Gamma, Bright/Contrast and Hue/Saturation/Value against Blender's own evaluation at the
same points, without footprints: Geometry Nodes (whose nodes share Cycles' definitions) on a
point cloud for the nodes it has, a Cycles bake for the colour nodes it lacks
(tests/blender/bside_nodes.py). covray evaluates the equivalent graph with
``covray.pattern.evaluate``."""

from importlib.metadata import version

import numpy as np
import pytest

from covray.pattern import evaluate

RNG = np.random.default_rng(11)
POINTS = {
    "wide": RNG.uniform(-2.5, 2.5, (160, 3)).astype(np.float32),
    "unit": RNG.uniform(-0.15, 1.15, (160, 3)).astype(np.float32),
    # Colours inside the curves' x range (Cycles' baked table and Geometry Nodes' exact curve
    # extend beyond it differently: the table's end secant, the curve's end handle), and hues.
    "inside": RNG.uniform(0.0, 1.0, (160, 3)).astype(np.float32),
}

VECTOR_OPS = [
    "ADD", "SUBTRACT", "MULTIPLY", "DIVIDE", "MULTIPLY_ADD", "CROSS_PRODUCT", "PROJECT", "REFLECT",
    "REFRACT", "FACEFORWARD", "DOT_PRODUCT", "DISTANCE", "LENGTH", "SCALE", "NORMALIZE", "SNAP",
    "FLOOR", "CEIL", "MODULO", "WRAP", "FRACTION", "ABSOLUTE", "MINIMUM", "MAXIMUM", "SINE",
    "COSINE", "TANGENT",
]  # fmt: skip
SCALAR_OPS = {"DOT_PRODUCT", "DISTANCE", "LENGTH"}
GRADIENTS = ["LINEAR", "QUADRATIC", "EASING", "DIAGONAL", "SPHERICAL", "QUADRATIC_SPHERE", "RADIAL"]
_WAVE_IN = {"Scale": 1.3, "Distortion": 0.0, "Detail": 2.0, "Detail Scale": 1.0, "Detail Roughness": 0.5}
WAVES = [
    {"wave_type": w, "profile": p, "bands": b, "rings": r, "inputs": {**_WAVE_IN, "Phase Offset": 0.4}}
    for w, b, r in (
        ("BANDS", "X", "X"), ("BANDS", "DIAGONAL", "X"), ("RINGS", "X", "Z"), ("RINGS", "X", "SPHERICAL")
    )
    for p in ("SIN", "SAW", "TRI")
] + [
    {"wave_type": "BANDS", "profile": "SIN", "bands": "Y", "rings": "X",
     "inputs": {**_WAVE_IN, "Distortion": 2.5, "Detail": 3.0, "Detail Scale": 1.7, "Phase Offset": 0.0}},
    {"wave_type": "RINGS", "profile": "TRI", "bands": "X", "rings": "Y",
     "inputs": {**_WAVE_IN, "Distortion": 1.2, "Detail": 1.5, "Detail Scale": 0.8, "Phase Offset": 1.0}},
]  # fmt: skip

_VORONOI_IN = {"Scale": 1.7, "Detail": 0.0, "Roughness": 0.5, "Lacunarity": 2.0, "Randomness": 0.8}
VORONOI = (
    [{"dims": d, "feature": "F1", "metric": "EUCLIDEAN", "normalize": False, "inputs": _VORONOI_IN,
      "output": o}
     for d in ("1D", "2D", "3D", "4D") for o in ("Distance", "Color", "Position", "W")
     if (o != "Position" or d != "1D") and (o != "W" or d in ("1D", "4D"))]  # the sockets each shows
    + [{"dims": "3D", "feature": f, "metric": m, "normalize": False,
        "inputs": {**_VORONOI_IN, "Exponent": 1.5}, "output": "Distance"}
       for f in ("F1", "F2") for m in ("MANHATTAN", "CHEBYCHEV", "MINKOWSKI")]
    + [{"dims": d, "feature": f, "metric": "EUCLIDEAN", "normalize": False,
        "inputs": {**_VORONOI_IN, "Smoothness": 0.6}, "output": o}
       for d in ("1D", "2D", "3D", "4D") for f, o in (("SMOOTH_F1", "Distance"), ("SMOOTH_F1", "Color"),
                                          ("DISTANCE_TO_EDGE", "Distance"), ("N_SPHERE_RADIUS", "Radius"))]
    + [{"dims": "3D", "feature": f, "metric": "EUCLIDEAN", "normalize": True,
        "inputs": {**_VORONOI_IN, "Detail": 2.5, "Roughness": 0.6, "Lacunarity": 2.2}, "output": o}
       for f, o in (("F1", "Distance"), ("F2", "Color"), ("DISTANCE_TO_EDGE", "Distance"),
                    ("F1", "Position"))]
)  # fmt: skip

CASES = (
    [("wide", {"kind": "vector_math", "op": op, "output": "value" if op in SCALAR_OPS else "vector"})
     for op in VECTOR_OPS]
    + [(where, {"kind": "gradient", "type": t}) for t in GRADIENTS for where in ("unit", "wide")]
    + [("wide", {"kind": "wave", **w}) for w in WAVES]
    + [("wide", {"kind": "voronoi", **v}) for v in VORONOI]
    + [("unit", {"kind": "separate_color", "mode": m, "channel": c})
       for m in ("HSV", "HSL") for c in ("Red", "Green", "Blue")]
    # Hues in [0, 1]: beyond it Cycles' HSV to RGB (the sector of floor(6h)) and Geometry
    # Nodes' (a triangle wave of h) part ways; covray follows Cycles.
    + [("inside", {"kind": "combine_color", "mode": m}) for m in ("HSV", "HSL")]
    + [("inside", {"kind": "rgb_curves", "extend": e, "fac": 0.8}) for e in ("HORIZONTAL", "EXTRAPOLATED")]
)  # fmt: skip


def _position_nodes():
    return [
        {"id": "tc", "type": "texture_coordinate"},
        {"id": "xyz", "type": "separate_xyz", "inputs": {"vector": {"node": "tc", "output": "position"}}},
    ]


def _xyz(k):
    return {"node": "xyz", "output": "xyz"[k]}


POSITION = {"node": "tc", "output": "position"}
WAVE_NAMES = {
    "Scale": "scale", "Distortion": "distortion", "Detail": "detail", "Detail Scale": "detail_scale",
    "Detail Roughness": "detail_roughness", "Phase Offset": "phase",
}  # fmt: skip


def _covray_graph(case, table):
    nodes = _position_nodes()
    kind = case["kind"]
    if kind == "vector_math":
        for ident, order in (("b", (2, 0, 1)), ("c", (1, 2, 0))):
            inputs = {axis: _xyz(k) for axis, k in zip("xyz", order, strict=True)}
            nodes.append({"id": ident, "type": "combine_xyz", "inputs": inputs})
        inputs = {"a": POSITION, "b": {"node": "b"}, "c": {"node": "c"}, "scale": _xyz(0)}
        nodes.append(
            {
                "id": "out",
                "type": "vector_math",
                "inputs": inputs,
                "params": {"operation": case["op"].lower()},
            }
        )
        return nodes, {"node": "out", "output": case["output"]}
    if kind == "gradient":
        params = {"gradient_type": case["type"].lower()}
        nodes.append({"id": "out", "type": "gradient", "inputs": {"vector": POSITION}, "params": params})
        return nodes, {"node": "out", "output": "fac"}
    if kind == "wave":
        inputs = {WAVE_NAMES[k]: v for k, v in case["inputs"].items()}
        inputs["vector"] = POSITION
        params = {
            "wave_type": case["wave_type"].lower(),
            "bands_direction": case["bands"].lower(),
            "rings_direction": case["rings"].lower(),
            "profile": {"SIN": "sine", "SAW": "saw", "TRI": "triangle"}[case["profile"]],
        }
        nodes.append({"id": "out", "type": "wave", "inputs": inputs, "params": params})
        return nodes, {"node": "out", "output": "fac"}
    if kind == "voronoi":
        names = {"Scale": "scale", "Detail": "detail", "Roughness": "roughness", "Lacunarity": "lacunarity"}
        names.update({"Smoothness": "smoothness", "Exponent": "exponent", "Randomness": "randomness"})
        inputs = {names[k]: v for k, v in case["inputs"].items()}
        inputs.update({"vector": POSITION, "w": _xyz(2)})
        params = {
            "dimensions": case["dims"].lower(),
            "feature": case["feature"].lower(),
            "distance": case["metric"].lower(),
            "normalize": case["normalize"],
            # Blender 5 hashes 2D-4D cells by their integer coordinates, Blender 4 by floats.
            "hash": "pcg" if int(version("bpy").split(".")[0]) >= 5 else "float",
        }
        nodes.append({"id": "out", "type": "voronoi", "inputs": inputs, "params": params})
        return nodes, {"node": "out", "output": case["output"].lower()}
    mode = case.get("mode", "").lower()
    if kind == "separate_color":
        nodes.append({"id": "out", "type": f"separate_{mode}", "inputs": {"color": POSITION}})
        channel = mode[("Red", "Green", "Blue").index(case["channel"])]
        return nodes, {"node": "out", "output": channel}
    if kind == "combine_color":
        inputs = {name: _xyz(k) for k, name in enumerate(mode)}
        nodes.append({"id": "out", "type": f"combine_{mode}", "inputs": inputs})
        return nodes, {"node": "out"}
    assert kind == "rgb_curves"
    assert table is not None
    inputs = {"fac": case["fac"], "color": POSITION}
    nodes.append({"id": "out", "type": "rgb_curves", "inputs": inputs, "params": table})
    return nodes, {"node": "out"}


@pytest.fixture(scope="module")
def blender_values(tmp_path_factory):
    from conftest import nodes_in_blender

    return nodes_in_blender(tmp_path_factory, POINTS, CASES)


def _label(case):
    keys = ("kind", "op", "type", "wave_type", "profile", "bands", "rings", "mode", "channel", "extend")
    keys += ("dims", "feature", "metric", "output")
    return "-".join(str(v) for k, v in case.items() if k in keys)


def _assert_close(got, want, tol, where):
    scale = np.maximum(1.0, np.abs(want))
    bad = np.abs(got - want) > tol * scale
    assert not bad.any(), (
        f"{int(bad.sum())} of {bad.size} values differ; first at {where[np.argwhere(bad)[0][0]]}: "
        f"covray {got[bad][0]}, Blender {want[bad][0]}"
    )


@pytest.mark.parametrize(
    ("where", "case"), CASES, ids=[_label(c) + f"-{i}" for i, (_, c) in enumerate(CASES)]
)
def test_node_matches_blender(blender_values, where, case):
    values, table = blender_values[where][id(case)]
    want = np.asarray(values, dtype=np.float64)
    nodes, output = _covray_graph(case, table)
    got, var = evaluate(nodes, output, position=POINTS[where])
    if want.ndim == 1:
        got = got[:, 0]
    assert np.all(var == 0.0)
    # Wave distortion sums noise octaves (as the Noise node's tolerance); RGB Curves: covray
    # and Cycles interpolate a 257-sample table, Geometry Nodes evaluates the Bezier curve.
    tol = {"rgb_curves": 2e-3, "wave": 2e-4}.get(case["kind"], 2e-5)
    if case["kind"] == "vector_math" and case["op"] == "TANGENT":
        tol = 2e-4  # tan near its poles magnifies the last bit of the argument
    _assert_close(got, want, tol, POINTS[where])


COLOR_CASES = [
    {"node": "ShaderNodeGamma", "inputs": {"Gamma": 2.2}},
    {"node": "ShaderNodeGamma", "inputs": {"Gamma": 0.45}},
    {"node": "ShaderNodeBrightContrast", "inputs": {"Bright": 0.1, "Contrast": 0.6}},
    {"node": "ShaderNodeBrightContrast", "inputs": {"Bright": -0.2, "Contrast": -0.4}},
    {"node": "ShaderNodeHueSaturation", "inputs": {"Hue": 0.3, "Saturation": 1.4, "Value": 0.8, "Fac": 0.9}},
    {"node": "ShaderNodeHueSaturation", "inputs": {"Hue": 0.5, "Saturation": 0.5, "Value": 1.2, "Fac": 1.0}},
]
_COLOR_GRAPH = {
    "ShaderNodeGamma": ("gamma", {"Gamma": "gamma"}),
    "ShaderNodeBrightContrast": ("bright_contrast", {"Bright": "bright", "Contrast": "contrast"}),
    "ShaderNodeHueSaturation": (
        "hue_saturation",
        {"Hue": "hue", "Saturation": "saturation", "Value": "value", "Fac": "fac"},
    ),
}


def test_color_nodes_match_a_cycles_bake(run_blender):
    """Gamma, Bright/Contrast and Hue/Saturation/Value of 256 random colours (some negative,
    some above 1), baked by Cycles texel by texel, against covray's nodes on the same colours."""
    r = run_blender("bside_nodes:color_nodes_baked", cases=COLOR_CASES)
    colors = np.asarray(r["inputs"], dtype=np.float32).reshape(-1, 3)
    for case, baked in zip(COLOR_CASES, r["baked"], strict=True):
        kind, names = _COLOR_GRAPH[case["node"]]
        inputs = {names[k]: v for k, v in case["inputs"].items()}
        inputs["color"] = POSITION
        nodes = [{"id": "tc", "type": "texture_coordinate"}, {"id": "out", "type": kind, "inputs": inputs}]
        got, _ = evaluate(nodes, {"node": "out"}, position=colors)
        want = np.asarray(baked, dtype=np.float64).reshape(-1, 3)
        _assert_close(got, want, 2e-5, colors)


BRICK_CASES = [
    {"node": "ShaderNodeTexBrick", "socket": "Vector", "output": o, "inputs": ins, "props": props}
    for ins, props in (
        ({"Scale": 2.0, "Mortar Size": 0.04, "Mortar Smooth": 0.3, "Bias": 0.1}, {}),
        (
            {"Scale": 3.0, "Mortar Size": 0.02, "Mortar Smooth": 0.0, "Brick Width": 0.4, "Row Height": 0.3},
            {"offset": 0.3, "offset_frequency": 3, "squash": 0.6, "squash_frequency": 2},
        ),
    )
    for o in ("Color", "Fac")
]
_BRICK_NAMES = {
    "Scale": "scale", "Mortar Size": "mortar_size", "Mortar Smooth": "mortar_smooth", "Bias": "bias",
    "Brick Width": "brick_width", "Row Height": "row_height",
}  # fmt: skip


def test_brick_matches_a_cycles_bake(run_blender):
    """Brick Texture at 256 random points (the Vector an image of random coordinates, exact per
    texel), two walls (offset and squashed rows, sharp and smoothed mortar), baked by Cycles,
    against covray's node at the same points."""
    r = run_blender("bside_nodes:color_nodes_baked", cases=BRICK_CASES, low=-3.0, high=3.0)
    points = np.asarray(r["inputs"], dtype=np.float32).reshape(-1, 3)
    for case, baked in zip(BRICK_CASES, r["baked"], strict=True):
        inputs = {_BRICK_NAMES[k]: v for k, v in case["inputs"].items()}
        inputs.update({k: float(v) for k, v in case["props"].items()})
        inputs["vector"] = POSITION
        nodes = [{"id": "tc", "type": "texture_coordinate"}, {"id": "out", "type": "brick", "inputs": inputs}]
        got, _ = evaluate(nodes, {"node": "out", "output": case["output"].lower()}, position=points)
        want = np.asarray(baked, dtype=np.float64).reshape(-1, 3)
        if case["output"] == "Fac":
            got, want = got[:, 0], want[:, 0]
        _assert_close(got, want, 2e-5, points)
