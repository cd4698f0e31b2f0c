"""UsdLux lights in spec units (checked on the SceneDesc and by renders with known answers),
dome orientation, UsdGeomCamera optics and UsdRender settings."""

from __future__ import annotations

import math
import struct
import zlib

import numpy as np
import pytest
from pxr import Gf, UsdGeom, UsdLux, UsdRender

import covray
from covray import usd
from usd_helpers import bind, dome, lambertian, new_stage, quad_mesh, top_down_camera


def render(stage, res=(24, 24), spp=64, **kw):
    tr = usd.read_stage(stage, resolution=res, spp=spp, **kw)
    return tr, covray.render(covray.Scene.from_dict(tr.desc))["beauty"][..., :3]


def test_white_lambertian_plane_under_a_dome_renders_its_radiance():
    s = new_stage()
    bind(quad_mesh(s, "/floor", half=1000.0), lambertian(s, "/white"))
    dome(s, 0.5, (1.0, 0.5, 0.25)).CreateExposureAttr(1.0)  # L = 0.5 * 2^1 * colour
    top_down_camera(s)
    tr, img = render(s)
    assert tr.desc["world"] == {"type": "constant", "radiance": [1.0, 0.5, 0.25]}
    # Every pixel sees the plane; Lo = albedo * L exactly, up to sampling noise.
    assert np.allclose(img.mean(axis=(0, 1)), [1.0, 0.5, 0.25], rtol=0.01)


def corner_form_factor(x: float, y: float) -> float:
    """Differential area to a parallel rectangle with a corner above it, sides x and y (d = 1)."""
    a, b = 1 / math.sqrt(1 + x * x), 1 / math.sqrt(1 + y * y)
    return (x * a * math.atan(y * a) + y * b * math.atan(x * b)) / (2 * math.pi)


def look_at(stage, path, eye, target):
    cam = UsdGeom.Camera.Define(stage, path)
    view = Gf.Matrix4d().SetLookAt(Gf.Vec3d(*eye), Gf.Vec3d(*target), Gf.Vec3d(0, 0, 1))
    UsdGeom.Xformable(cam).AddTransformOp().Set(view.GetInverse())
    return cam


@pytest.mark.parametrize("flip", [False, True])
def test_rect_light_irradiance_matches_the_form_factor_and_emits_toward_minus_z(flip):
    s = new_stage()
    bind(quad_mesh(s, "/floor", half=50.0), lambertian(s, "/white"))
    rect = UsdLux.RectLight.Define(s, "/rect")
    rect.CreateWidthAttr(1.0)
    rect.CreateHeightAttr(2.0)
    rect.CreateIntensityAttr(3.0)
    xf = UsdGeom.XformCommonAPI(rect)
    xf.SetTranslate(Gf.Vec3d(0, 0, 1))
    if flip:
        xf.SetRotate(Gf.Vec3f(180, 0, 0))
    cam = look_at(s, "/cam", (0, -1.5, 0.9), (0, 0, 0))
    cam.CreateFocalLengthAttr(300.0)
    _, img = render(s, res=(16, 16), spp=256)
    centre = img[6:10, 6:10].mean()
    if flip:
        assert centre < 1e-6
        return
    # Lo = albedo * L * F for a Lambertian receiver; F of a centred 1 x 2 rectangle 1 above.
    f = 4 * corner_form_factor(0.5, 1.0)
    assert centre == pytest.approx(3.0 * f, rel=0.02)


def test_rect_light_normalize_divides_by_world_area():
    s = new_stage()
    r = UsdLux.RectLight.Define(s, "/rect")
    r.CreateWidthAttr(2.0)
    r.CreateHeightAttr(3.0)
    r.CreateIntensityAttr(12.0)
    r.CreateNormalizeAttr(True)
    UsdGeom.XformCommonAPI(r).SetScale(Gf.Vec3f(2, 1, 1))
    d = usd.read_stage(s, resolution=(8, 8)).desc
    (m,) = [m for m in d["materials"] if m["name"] == "/rect#light"]
    assert np.allclose(m["emission"], 12.0 / (4 * 3))
    assert m["emission_two_sided"] is False


