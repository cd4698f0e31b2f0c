"""Export checks: instancing, transforms, uv orientation, the normal-map tangent frame, colour
spaces, lights and camera, and the unsupported-node report."""

import math
from pathlib import Path

import numpy as np

from conftest import read_exr_layers


def _translation(m):
    return (round(m[3], 4), round(m[7], 4), round(m[11], 4))


def test_instances_share_one_mesh(run_blender):
    r = run_blender("instancing")
    inst = r["instances"]
    assert len(inst) == 8, inst  # 3 collection instances, a linked duplicate, 4 Geometry Nodes instances
    assert len(r["meshes"]) == 1, r["meshes"]
    assert {i["mesh"] for i in inst} == set(r["meshes"])
    got = sorted(_translation(i["m"]) for i in inst)
    want = sorted(
        [(0.0, 0.0, 0.0), (2.0, 0.0, 0.0), (4.0, 0.0, 0.0)]
        + [(-3.0, 0.0, 1.5 * k) for k in range(4)]
        + [_translation(r["b_matrix"])]
    )
    assert got == want
    b = next(i for i in inst if i["name"] == "B")
    np.testing.assert_allclose(b["m"], r["b_matrix"], atol=1e-6)  # rotation and scale kept


def test_uv_orientation_in_a_render(run_blender):
    r = run_blender("uv_orientation")
    assert r["errors"] == []
    assert r["exported_uvs"] == r["blender_uvs"]  # v = 0 at the bottom, as Blender has it
    assert r["texels_top_row"] == [[1.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 1.0]]  # top row first
    ch = read_exr_layers(Path(r["path"]))
    img = np.stack([ch[c] for c in "RGB"], -1)
    q = 32 // 2
    quads = {
        "top_left": img[2 : q - 2, 2 : q - 2],
        "top_right": img[2 : q - 2, q + 2 : -2],
        "bottom_left": img[q + 2 : -2, 2 : q - 2],
        "bottom_right": img[q + 2 : -2, q + 2 : -2],
    }
    want = {
        "top_left": (1, 0, 0),
        "top_right": (0, 1, 0),
        "bottom_left": (0, 0, 1),
        "bottom_right": (1, 1, 1),
    }
    for name, block in quads.items():
        np.testing.assert_allclose(block.mean((0, 1)), want[name], atol=0.02, err_msg=name)


def _uv_gradients(p, uv):
    """dP/du and dP/dv of the first triangle (0, 1, 2) of a quad."""
    e1, e2 = p[1] - p[0], p[2] - p[0]
    d1, d2 = uv[1] - uv[0], uv[2] - uv[0]
    inv = np.linalg.inv(np.array([[d1[0], d1[1]], [d2[0], d2[1]]]))
    dpdu, dpdv = inv @ np.stack([e1, e2])
    return dpdu / np.linalg.norm(dpdu), dpdv / np.linalg.norm(dpdv)


def test_normal_map_tangent_frame(run_blender):
    r = run_blender("tangent_frame")
    for name in ("plain", "mirrored", "rotated"):
        m = r[name]
        assert m["tangents"] is not None, name
        p, uv, t = (np.array(m[k]) for k in ("positions", "uvs", "tangents"))
        n = np.array(m["normals"]) if m["normals"] is not None else np.tile([0.0, 0.0, 1.0], (len(p), 1))
        dpdu, dpdv = _uv_gradients(p, uv)
        np.testing.assert_allclose(np.linalg.norm(t[:, :3], axis=1), 1.0, atol=1e-4)
        np.testing.assert_allclose(np.sum(t[:, :3] * n, axis=1), 0.0, atol=1e-4)
        for k in range(len(p)):
            np.testing.assert_allclose(t[k, :3], dpdu, atol=1e-4, err_msg=f"{name}: tangent is not dP/du")
            bitangent = t[k, 3] * np.cross(n[k], t[k, :3])
            np.testing.assert_allclose(bitangent, dpdv, atol=1e-4, err_msg=f"{name}: bitangent sign")
    assert [row[3] for row in r["mirrored"]["tangents"]] == [-1.0] * len(r["mirrored"]["tangents"])
    assert r["no_normal_map"]["tangents"] is None  # tangents only where a normal map needs them
    assert not any("normal map" in line for line in r["report"]), r["report"]


