"""Runs one function of ``bside`` inside headless Blender: ``python _bootstrap.py NAME OUT KWARGS``.

Registers the in-repo extension (``blender_addon``) as Blender would, then writes the function's
result to ``OUT/NAME.json``. Any exception exits non-zero with the traceback on stderr.
"""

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
    bside.fresh_scene()
    result = getattr(bside, name)(out_dir, **kwargs)
    (out_dir / f"{name}.json").write_text(json.dumps(result))
    bpy.ops.wm.read_factory_settings(use_empty=True)


if __name__ == "__main__":
    main()
