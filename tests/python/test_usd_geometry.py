"""USD geometry: triangulation, holes, winding, primvar interpolation, subsets, implicit prims,
transforms, up axis and units, visibility and purpose, instancing, time samples."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade

from covray import usd
from usd_helpers import (
    bind,
    instance_of,
    matrix,
    mesh_by_name,
    new_stage,
    preview_material,
    quad_mesh,
    tri_normals,
)


def read(stage, **kw):
    kw.setdefault("resolution", (16, 16))
    return usd.read_stage(stage, **kw)


def test_ngons_are_fan_triangulated_and_holes_dropped():
    s = new_stage()
    m = UsdGeom.Mesh.Define(s, "/m")
    # A pentagon, a quad and a triangle; the quad is a hole.
    m.CreatePointsAttr(
        [(0, 0, 0), (2, 0, 0), (3, 1, 0), (1, 2, 0), (-1, 1, 0), (5, 0, 0), (6, 0, 0), (6, 1, 0), (5, 1, 0)]
    )
    m.CreateFaceVertexCountsAttr([5, 4, 3])
    m.CreateFaceVertexIndicesAttr([0, 1, 2, 3, 4, 5, 6, 7, 8, 0, 1, 3])
    m.CreateHoleIndicesAttr([1])
    m.CreateSubdivisionSchemeAttr("none")
    d = read(s).desc
    mesh = mesh_by_name(d, "/m")
    idx = np.asarray(mesh["indices"]).reshape(-1, 3)
    assert idx.shape == (3 + 1, 3)
    assert idx[:3].tolist() == [[0, 1, 2], [0, 2, 3], [0, 3, 4]]
    assert not np.isin(idx, [5, 6, 7, 8]).any()
    # Right-handed CCW faces face +Z.
    assert np.allclose(tri_normals(mesh)[:, 2], 1.0)


def test_left_handed_orientation_flips_the_winding():
    s = new_stage()
    m = quad_mesh(s, "/m")
    m.CreateOrientationAttr(UsdGeom.Tokens.leftHanded)
    mesh = mesh_by_name(read(s).desc, "/m")
    assert np.allclose(tri_normals(mesh)[:, 2], -1.0)


@pytest.mark.parametrize("interp", ["constant", "uniform", "vertex", "faceVarying"])
def test_normals_and_indexed_st_with_every_interpolation(interp):
    s = new_stage()
    m = UsdGeom.Mesh.Define(s, "/m")
    m.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0), (2, 1, 0)])
    m.CreateFaceVertexCountsAttr([4, 4])
    m.CreateFaceVertexIndicesAttr([0, 1, 2, 3, 1, 4, 5, 2])
    m.CreateSubdivisionSchemeAttr("none")
    n_elems = {"constant": 1, "uniform": 2, "vertex": 6, "faceVarying": 8}[interp]
    normals = [(0.0, float(k) / 10, 1.0) for k in range(n_elems)]
    pv = UsdGeom.PrimvarsAPI(m).CreatePrimvar("normals", Sdf.ValueTypeNames.Normal3fArray, interp)
    pv.Set(normals)
    # st indexed faceVarying: face 0 uses uv table entries 0..3, face 1 uses 1, 4, 5, 2.
    st = UsdGeom.PrimvarsAPI(m).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, "faceVarying")
    st.Set([(0, 0), (0.5, 0), (0.5, 1), (0, 1), (1, 0), (1, 1)])
    st.SetIndices([0, 1, 2, 3, 1, 4, 5, 2])
    mesh = mesh_by_name(read(s).desc, "/m")
    p = np.asarray(mesh["positions"]).reshape(-1, 3)
    uv = np.asarray(mesh["uvs"]).reshape(-1, 2)
    n = np.asarray(mesh["normals"]).reshape(-1, 3)
    # The uv of every vertex is x / 2 (that is how the table was built).
    assert np.allclose(uv[:, 0], p[:, 0] / 2)
    assert np.allclose(uv[:, 1], p[:, 1])
    idx = np.asarray(mesh["indices"]).reshape(-1, 3)
    assert idx.shape == (4, 3)
    if interp == "uniform":
        tri_face = np.repeat([0, 1], 2)
        assert np.allclose(n[idx][:, :, 1], (tri_face / 10)[:, None])
    if interp == "constant":
        assert np.allclose(n[:, 1], 0.0)


def test_geom_subsets_give_face_materials():
    s = new_stage()
    m = UsdGeom.Mesh.Define(s, "/m")
    m.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0), (2, 1, 0)])
    m.CreateFaceVertexCountsAttr([4, 4])
    m.CreateFaceVertexIndicesAttr([0, 1, 2, 3, 1, 4, 5, 2])
    red = preview_material(s, "/red", diffuseColor=(1.0, 0.0, 0.0))
    blue = preview_material(s, "/blue", diffuseColor=(0.0, 0.0, 1.0))
    bind(m, red)
    sub = UsdShade.MaterialBindingAPI(m.GetPrim()).CreateMaterialBindSubset("right", [1])
    bind(sub.GetPrim(), blue)
    d = read(s).desc
    mesh = mesh_by_name(d, "/m")
    assert np.asarray(mesh["face_materials"]).tolist() == [0, 0, 1, 1]
    assert instance_of(d, "/m")["materials"] == ["/red", "/blue"]


def test_implicit_prims_are_tessellated_and_shared():
    s = new_stage()
    for k in range(2):
        sp = UsdGeom.Sphere.Define(s, f"/ball{k}")
        sp.CreateRadiusAttr(2.0)
        UsdGeom.XformCommonAPI(sp).SetTranslate(Gf.Vec3d(10 * k, 0, 0))
    UsdGeom.Cube.Define(s, "/cube").CreateSizeAttr(3.0)
    cyl = UsdGeom.Cylinder.Define(s, "/cyl")
    cyl.CreateAxisAttr("X")
    cyl.CreateHeightAttr(4.0)
    for t in ("Cone", "Capsule", "Plane"):
        s.DefinePrim(f"/{t.lower()}", t)
    tr = read(s)
    d = tr.desc
    assert len(d["instances"]) == 7
    assert len(d["meshes"]) == 6  # the two spheres share one mesh
    ball = mesh_by_name(d, instance_of(d, "/ball0")["mesh"])
    assert instance_of(d, "/ball1")["mesh"] == ball["name"]
    r = np.linalg.norm(np.asarray(ball["positions"]).reshape(-1, 3), axis=1)
    assert np.allclose(r, 2.0, atol=1e-5)
    # Outward winding everywhere.
    p = np.asarray(ball["positions"]).reshape(-1, 3)
    t = np.asarray(ball["indices"]).reshape(-1, 3)
    assert (np.einsum("ij,ij->i", tri_normals(ball), p[t].mean(axis=1)) > 0).all()
    cube = mesh_by_name(d, instance_of(d, "/cube")["mesh"])
    assert np.allclose(np.abs(np.asarray(cube["positions"])).max(), 1.5)
    cp = np.asarray(mesh_by_name(d, instance_of(d, "/cyl")["mesh"])["positions"]).reshape(-1, 3)
    assert np.isclose(cp[:, 0].max(), 2.0)
    assert np.isclose(np.hypot(cp[:, 1], cp[:, 2]).max(), 1.0)
    assert np.allclose(matrix(instance_of(d, "/ball1"))[:3, 3], [10, 0, 0])


def test_y_up_centimetres_become_z_up_metres():
    s = new_stage(up="Y", mpu=0.01)
    x = UsdGeom.Xform.Define(s, "/x")
    UsdGeom.XformCommonAPI(x).SetTranslate(Gf.Vec3d(0, 100, 0))  # 1 m up in a Y-up cm stage
    quad_mesh(s, "/x/m")
    d = read(s).desc
    w = matrix(instance_of(d, "/x/m"))
    assert np.allclose(w @ [0, 0, 0, 1], [0, 0, 1, 1])
    assert np.allclose(w @ [0, 1, 0, 0], [0, 0, 0.01, 0])  # stage +Y is covray +Z
    assert np.allclose(w @ [0, 0, 1, 0], [0, -0.01, 0, 0])  # stage +Z is covray -Y


def test_invisible_proxy_and_guide_prims_are_not_rendered():
    s = new_stage()
    quad_mesh(s, "/shown")
    UsdGeom.Imageable(
        quad_mesh(s, "/hidden/m").GetPrim().GetParent() if False else s.DefinePrim("/hidden", "Xform")
    )
    quad_mesh(s, "/hidden/m")
    UsdGeom.Imageable(s.GetPrimAtPath("/hidden")).MakeInvisible()
    quad_mesh(s, "/proxy").CreatePurposeAttr("proxy")
    quad_mesh(s, "/guide").CreatePurposeAttr("guide")
    quad_mesh(s, "/render").CreatePurposeAttr("render")
    names = sorted(i["name"] for i in read(s).desc["instances"])
    assert names == ["/render", "/shown"]


def test_instanceable_prims_share_one_mesh(tmp_path):
    s = new_stage()
    proto = s.DefinePrim("/protos/thing", "Xform")
    quad_mesh(s, "/protos/thing/m")
    s.GetPrimAtPath("/protos").SetSpecifier(Sdf.SpecifierClass)
    for k in range(3):
        p = s.DefinePrim(f"/inst{k}", "Xform")
        p.GetReferences().AddInternalReference(proto.GetPath())
        p.SetInstanceable(True)
        UsdGeom.XformCommonAPI(p).SetTranslate(Gf.Vec3d(k, 0, 0))
    d = read(s).desc
    assert len(d["meshes"]) == 1
    assert len(d["instances"]) == 3
    xs = sorted(matrix(i)[0, 3] for i in d["instances"])
    assert np.allclose(xs, [0, 1, 2])


def test_point_instancer_instances_prototypes():
    s = new_stage()
    pi = UsdGeom.PointInstancer.Define(s, "/pi")
    quad_mesh(s, "/pi/protos/a")
    UsdGeom.Sphere.Define(s, "/pi/protos/b")
    pi.CreatePrototypesRel().SetTargets(["/pi/protos/a", "/pi/protos/b"])
    pi.CreateProtoIndicesAttr([0, 1, 0, 1])
    pi.CreatePositionsAttr([(0, 0, 0), (1, 0, 0), (2, 0, 0), (3, 0, 0)])
    pi.CreateScalesAttr([(1, 1, 1), (1, 1, 1), (2, 2, 2), (1, 1, 1)])
    pi.CreateInvisibleIdsAttr([3])
    d = read(s).desc
    assert len(d["meshes"]) == 2
    assert len(d["instances"]) == 3  # id 3 is invisible; prototypes are not drawn on their own
    ts = sorted((matrix(i)[0, 3], matrix(i)[0, 0]) for i in d["instances"])
    assert np.allclose(ts, [(0, 1), (1, 1), (2, 2)])


def test_time_samples_are_read_at_the_chosen_time():
    s = new_stage()
    m = quad_mesh(s, "/m")
    op = UsdGeom.Xformable(m).AddTranslateOp()
    op.Set(Gf.Vec3d(0, 0, 0), Usd.TimeCode(1))
    op.Set(Gf.Vec3d(10, 0, 0), Usd.TimeCode(11))
    s.SetStartTimeCode(1)
    s.SetEndTimeCode(11)
    assert np.isclose(matrix(instance_of(read(s).desc, "/m"))[0, 3], 0.0)
    assert np.isclose(matrix(instance_of(read(s, time=6).desc, "/m"))[0, 3], 5.0)
