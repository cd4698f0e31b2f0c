"""Regenerates blender_export.usda with Blender's own USD exporter (needs bpy, e.g. the peers venv).

    /work/.peers-venv/bin/python tests/usd/make_blender_fixture.py

A cube, a UV sphere (16 x 8), a plane with a Principled material, a camera and a sun, exported
with Blender's defaults (Blender writes Z-up stages in metres, meshes with faceVarying uvs).
"""

from __future__ import annotations

import sys
from pathlib import Path

import bpy

out = Path(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).with_name("blender_export.usda"))
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.mesh.primitive_cube_add(size=2.0, location=(0, 0, 1))
bpy.ops.mesh.primitive_uv_sphere_add(segments=16, ring_count=8, radius=0.7, location=(2.5, 0, 0.7))
bpy.ops.mesh.primitive_plane_add(size=10.0)
mat = bpy.data.materials.new("floor")
mat.use_nodes = True
bsdf = mat.node_tree.nodes["Principled BSDF"]
bsdf.inputs["Base Color"].default_value = (0.8, 0.2, 0.1, 1.0)
bsdf.inputs["Roughness"].default_value = 0.3
bpy.context.active_object.data.materials.append(mat)
bpy.ops.object.camera_add(location=(7, -7, 5), rotation=(1.1, 0, 0.785))
bpy.context.scene.camera = bpy.context.active_object
bpy.ops.object.light_add(type="SUN", location=(0, 0, 10))
bpy.ops.wm.usd_export(filepath=str(out), export_materials=True)
print(out)