def test_image_color_spaces(run_blender):
    r = run_blender("color_spaces")
    by_image = {name.split(":", 1)[1]: t for name, t in r.items()}
    assert by_image["byte_srgb"]["color_space"] == "srgb"
    assert by_image["byte_noncolor"]["color_space"] == "raw"
    assert by_image["byte_linear"]["color_space"] == "linear"
    assert by_image["float"]["color_space"] == "linear"
    for t in by_image.values():
        assert t["filter"] == "ewa"  # Linear interpolation with Filter Textures on
        # the gradient's first row is the image's top row (0), its last the bottom (1)
        np.testing.assert_allclose(t["first_column"], [0.0, 1 / 3, 2 / 3, 1.0], atol=1 / 255)


def test_unsupported_nodes_are_reported_and_approximated(run_blender):
    r = run_blender("unsupported_report")
    text = "\n".join(r["summary"])
    for needle in (
        "Principled Sheen is not supported",
        "ShaderNodeTexMagic is not supported",
        "the Bump 'Bump' on it is dropped",
        "displacement (method BUMP) is not supported",
        "ShaderNodeBsdfToon is not supported",
        "'Fancy'",
        "'Toony'",
    ):
        assert needle in text, f"{needle!r} not in report:\n{text}"
    # Never a silent black: the socket's own colour and Blender's default grey stand in.
    assert r["fancy"]["bsdf"]["base_color"] == [0.2, 0.6000000238418579, 0.30000001192092896] or np.allclose(
        r["fancy"]["bsdf"]["base_color"], [0.2, 0.6, 0.3]
    )
    assert r["toony"]["bsdf"] == {"type": "diffuse", "reflectance": [0.8, 0.8, 0.8]}
    assert r["fancy"]["bsdf"]["coat"]["weight"] > 0.0, r["fancy"]["bsdf"]  # Coat is supported
    assert "normal map" not in text  # a Non-Color tangent-space Normal Map is supported
    assert r["errors"] == []
    warnings = [m for kind, m in r["engine_reports"] if kind == "WARNING"]
    assert any("ShaderNodeBsdfToon" in m for m in warnings), warnings


def test_lights_camera_world_and_region(run_blender):
    r = run_blender("lights_and_camera")
    assert r["errors"] == []
    cam = r["camera"]
    assert math.isclose(cam["fov_deg"], math.degrees(2 * math.atan(18.0 / 35.0)), rel_tol=1e-5)
    assert cam["fov_axis"] == "larger"
    np.testing.assert_allclose(cam["shift"], [0.1, -0.05], atol=1e-6)
    assert math.isclose(cam["lens_radius"], 0.035 / (2 * 2.0), rel_tol=1e-5)
    assert math.isclose(cam["focus_distance"], 5.0, rel_tol=1e-6)
    np.testing.assert_allclose(cam["placement"]["matrix"], r["cam_matrix"], atol=1e-5)
    assert r["film"]["crop"] == [10, 15, 30, 30]  # x 25-75 %, the bottom half
    crop = read_exr_layers(Path(r["crop_path"]))
    assert crop["R"].shape == (15, 20)
    # Area light: a one-sided 0.5 x 0.25 emitter of radiance P / (pi A), facing -Z.
    area = r["area_material"]
    np.testing.assert_allclose(area["emission"], [100.0 / (math.pi * 0.125)] * 3, rtol=1e-5)
    assert area["emission_two_sided"] is False
    p = np.array(r["area_positions"]).reshape(-1, 3)
    i = np.array(r["area_indices"]).reshape(-1, 3)[0]
    normal = np.cross(p[i[1]] - p[i[0]], p[i[2]] - p[i[0]])
    assert normal[2] < 0
    assert abs(normal[0]) < 1e-6
    assert abs(normal[1]) < 1e-6
    lights = {light["type"]: light for light in r["lights"]}
    np.testing.assert_allclose(
        lights["point"]["intensity"], np.array([1.0, 0.5, 0.25]) * 100 / (4 * math.pi), rtol=1e-5
    )
    np.testing.assert_allclose(lights["point"]["position"], [1, 2, 3], atol=1e-6)
    np.testing.assert_allclose(lights["distant"]["irradiance"], [3.0] * 3, rtol=1e-6)
    np.testing.assert_allclose(lights["distant"]["direction"], [0, math.sin(0.5), -math.cos(0.5)], atol=1e-6)
    spot = lights["spot"]
    assert math.isclose(spot["cone_angle_deg"], 60.0, rel_tol=1e-5)
    cos_half = math.cos(math.radians(30))
    inner = math.degrees(math.acos(cos_half + (1 - cos_half) * 0.2))
    assert math.isclose(spot["cone_delta_deg"], 30.0 - inner, rel_tol=1e-4)
    np.testing.assert_allclose(spot["direction"], [0, 0, -1], atol=1e-6)
    np.testing.assert_allclose(r["world"]["radiance"], [0.2, 0.4, 0.6], rtol=1e-5)


