"""Convert a covray SceneDesc JSON file into a Mitsuba 3 scene dict.

Supports the subset that covray's peer-reference scenes use and fails loudly
(``Unsupported``) on anything else:

- camera: perspective pinhole placed with ``look_at`` or a matrix, no shift;
- film: box filter of radius 0.5 (one pixel), no crop;
- integrator: ``pt`` without clamping -> Mitsuba ``path`` (same ``max_depth``);
- materials: ``diffuse``, ``conductor`` with complex Fresnel (isotropic GGX),
  ``dielectric`` (smooth or GGX rough), constant colours only; ``two_sided``
  wraps non-transmissive BSDFs in Mitsuba's ``twosided``;
- emission: constant radiance on front faces -> ``area`` emitter;
- meshes: inline positions and indices only (no normals, uvs, tangents or
  per-face materials), built with ``mi.Mesh`` in world space;
- world: ``none`` or ``constant``.

Conventions that differ and are handled here: Mitsuba BSDFs are one-sided;
its default exterior IOR is 1.000277 (covray: 1); GGX alpha = roughness**2;
its default sampler is replaced by ``independent``.

Use as a module (a Mitsuba variant must be set first)::

    import mitsuba as mi; mi.set_variant("scalar_rgb")
    from to_mitsuba import load_scene
    scene = mi.load_dict(load_scene("tests/scenes/cornell.json", mi))

or from the command line, to check a file converts and print a summary::

    /work/.peers-venv/bin/python tests/peers/to_mitsuba.py tests/scenes/cornell.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


class Unsupported(ValueError):
    """The scene uses a feature this converter does not translate."""


def _only(d, allowed, where):
    extra = set(d) - set(allowed)
    if extra:
        raise Unsupported(f"{where}: unsupported field(s) {sorted(extra)}")


def _rgb(c, where):
    """A constant ColorInput (grey number or [r, g, b]) as a list of three floats."""
    if isinstance(c, (int, float)):
        return [float(c)] * 3
    if isinstance(c, list) and len(c) == 3 and all(isinstance(x, (int, float)) for x in c):
        return [float(x) for x in c]
    raise Unsupported(f"{where}: only constant colours are supported, got {c!r}")


def _float(f, where):
    if isinstance(f, (int, float)):
        return float(f)
    raise Unsupported(f"{where}: only constant values are supported, got {f!r}")


def _spectrum(rgb):
    return {"type": "rgb", "value": rgb}


def _matrix(m, where):
    a = np.asarray(m, np.float64).reshape(4, 4)
    if not np.allclose(a[3], [0, 0, 0, 1]):
        raise Unsupported(f"{where}: projective matrices are not supported")
    return a


def convert_camera(cam, mi):
    _only(
        cam,
        {
            "placement",
            "fov_deg",
            "fov_axis",
            "shift",
            "lens_radius",
            "focus_distance",
            "near_clip",
            "far_clip",
        },
        "camera",
    )
    if any(cam.get("shift", [0.0, 0.0])):
        raise Unsupported("camera: film shift is not supported")
    if cam.get("lens_radius", 0.0) != 0.0:
        raise Unsupported("camera: thin lens is not supported")
    placement = cam.get(
        "placement", {"look_at": {"origin": [0, -5, 1], "target": [0, 0, 1], "up": [0, 0, 1]}}
    )
    if "look_at" in placement:
        la = placement["look_at"]
        to_world = mi.ScalarTransform4f().look_at(origin=la["origin"], target=la["target"], up=la["up"])
    elif "matrix" in placement:
        # covray's camera looks down local -Z with +Y up; Mitsuba's looks down +Z with +Y up
        # and +X to the image left. Rotating 180 degrees about Y maps one frame onto the other.
        m = _matrix(placement["matrix"], "camera/placement/matrix")
        to_world = mi.ScalarTransform4f(m @ np.diag([-1.0, 1.0, -1.0, 1.0]))
    else:
        raise Unsupported(f"camera: unknown placement {list(placement)}")
    fov_axis = cam.get("fov_axis", "larger")
    if fov_axis not in ("x", "y", "larger", "smaller"):
        raise Unsupported(f"camera: fov_axis {fov_axis!r}")
    far = cam.get("far_clip")
    return {
        "type": "perspective",
        "fov": float(cam["fov_deg"]),
        "fov_axis": fov_axis,
        # Mitsuba needs near_clip > 0 and clips along the view axis, covray along the ray;
        # both are negligible at these values.
        "near_clip": max(float(cam.get("near_clip", 0.0)), 1e-4),
        "far_clip": float(far) if far is not None else 1e6,
        "to_world": to_world,
    }


def convert_film(film):
    film = film or {"width": 256, "height": 256}
    _only(film, {"width", "height", "filter", "crop"}, "film")
    if film.get("crop") is not None:
        raise Unsupported("film: crop is not supported")
    filt = film.get("filter", {"type": "box", "radius": 0.5})
    if filt.get("type") != "box" or float(filt.get("radius", 0.5)) != 0.5:
        raise Unsupported(f"film: only the one-pixel box filter is supported, got {filt}")
    return {
        "type": "hdrfilm",
        "width": int(film["width"]),
        "height": int(film["height"]),
        "rfilter": {"type": "box"},
        "pixel_format": "rgb",
        "component_format": "float32",
        "sample_border": False,
    }


def convert_integrator(integ):
    integ = integ or {}
    _only(integ, {"type", "max_depth", "rr_depth", "clamp"}, "integrator")
    if integ.get("type", "pt") != "pt":
        raise Unsupported(f"integrator: {integ['type']!r}")
    if integ.get("clamp", 0.0) != 0.0:
        raise Unsupported("integrator: clamping is not supported")
    # Russian roulette is unbiased in both renderers; its depth only changes the noise.
    return {
        "type": "path",
        "max_depth": int(integ.get("max_depth", 8)),
        "rr_depth": int(integ.get("rr_depth", 5)),
        "hide_emitters": False,
    }


def convert_bsdf(mat):
    """Mitsuba BSDF dict for a covray MaterialDesc (without emission)."""
    name = mat["name"]
    bsdf = mat["bsdf"]
    kind = bsdf.get("type")
    where = f"material {name!r}"
    transmissive = False
    if kind == "diffuse":
        _only(bsdf, {"type", "reflectance"}, where)
        out = {"type": "diffuse", "reflectance": _spectrum(_rgb(bsdf["reflectance"], where))}
    elif kind == "conductor":
        _only(bsdf, {"type", "roughness", "anisotropy", "fresnel"}, where)
        if bsdf.get("anisotropy", 0.0) != 0.0:
            raise Unsupported(f"{where}: anisotropic conductors are not supported")
        fresnel = bsdf["fresnel"]
        if "complex" not in fresnel:
            raise Unsupported(f"{where}: only complex-IOR conductor Fresnel is supported")
        eta = _rgb(fresnel["complex"]["eta"], where)
        k = _rgb(fresnel["complex"]["k"], where)
        rough = _float(bsdf.get("roughness", 0.0), where)
        out = {"eta": _spectrum(eta), "k": _spectrum(k)}
        if rough == 0.0:
            out["type"] = "conductor"
        else:
            out.update(type="roughconductor", distribution="ggx", alpha=rough**2, sample_visible=True)
    elif kind == "dielectric":
        _only(bsdf, {"type", "roughness", "ior", "transmittance"}, where)
        transmissive = True
        rough = _float(bsdf.get("roughness", 0.0), where)
        out = {
            "int_ior": float(bsdf.get("ior", 1.5)),
            "ext_ior": 1.0,  # Mitsuba's default is air, 1.000277
            "specular_transmittance": _spectrum(_rgb(bsdf.get("transmittance", 1.0), where)),
        }
        if rough == 0.0:
            out["type"] = "dielectric"
        else:
            out.update(type="roughdielectric", distribution="ggx", alpha=rough**2, sample_visible=True)
    else:
        raise Unsupported(f"{where}: BSDF type {kind!r} is not supported")
    if mat.get("two_sided", True) and not transmissive:
        out = {"type": "twosided", "bsdf": out}
    return out


def convert_emitter(mat):
    """Mitsuba area-emitter dict for an emissive MaterialDesc, or None."""
    if mat.get("emission") is None:
        return None
    where = f"material {mat['name']!r}"
    if mat.get("emission_two_sided", False):
        raise Unsupported(f"{where}: two-sided emission is not supported")
    radiance = [x * float(mat.get("emission_strength", 1.0)) for x in _rgb(mat["emission"], where)]
    return {"type": "area", "radiance": _spectrum(radiance)}


def build_mesh(mi, name, positions, indices, bsdf, emitter):
    """A world-space mi.Mesh with the given BSDF and (optional) area emitter attached."""
    props = mi.Properties()
    props["bsdf"] = mi.load_dict(bsdf)
    if emitter is not None:
        props["emitter"] = mi.load_dict(emitter)
    mesh = mi.Mesh(name, len(positions), len(indices), props=props)
    params = mi.traverse(mesh)
    # the buffer types differ between variants (scalar: drjit ArrayXf, llvm: Float)
    for key, data in (
        ("vertex_positions", positions.astype(np.float32)),
        ("faces", indices.astype(np.uint32)),
    ):
        params[key] = type(params[key])(data.reshape(-1))
    params.update()
    return mesh


def convert(desc, mi):
    """Mitsuba scene dict for a parsed SceneDesc (a dict from covray's JSON)."""
    _only(
        desc,
        {
            "camera",
            "film",
            "integrator",
            "sampler",
            "textures",
            "materials",
            "meshes",
            "instances",
            "lights",
            "world",
        },
        "scene",
    )
    if desc.get("textures"):
        raise Unsupported("textures are not supported")
    if desc.get("lights"):
        raise Unsupported("non-geometric lights are not supported")
    sensor = convert_camera(desc["camera"], mi)
    sensor["film"] = convert_film(desc.get("film"))
    sensor["sampler"] = {"type": "independent", "sample_count": int(desc.get("sampler", {}).get("spp", 16))}
    scene = {"type": "scene", "integrator": convert_integrator(desc.get("integrator")), "sensor": sensor}

    materials = {m["name"]: m for m in desc.get("materials", [])}
    meshes = {}
    for m in desc.get("meshes", []):
        _only(m, {"name", "positions", "indices"}, f"mesh {m['name']!r}")
        pos = np.asarray(m["positions"], np.float64).reshape(-1, 3)
        idx = np.asarray(m["indices"], np.int64).reshape(-1, 3)
        if idx.size == 0 or idx.min() < 0 or idx.max() >= len(pos):
            raise Unsupported(f"mesh {m['name']!r}: bad indices")
        meshes[m["name"]] = (pos, idx)

    for i, inst in enumerate(desc.get("instances", [])):
        _only(inst, {"name", "mesh", "materials", "world_from_object"}, f"instance {i}")
        label = inst.get("name") or inst["mesh"]
        if len(inst["materials"]) != 1:
            raise Unsupported(f"instance {label!r}: exactly one material is supported")
        mat = materials[inst["materials"][0]]
        pos, idx = meshes[inst["mesh"]]
        m = _matrix(inst.get("world_from_object", np.eye(4).reshape(-1)), f"instance {label!r}")
        if np.linalg.det(m[:3, :3]) <= 0.0:
            raise Unsupported(f"instance {label!r}: mirroring transforms are not supported")
        world = pos @ m[:3, :3].T + m[:3, 3]
        key = f"shape_{i:03d}_{label}".replace("/", "_")
        scene[key] = build_mesh(mi, key, world, idx, convert_bsdf(mat), convert_emitter(mat))

    world = desc.get("world", {"type": "none"})
    if world.get("type") == "constant":
        scene["world"] = {"type": "constant", "radiance": _spectrum(_rgb(world["radiance"], "world"))}
    elif world.get("type") != "none":
        raise Unsupported(f"world: {world.get('type')!r} is not supported")
    return scene


def load_scene(path, mi):
    """Read a covray scene JSON file and convert it (see `convert`)."""
    return convert(json.loads(Path(path).read_text()), mi)


def main():
    ap = argparse.ArgumentParser(description="Convert covray scene JSON to a Mitsuba scene.")
    ap.add_argument("scene", type=Path, nargs="+")
    ap.add_argument("--variant", default="scalar_rgb")
    args = ap.parse_args()
    import mitsuba as mi

    mi.set_variant(args.variant)
    for path in args.scene:
        d = load_scene(path, mi)
        scene = mi.load_dict(d)
        shapes = scene.shapes()
        print(f"{path}: {len(shapes)} shapes, {len(scene.emitters())} emitters, bbox {scene.bbox()}")


if __name__ == "__main__":
    main()
