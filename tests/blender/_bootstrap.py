"""Runs one function of ``bside`` inside headless Blender: ``python _bootstrap.py NAME OUT KWARGS``
(``module:NAME`` for a function of another module here, e.g. ``bside_graph:bump_bake``).

Registers the in-repo extension (``blender_addon``) as Blender would, then writes the function's
result to ``OUT/NAME.json``. Any exception exits non-zero with the traceback on stderr.
"""

import importlib
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent.parent))  # the repository root holds blender_addon/
sys.path.insert(0, str(HERE))

import bpy  # noqa: E402
import bside  # noqa: E402


def main() -> None:
    name, out_dir, kwargs = sys.argv[1], Path(sys.argv[2]), json.loads(sys.argv[3])
    module, _, func = name.rpartition(":")
    bside.fresh_scene()
    result = getattr(importlib.import_module(module) if module else bside, func)(out_dir, **kwargs)
    (out_dir / f"{func}.json").write_text(json.dumps(result))
    bpy.ops.wm.read_factory_settings(use_empty=True)


if __name__ == "__main__":
    main()