def test_damaged_blender_data_renders_with_warnings(run_blender):
    """Empty meshes, NaN transforms, zero-size lights, unlinked sockets, a node group without an
    output and an image without pixels: the render completes and writes a finite image; no
    report is an internal error (an exporter exception)."""
    r = run_blender("damaged_export")
    assert r["errors"] == [], r["errors"]
    internal = [m for kind, m in r["reports"] if "internal error" in m]
    assert internal == [], internal
    assert r["finite"]


def test_values_beyond_covrays_bounds_are_skipped_or_clamped_by_name(run_blender):
    """Found by tests/fuzz/blender_fuzz.py: each of these made SceneDesc validation refuse the
    whole exported scene."""
    r = run_blender("damaged_values")
    assert r["errors"] == [], r["errors"]
    assert r["finite"]
    text = "\n".join(m for _, m in r["reports"])
    assert not any(kind == "ERROR" for kind, _ in r["reports"]), text
    for needle in (
        "light 'MinusInf': non-finite power (skipped)",
        "light 'NaNSun': non-finite strength (skipped)",
        "light 'Huge': power beyond covray's bound of 1e+18 (clamped)",
        "light 'Huge': Radius beyond covray's bound of 1e+12 (clamped)",
        "world 'World': non-finite Background Strength (skipped)",
        "placed beyond 1e+12 units (object skipped)",
        "'AtTheBound'",
        "light 'HugeAlongNormal': an area light beyond 1e+12 units is skipped",
        "object 'HugeTextured': a transform too large to decompose",
    ):
        assert needle in text, f"{needle!r} not in:\n{text}"
    skipped = next(m for _, m in r["reports"] if "vertices that are not finite" in m)
    assert "'NaNVertex'" in skipped, skipped
    assert "'HugeVertex'" in skipped, skipped


def test_clip_start_beyond_clip_end_is_a_one_line_error_naming_the_camera(run_blender):
    r = run_blender("bad_clipping")
    errors = [m for kind, m in r["reports"] if kind == "ERROR"]
    assert errors == ["covray: camera 'Camera': Clip Start (50) is not before Clip End (1)"], errors


def test_shader_values_out_of_range_and_cyclic_links_render_with_warnings(run_blender):
    """Found by tests/fuzz/blender_fuzz.py: out-of-range socket values made validation refuse
    the scene, and a shader cycle made the exporter recurse until Python gave up."""
    r = run_blender("damaged_shaders")
    assert r["errors"] == [], r["errors"]
    assert r["finite"]
    text = "\n".join(m for _, m in r["reports"])
    assert not any(kind == "ERROR" for kind, _ in r["reports"]), text
    for needle in (
        "material 'OutOfRange': roughness outside [0, 1] (clamped)",
        "material 'OutOfRange': ior outside [0.001, 1e+06] (clamped)",  # Blender stores -inf as 0
        "material 'OutOfRange': a non-finite base color (Blender's default grey used)",
        "cyclic shader links (black used)",
    ):
        assert needle in text, f"{needle!r} not in:\n{text}"
