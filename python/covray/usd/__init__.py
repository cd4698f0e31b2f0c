"""covray.usd: read a USD stage into a covray scene (``pip install covray[usd]`` for usd-core).

::

    from covray import usd
    import covray

    tr = usd.read_stage("shot.usda", time=12, camera="/World/cam", resolution=(960, 540))
    for line in tr.summary.lines():        # everything not translated, once per kind
        print(line)
    scene = covray.Scene.from_dict(tr.desc)
    result = covray.render(scene, spp=64)

What is read and how (units, axes, lights, materials) is in docs/usd.md. The stage's up axis and
``metersPerUnit`` are converted in one place (:mod:`covray.usd._frame`): covray scenes are Z up
and in metres.
"""

from __future__ import annotations

try:
    import pxr  # noqa: F401
except ImportError as e:  # pragma: no cover - exercised only without the extra
    raise ImportError("covray.usd needs usd-core (Pixar's USD for Python): pip install 'covray[usd]'") from e

from covray.usd._frame import StageFrame
from covray.usd._reader import Translation, UsdReadError, open_stage, read_stage
from covray.usd._summary import MISSING, UNSUPPORTED, Summary

__all__ = [
    "MISSING",
    "UNSUPPORTED",
    "StageFrame",
    "Summary",
    "Translation",
    "UsdReadError",
    "open_stage",
    "read_stage",
]