def test_point_spot_and_distant_lights_in_spec_units():
    s = new_stage()
    p = UsdLux.SphereLight.Define(s, "/point")
    p.CreateRadiusAttr(0.1)
    p.CreateTreatAsPointAttr(True)
    p.CreateIntensityAttr(100.0)
    UsdGeom.XformCommonAPI(p).SetTranslate(Gf.Vec3d(1, 2, 3))
    spot = UsdLux.SphereLight.Define(s, "/spot")
    spot.CreateTreatAsPointAttr(True)
    spot.CreateNormalizeAttr(True)
    spot.CreateIntensityAttr(8.0)
    sh = UsdLux.ShapingAPI.Apply(spot.GetPrim())
    sh.CreateShapingConeAngleAttr(30.0)
    sh.CreateShapingConeSoftnessAttr(0.5)
    sun = UsdLux.DistantLight.Define(s, "/sun")
    sun.CreateIntensityAttr(5.0)
    sun.CreateAngleAttr(10.0)
    sun_n = UsdLux.DistantLight.Define(s, "/sun_normalized")
    sun_n.CreateIntensityAttr(5.0)
    sun_n.CreateNormalizeAttr(True)
    UsdGeom.XformCommonAPI(sun_n).SetRotate(Gf.Vec3f(90, 0, 0))
    tr = usd.read_stage(s, resolution=(8, 8))
    point, spot_l, dist, dist_n = tr.desc["lights"]
    assert point["type"] == "point"
    assert point["radius"] == 0.0  # treatAsPoint: a delta light
    assert np.allclose(point["position"], [1, 2, 3])
    assert np.allclose(point["intensity"], 100.0 * math.pi * 0.01)  # I = L pi r^2
    assert spot_l["type"] == "spot"
    assert np.allclose(spot_l["intensity"], 8.0 / 4)  # L / (4 pi r^2) * pi r^2
    assert spot_l["cone_angle_deg"] == 60.0
    assert spot_l["cone_delta_deg"] == 15.0
    assert np.allclose(spot_l["direction"], [0, 0, -1])
    assert np.allclose(dist["irradiance"], 5.0 * math.pi * math.sin(math.radians(5.0)) ** 2)
    assert dist["angle_deg"] == pytest.approx(10.0)
    assert np.allclose(dist_n["irradiance"], 5.0)  # normalized: intensity is illuminance
    assert dist_n["angle_deg"] == pytest.approx(0.53)  # the schema's fallback
    assert np.allclose(dist_n["direction"], [0, 1, 0], atol=1e-6)  # -Z turned 90 deg about X
    assert not [line for line in tr.summary.lines() if "DistantLight" in line]


@pytest.mark.parametrize(("angle", "normalize"), [(10.0, False), (10.0, True), (60.0, False)])
def test_distant_light_with_an_angle_lights_a_plane_by_its_spec_irradiance(angle, normalize):
    """A white Lambertian plane under a DistantLight tilted 30 deg renders E cos 30 / pi, with
    E = L pi sin^2(angle/2) (L = intensity, the disk's radiance), or E = L when normalized."""
    s = new_stage()
    bind(quad_mesh(s, "/floor", half=1000.0), lambertian(s, "/white"))
    sun = UsdLux.DistantLight.Define(s, "/sun")
    sun.CreateIntensityAttr(4.0)
    sun.CreateAngleAttr(angle)
    sun.CreateNormalizeAttr(normalize)
    UsdGeom.XformCommonAPI(sun).SetRotate(Gf.Vec3f(30, 0, 0))
    top_down_camera(s)
    tr, img = render(s, res=(8, 8), spp=64)
    e = 4.0 if normalize else 4.0 * math.pi * math.sin(math.radians(angle / 2)) ** 2
    assert tr.desc["lights"][0]["angle_deg"] == pytest.approx(angle)
    assert img.mean() == pytest.approx(e * math.cos(math.radians(30)) / math.pi, rel=0.01)


