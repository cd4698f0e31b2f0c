"""Rendering: analytic answers, image orientation, layer format, output files, progress."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import covray
from conftest import diffuse_plane_scene, quad, top_down_scene


def test_diffuse_plane_under_constant_sky_reflects_albedo_times_radiance():
    # A Lambertian plane seen from above sees the sky over its whole hemisphere, so
    # Lo = albedo/pi * L * integral(cos) = albedo * L, exactly, for every pixel.
    albedo, radiance = np.array([0.8, 0.5, 0.2]), np.array([1.0, 2.0, 0.5])
    scene = covray.Scene.from_dict(diffuse_plane_scene(albedo.tolist(), radiance.tolist(), spp=64))
    r = covray.render(scene)
    beauty = r.layers["beauty"]
    want = albedo * radiance
    np.testing.assert_allclose(beauty[..., :3].mean(axis=(0, 1)), want, rtol=0.01)
    np.testing.assert_allclose(beauty[..., :3], np.broadcast_to(want, beauty[..., :3].shape), rtol=0.1)
    np.testing.assert_array_equal(beauty[..., 3], 1.0)
    np.testing.assert_allclose(
        r.layers["albedo"], np.broadcast_to(albedo, r.layers["albedo"].shape), rtol=1e-5
    )
    np.testing.assert_allclose(
        r.layers["normal"], np.broadcast_to([0, 0, 1], r.layers["normal"].shape), atol=1e-6
    )
    np.testing.assert_allclose(r.layers["depth"], 1.0, rtol=1e-4)
    assert r.stats["rejected"] == 0


def emitter_scene(cx: float, cy: float) -> dict:
    """Black world, one small emissive square at (cx, cy) on the z=0 plane under the camera."""
    d = top_down_scene(width=32, height=32, spp=4)
    p, i = quad(0.08, cx=cx, cy=cy)
    d["materials"].append(
        {"name": "lamp", "bsdf": {"type": "diffuse", "reflectance": 0.0}, "emission": [5.0, 5.0, 5.0]}
    )
    d["meshes"].append({"name": "lamp", "positions": p, "indices": i})
    d["instances"].append({"mesh": "lamp", "materials": ["lamp"]})
    return d


def test_row_zero_is_the_top_of_the_image_and_column_zero_the_left():
    # The camera's up is +Y and its right +X: an emitter at +Y, +X lands top right.
    beauty = covray.render(covray.Scene.from_dict(emitter_scene(0.2, 0.2))).layers["beauty"]
    lum = beauty[..., :3].sum(axis=2)
    h, w = lum.shape
    top, bottom = lum[: h // 2].sum(), lum[h // 2 :].sum()
    left, right = lum[:, : w // 2].sum(), lum[:, w // 2 :].sum()
    assert top > 0, (top, bottom)
    assert bottom == 0, (top, bottom)
    assert right > 0, (left, right)
    assert left == 0, (left, right)


def test_layers_are_float32_h_w_c_and_own_their_memory(plane_dict):
    r = covray.render(covray.Scene.from_dict(plane_dict), spp=1)
    channels = {"beauty": 4, "albedo": 3, "normal": 3, "depth": 1, "variance": 3}
    assert list(r.layers) == list(channels)
    for name, c in channels.items():
        a = r.layers[name]
        assert a.dtype == np.float32
        assert a.shape == (24, 32, c)
        assert a.flags.c_contiguous
        assert a.flags.writeable
        assert r[name] is a
        assert len(r.channels[name]) == c
    assert r.channels["beauty"] == ("R", "G", "B", "A")
    assert (r.width, r.height) == (32, 24)
    with pytest.raises(KeyError):
        r["nope"]


def test_stats_count_samples_and_rays(plane_dict):
    r = covray.render(covray.Scene.from_dict(plane_dict), spp=3, threads=1)
    s = r.stats
    assert set(s) == {
        "seconds", "samples", "samples_per_second", "threads", "cancelled",
        "camera_rays", "extension_rays", "shadow_rays", "rejected",
        "refiltered_connections", "psd_repairs", "clamped_covariances",
        "lookups_nearest", "lookups_bilinear", "lookups_trilinear", "lookups_ewa", "ewa_taps",
    }  # fmt: skip
    # pt traces no covariance and re-filters nothing.
    assert s["refiltered_connections"] == s["psd_repairs"] == s["clamped_covariances"] == 0
    assert s["samples"] == 32 * 24 * 3 == s["camera_rays"]
    assert s["threads"] == 1
    assert s["cancelled"] is False
    assert s["seconds"] > 0
    assert s["samples_per_second"] > 0
    # An untextured scene makes no texture lookup.
    assert s["lookups_nearest"] == s["lookups_bilinear"] == s["lookups_trilinear"] == 0
    assert s["lookups_ewa"] == s["ewa_taps"] == 0


def test_stats_count_texture_lookups_by_kind(plane_dict):
    """One reflectance texture, seen at 2 spp through a pinhole: every camera hit looks it up
    once (more lookups follow at bounces). A 16x16 image over the 1000-unit plane is magnified
    far past a texel per pixel, so EWA falls back to bilinear; nearest filtering counts as
    nearest."""
    texels = np.linspace(0.1, 0.9, 16 * 16 * 3, dtype=np.float32).tolist()
    plane_dict["textures"] = [
        {
            "type": "image",
            "name": "t",
            "source": {"inline": {"width": 16, "height": 16, "channels": 3, "data": texels}},
            "color_space": "linear",
            "filter": "ewa",
        }
    ]
    plane_dict["materials"][0]["bsdf"]["reflectance"] = {"texture": "t"}
    s = covray.render(covray.Scene.from_dict(plane_dict), spp=2, threads=1).stats
    assert s["lookups_bilinear"] >= s["camera_rays"]
    assert s["lookups_ewa"] == s["ewa_taps"] == s["lookups_nearest"] == 0
    plane_dict["textures"][0]["filter"] = "nearest"
    s = covray.render(covray.Scene.from_dict(plane_dict), spp=2, threads=1).stats
    assert s["lookups_nearest"] >= s["camera_rays"]
    assert s["lookups_bilinear"] == s["lookups_ewa"] == 0


def test_equal_seeds_give_equal_images_whatever_the_thread_count(plane_dict):
    scene = covray.Scene.from_dict(plane_dict)
    a = covray.render(scene, spp=2, threads=1, seed=7).layers["beauty"]
    b = covray.render(scene, spp=2, threads=2, seed=7).layers["beauty"]
    c = covray.render(scene, spp=2, threads=2, seed=8).layers["beauty"]
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_write_exr_and_png(tmp_path, plane_dict):
    r = covray.render(covray.Scene.from_dict(plane_dict), spp=1)
    r.write_exr(tmp_path / "out.exr")
    r.write_png(str(tmp_path / "out.png"), exposure=0.5)
    assert (tmp_path / "out.exr").read_bytes()[:4] == b"\x76\x2f\x31\x01"
    assert (tmp_path / "out.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_progress_is_reported_from_the_calling_thread(plane_dict):
    calls: list[tuple[float, int]] = []
    covray.render(
        covray.Scene.from_dict(plane_dict), spp=1, progress=lambda f: calls.append((f, threading.get_ident()))
    )
    fractions = [f for f, _ in calls]
    assert fractions[-1] == 1.0
    assert fractions == sorted(fractions)
    assert {t for _, t in calls} == {threading.get_ident()}
