"""Blender's Principled and Glossy BSDFs against Cycles, in the same Blender: a large plane under
a white world, seen through a narrow camera, so each image is the BSDF's directional albedo from
one direction (bside_principled.albedo_probe). Cycles is the independent reference; both engines
integrate the same incident light, so the means agree to the noise (about 0.2% here) plus the
difference of the two models.

The cases span Blender's defaults and the roughness range: dielectric and metal Principled with
Multiscatter GGX (the default) at roughness 0.2, 0.5, 0.8 seen at 0, 60 and 80 degrees, and the
Glossy BSDF. Before covray modelled Cycles' albedo-scaled layering and its multiple-scattering
compensation these were up to 37% (dielectric, grazing) and 41% (rough metal) darker; now the
largest difference is 0.9% (dielectric, roughness 0.5, 80 degrees), where the two engines'
specular-albedo tables differ."""

import numpy as np
import pytest


def _cases():
    cases = []
    for rough in (0.2, 0.5, 0.8):
        for metal in (0.0, 1.0):
            for view in (0.0, 60.0, 80.0):
                color = (0.9, 0.6, 0.3) if metal else (0.8, 0.8, 0.8)
                cases.append({"roughness": rough, "metallic": metal, "view_deg": view, "color": color})
        for view in (0.0, 60.0):
            cases.append({"bsdf": "glossy", "roughness": rough, "view_deg": view, "color": (0.8, 0.8, 0.8)})
    # A clear coat (Blender's default Coat Roughness 0.03, a rough one, a tinted one) over a
    # dielectric and a metal base.
    for coat in ((1.0, 0.03, (1, 1, 1)), (0.7, 0.3, (1, 1, 1)), (1.0, 0.1, (0.9, 0.5, 0.3))):
        for metal in (0.0, 1.0):
            for view in (0.0, 60.0):
                color = (0.9, 0.6, 0.3) if metal else (0.8, 0.8, 0.8)
                cases.append(
                    {"roughness": 0.5, "metallic": metal, "view_deg": view, "color": color, "coat": coat}
                )
    # The check can fail: covray rendering single-scattering GGX where Cycles has Multiscatter.
    metal = {"roughness": 0.8, "metallic": 1.0, "view_deg": 0.0, "color": (0.9, 0.6, 0.3)}
    cases.append({**metal, "covray_distribution": "GGX"})
    return cases


@pytest.fixture(scope="module")
def probe(tmp_path_factory):
    from conftest import _run

    out = tmp_path_factory.mktemp("principled")
    r = _run(out, "bside_principled:albedo_probe", 300.0, {"cases": _cases()})
    assert r["errors"] == [], r["errors"]
    return r["results"]


def test_principled_and_glossy_albedo_match_cycles(probe):
    worst = 0.0
    for x in probe:
        if "covray_distribution" in x:
            continue
        for c, v in zip(x["cycles"], x["covray"], strict=True):
            worst = max(worst, abs(v / c - 1.0))
            assert abs(v / c - 1.0) < 0.012, x
    print(f"largest relative difference from Cycles: {worst:.4f}")


def test_the_comparison_detects_single_scattering(probe):
    x = next(x for x in probe if "covray_distribution" in x)
    ratio = x["covray"][0] / x["cycles"][0]
    assert ratio < 0.8, x  # measured 0.59: the energy multiple scattering adds


def _rgb(path):
    from conftest import read_exr_layers

    ch = read_exr_layers(path)
    return np.stack([ch[c] for c in "RGB"], -1).astype(np.float64)


def test_startup_file_as_it_opens_matches_cycles(run_blender):
    """The factory startup file untouched: its Principled cube (Multiscatter GGX), point light
    and grey world. Measured: image means within 0.1%, the cube's 4 x 4-pixel blocks 0.2% rms
    apart (Cycles' two seeds are 0.03% apart); it was 4% darker before covray modelled Cycles'
    Principled layering and multiple scattering."""
    r = run_blender("bside_principled:startup_untouched", timeout=300.0, spp=256)
    assert r["errors"] == [], r["errors"]
    assert [m for _, m in r["reports"]] == [], r["reports"]
    a = np.mean([_rgb(p) for p in r["files"]["cycles"]], axis=0)
    b = np.mean([_rgb(p) for p in r["files"]["covray"]], axis=0)
    assert abs(b.mean() / a.mean() - 1.0) < 0.01

    def blocks(x):
        h, w = x.shape[0] // 4 * 4, x.shape[1] // 4 * 4
        return x[:h, :w].mean(axis=2).reshape(h // 4, 4, w // 4, 4).mean(axis=(1, 3))

    cube = blocks(np.abs(a - a[0, 0]).max(axis=2, keepdims=True).repeat(3, axis=2) > 0.02) > 0.5
    assert cube.sum() > 20, cube.sum()
    rel = (blocks(b) - blocks(a)) / blocks(a)
    rms = float(np.sqrt(np.mean(rel[cube] ** 2)))
    print(f"startup file: mean ratio {b.mean() / a.mean():.4f}, cube blocks rel RMS {rms:.4f}")
    assert rms < 0.01, rms


def test_alpha_and_transparent_mixes_match_cycles(run_blender):
    """Principled Alpha (a constant and an image's alpha) and a Mix Shader with a Transparent
    BSDF are covray's coverage: the cards and the world behind them match Cycles block by
    block (bside_principled.alpha_vs_cycles; nothing in the scene casts a shadow, where the two
    engines differ)."""
    from test_cycles import _agreeing, _agrees, _compare

    r = run_blender("bside_principled:alpha_vs_cycles", timeout=300.0, spp=256)
    assert not any("Alpha" in m or "Transparent" in m for _, m in r["reports"]), r["reports"]
    cycles, covray = _agreeing(r, "alpha cards")
    # The comparison can fail: covray 3% brighter is caught.
    assert not _agrees(_compare(cycles, [np.asarray(x) * 1.03 for x in covray]))