@pytest.mark.parametrize("normalize", [False, True])
def test_sphere_light_with_a_radius_is_a_sphere_of_radiance_l(normalize):
    """A SphereLight (radius 0.5, 2 above a white plane) is a covray sphere light of the
    sphere's intensity L pi r^2: under it the plane renders L pi r^2 / (pi d^2) (the sphere is
    wholly above every point's horizon, so its form factor is (r/d)^2 exactly)."""
    s = new_stage()
    bind(quad_mesh(s, "/floor", half=100.0), lambertian(s, "/white"))
    light = UsdLux.SphereLight.Define(s, "/bulb")
    light.CreateRadiusAttr(0.25)
    light.CreateIntensityAttr(10.0)
    light.CreateNormalizeAttr(normalize)
    xf = UsdGeom.XformCommonAPI(light)
    xf.SetTranslate(Gf.Vec3d(0, 0, 2))
    xf.SetScale(Gf.Vec3f(2, 2, 2))  # world radius 0.5
    cam = look_at(s, "/cam", (0, -1.0, 0.5), (0, 0, 0))
    cam.CreateFocalLengthAttr(400.0)
    tr, img = render(s, res=(8, 8), spp=64)
    (bulb,) = tr.desc["lights"]
    r = 0.5
    L = 10.0 / (4 * math.pi * r * r) if normalize else 10.0
    assert bulb["type"] == "point"
    assert bulb["radius"] == pytest.approx(r)
    assert np.allclose(bulb["intensity"], L * math.pi * r * r)
    assert not tr.desc["meshes"][1:]  # no emissive sphere mesh, only the floor
    assert img.mean() == pytest.approx(L * r * r / 4.0, rel=0.01)


def test_color_temperature_6500_is_white_and_3000_is_warm():
    s = new_stage()
    for k, t in enumerate((6500.0, 3000.0)):
        d = UsdLux.DistantLight.Define(s, f"/l{k}")
        d.CreateAngleAttr(0.0)
        d.CreateIntensityAttr(1.0)  # the schema's fallback for a DistantLight is 50000
        d.CreateEnableColorTemperatureAttr(True)
        d.CreateColorTemperatureAttr(t)
    a, b = usd.read_stage(s, resolution=(8, 8)).desc["lights"]
    assert np.allclose(a["irradiance"], 1.0, atol=1e-6)
    assert b["irradiance"][0] > b["irradiance"][1] > b["irradiance"][2]


def test_disk_and_cylinder_lights_are_emissive_meshes_of_the_right_area():
    s = new_stage()
    UsdLux.DiskLight.Define(s, "/disk").CreateRadiusAttr(2.0)
    c = UsdLux.CylinderLight.Define(s, "/cyl")
    c.CreateRadiusAttr(0.25)
    c.CreateLengthAttr(4.0)
    d = usd.read_stage(s, resolution=(8, 8)).desc

    def area(name):
        m = next(m for m in d["meshes"] if m["name"] == name)
        p = np.asarray(m["positions"], dtype=np.float64).reshape(-1, 3)
        t = np.asarray(m["indices"], dtype=np.int64).reshape(-1, 3)
        return 0.5 * np.linalg.norm(np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]]), axis=1).sum()

    assert area("/disk#light") == pytest.approx(math.pi * 4.0, rel=1e-6)
    assert area("/cyl#light") == pytest.approx(2 * math.pi * 0.25 * 4.0, rel=0.01)


def png(path, w=8, h=4):
    raw = b"".join(b"\x00" + b"\x80\x80\x80" * w for _ in range(h))

    def chunk(tag, data):
        return (
            struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
        )

    path.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
        + chunk(b"IDAT", zlib.compress(raw))
        + chunk(b"IEND", b"")
    )


