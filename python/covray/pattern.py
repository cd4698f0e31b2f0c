"""Pattern graphs outside a render: evaluate a material's nodes at chosen points.

    import numpy as np
    from covray.pattern import evaluate

    nodes = [
        {"id": "coords", "type": "texture_coordinate"},
        {"id": "n", "type": "noise",
         "inputs": {"vector": {"node": "coords", "output": "position"}, "scale": 4}},
    ]
    mean, var = evaluate(nodes, {"node": "n", "output": "fac"}, position=np.random.rand(100, 3))

The nodes are those of a material's ``nodes`` list (docs/pattern_graph.md). Each point may
carry a footprint, ``uv_cov`` (uu, uv, vv per point) or ``position_cov`` (xx, xy, xz, yy, yz, zz:
the footprint on the tangent plane in world space); without one a node evaluates at the point,
as Cycles does. ``mean`` is what a render reads; ``var`` is the variance the footprint averaged
away (zero at a point). ``normal`` (default +z) is also the geometric normal; a Bump node steps
along ``dpdu`` and ``dpdv`` (the surface's derivatives; without them the uv stays fixed), and
its ``normal`` output's ``var`` is the slope variance it hands the lobe. ``textures`` are the
scene textures (SceneDesc ``textures`` entries) that ``texture`` nodes name; one that cannot be
loaded raises :class:`covray.SceneError`.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import numpy.typing as npt

from covray import _native

__all__ = ["evaluate"]


def _rows(a: Any, width: int, name: str) -> npt.NDArray[np.float32] | None:
    if a is None:
        return None
    a = np.ascontiguousarray(np.asarray(a, dtype=np.float32))
    if a.ndim != 2 or a.shape[1] != width:
        raise ValueError(f"{name} must be an (N, {width}) array, not of shape {a.shape}")
    return a


def evaluate(
    nodes: list[dict[str, Any]],
    output: dict[str, Any],
    *,
    uv: Any = None,
    position: Any = None,
    normal: Any = None,
    uv_cov: Any = None,
    position_cov: Any = None,
    dpdu: Any = None,
    dpdv: Any = None,
    textures: list[dict[str, Any]] | None = None,
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """Evaluates ``output`` (``{"node": id, "output": name}``) of ``nodes`` at N points;
    returns ``(mean, var)``, each (N, 1) for a float output and (N, 3) otherwise. Raises
    :class:`covray.SceneError` naming the node for an invalid graph."""
    arrays = {
        "uv": _rows(uv, 2, "uv"),
        "position": _rows(position, 3, "position"),
        "normal": _rows(normal, 3, "normal"),
        "uv_cov": _rows(uv_cov, 3, "uv_cov"),
        "position_cov": _rows(position_cov, 6, "position_cov"),
        "dpdu": _rows(dpdu, 3, "dpdu"),
        "dpdv": _rows(dpdv, 3, "dpdv"),
    }
    sizes = {a.shape[0] for a in arrays.values() if a is not None}
    if len(sizes) > 1:
        raise ValueError(f"the point arrays disagree on the number of points: {sorted(sizes)}")
    n = sizes.pop() if sizes else 1
    tex = json.dumps(textures) if textures is not None else None
    return _native._evaluate_pattern(json.dumps(nodes), json.dumps(output), n, **arrays, textures_json=tex)
