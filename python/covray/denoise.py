"""An optional denoised layer: Intel Open Image Denoise (``pip install pyoidn``) on the beauty
pass, guided by the albedo and normal passes.

It is an extra layer, ``denoised`` (RGBA: the denoised colour with beauty's alpha), written
beside ``beauty`` and never in its place: beauty stays the unbiased estimate that merges,
compares and converges. OIDN's ``RT`` filter takes HDR colour, albedo in [0, 1] and normals
in [-1, 1]; the auxiliary passes are noisy too (antialiasing, depth of field), so OIDN
prefilters them (``clean_aux`` off).
"""

from __future__ import annotations

from typing import Any

import numpy as np


def available() -> bool:
    """True when pyoidn can be imported."""
    try:
        import pyoidn  # noqa: F401
    except ImportError:
        return False
    return True


def denoise_layers(layers: dict[str, Any]) -> Any:
    """The ``denoised`` RGBA layer from a result's ``beauty``, ``albedo`` and ``normal``.
    Raises RuntimeError naming what is missing (pyoidn, or a pass)."""
    try:
        import pyoidn
    except ImportError as e:
        raise RuntimeError(f"--denoise needs Intel Open Image Denoise: pip install pyoidn ({e})") from e
    beauty = layers.get("beauty")
    if beauty is None:
        raise RuntimeError("--denoise needs the beauty pass")
    color = np.ascontiguousarray(np.nan_to_num(beauty[..., :3], nan=0.0, posinf=0.0, neginf=0.0))
    color = np.maximum(color, 0.0, dtype=np.float32)
    aux = {}
    if "albedo" in layers and "normal" in layers:
        aux["albedo"] = np.ascontiguousarray(np.clip(layers["albedo"], 0.0, 1.0), dtype=np.float32)
        aux["normal"] = np.ascontiguousarray(np.clip(layers["normal"], -1.0, 1.0), dtype=np.float32)
    out = pyoidn.denoise(color, aux.get("albedo"), aux.get("normal"), hdr=True)
    rgba = np.empty(beauty.shape, dtype=np.float32)
    rgba[..., :3] = out
    rgba[..., 3] = beauty[..., 3]
    return rgba