@pytest.mark.parametrize(("up", "rotation", "warned"), [("Y", -90.0, False), ("Z", None, True)])
def test_dome_texture_orientation(tmp_path, up, rotation, warned):
    png(tmp_path / "sky.png")
    s = new_stage(up=up, path=str(tmp_path / "s.usda"))
    d = dome(s, 2.0)
    d.CreateTextureFileAttr("./sky.png")
    d.CreateTextureFormatAttr("latlong")
    tr = usd.read_stage(s, resolution=(8, 8))
    w = tr.desc["world"]
    assert w["type"] == "environment"
    assert w["strength"] == 2.0
    # In a Y-up stage the dome's pole (+Y) is covray's +Z and its image centre (stage +Z) is
    # covray -Y: covray's centre (+X) turned by -90 degrees.
    if rotation is not None:
        assert w["rotation_deg"] == pytest.approx(rotation)
    assert any("pole" in x for x in tr.summary.lines()) == warned


def test_camera_optics_in_tenths_of_a_stage_unit():
    s = new_stage(up="Y", mpu=0.01)
    cam = UsdGeom.Camera.Define(s, "/cam")
    cam.CreateFocalLengthAttr(50.0)
    cam.CreateHorizontalApertureAttr(36.0)
    cam.CreateVerticalApertureAttr(24.0)
    cam.CreateHorizontalApertureOffsetAttr(3.6)
    cam.CreateFStopAttr(2.0)
    cam.CreateFocusDistanceAttr(200.0)
    cam.CreateClippingRangeAttr(Gf.Vec2f(10.0, 5000.0))
    UsdGeom.XformCommonAPI(cam).SetTranslate(Gf.Vec3d(0, 100, 500))
    c = usd.read_stage(s, resolution=(300, 200)).desc["camera"]
    assert c["fov_axis"] == "x"
    assert c["fov_deg"] == pytest.approx(math.degrees(2 * math.atan(18 / 50)))
    assert c["shift"] == pytest.approx([0.1, 0.0])
    assert c["lens_radius"] == pytest.approx(0.0125)  # 50/(2*2) tenths of a cm
    assert c["focus_distance"] == pytest.approx(2.0)
    assert c["near_clip"] == pytest.approx(0.1)
    assert c["far_clip"] == pytest.approx(50.0)
    m = np.asarray(c["placement"]["matrix"]).reshape(4, 4)
    assert np.allclose(m[:3, 3], [0, -5, 1])  # Y-up cm (0, 100, 500) -> Z-up m
    assert np.allclose(m[:3, :3] @ [0, 0, -1], [0, 1, 0])  # looks along stage -Z = covray +Y
    # A wider image than the aperture keeps the vertical aperture (expandAperture).
    wide = usd.read_stage(s, resolution=(600, 200)).desc["camera"]
    assert wide["fov_axis"] == "y"
    assert wide["fov_deg"] == pytest.approx(math.degrees(2 * math.atan(12 / 50)))


def test_render_settings_pick_camera_resolution_aovs_and_output():
    s = new_stage()
    UsdGeom.Camera.Define(s, "/a")
    UsdGeom.Camera.Define(s, "/b")
    rs = UsdRender.Settings.Define(s, "/Render/rs")
    rs.CreateResolutionAttr(Gf.Vec2i(40, 30))
    rs.CreateCameraRel().SetTargets(["/b"])
    rs.CreateDataWindowNDCAttr(Gf.Vec4f(0.0, 0.0, 0.5, 1.0))
    prod = UsdRender.Product.Define(s, "/Render/out")
    prod.CreateProductNameAttr("shot.####.exr")
    rs.CreateProductsRel().SetTargets([prod.GetPath()])
    names = []
    for src in ("beauty", "footprint0"):
        v = UsdRender.Var.Define(s, f"/Render/vars/{src}")
        v.CreateSourceNameAttr(src)
        names.append(v.GetPath())
    prod.CreateOrderedVarsRel().SetTargets(names)
    tr = usd.read_stage(s)
    assert tr.camera == "/b"
    assert tr.desc["film"] == {"width": 40, "height": 30, "crop": [0, 0, 20, 30]}
    assert tr.aovs == ["beauty", "footprint0"]
    assert tr.settings.output == "shot.####.exr"
    # Flags override the settings.
    assert usd.read_stage(s, camera="/a", resolution=(8, 6)).desc["film"]["width"] == 8
    with pytest.raises(usd.UsdReadError, match="/nope"):
        usd.read_stage(s, camera="/nope")
