"""Peer renders for bench/report.py: ``python peer_render.py JOB.json`` with a python that has
mitsuba (and bpy for Cycles), e.g. /work-local .peers-venv (bench/README.md).

JOB.json holds ``desc`` (the SceneDesc covray read from the bench stage), ``peers``
(mitsuba_llvm, mitsuba_scalar, cycles), ``spp`` (the sweep), ``threads`` and ``out``. For each
peer and spp this writes OUT/<peer>_<spp>.npy (linear RGB, row 0 at the top) and OUT/result.json
with the render seconds (scene load and warm-up excluded) and the version; a peer that cannot
run (module missing, a scene feature without a mapping) gets an ``error`` instead.

The Mitsuba conversion (``mitsuba_dict``): meshes as PLY files (v flipped: Mitsuba reads v = 0 at
the top row), BSDFs wrapped in ``twosided`` except glass, ``diffuse`` / ``principled`` /
``dielectric`` / ``conductor``, normal maps as ``normalmap``, area emitters, distant lights,
constant or lat-long environment (covray's frame: +Z pole, centre +X), box 1 px filter,
``path`` with covray's max depth and Russian-roulette depth. A two-sided emitter gets a flipped
copy pushed 1e-5 of its size behind it (coincident copies leave the nearest hit to the BVH).

The Cycles conversion (``cycles_build``) is a bpy build from the same SceneDesc rather than
Blender's USD importer on the stage: the importer maps UsdPreviewSurface through its own
Principled conventions, does not read the glass slab's ``bench:bsdf`` customData and has its own
light units, while the SceneDesc is exactly what covray and Mitsuba render. Meshes with their
uvs and vertex normals (custom split normals), one material per object; ``diffuse`` as Diffuse
BSDF (roughness 0), ``principled`` / ``conductor`` as Principled BSDF (single-scattering GGX,
``specular`` as Specular IOR Level), ``dielectric`` as Glass BSDF (GGX), normal maps as a
tangent-space Normal Map node (MikkTSpace, OpenGL green: covray's convention), emission as an
Emission shader (strength 1 = radiance 1), black on back faces for one-sided emitters; sRGB
textures as linear float copies (Cycles decodes 8-bit sRGB after interpolating), bilinear;
distant lights as Sun lamps (strength = irradiance, angle 0); worlds as Background /
Environment Texture (Blender's equirectangular frame is covray's). Settings are unbiased: CPU,
Filter Glossy 0, no clamps, caustics on, light threshold 0, no adaptive sampling or denoising,
box filter of the film's width, max_bounces = max_depth - 2, fixed threads, view transform
Standard with look None, persistent data.
"""

from __future__ import annotations

import json
import math
import struct
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np


def _m4(flat: Any) -> np.ndarray:
    return np.asarray(flat, dtype=np.float64).reshape(4, 4)


def write_ply(path: Path, mesh: dict, flip_v: bool) -> None:
    p = np.asarray(mesh["positions"], dtype=np.float32).reshape(-1, 3)
    idx = np.asarray(mesh["indices"], dtype=np.int32).reshape(-1, 3)
    cols = [p]
    props = ["x", "y", "z"]
    if mesh.get("normals") is not None:
        cols.append(np.asarray(mesh["normals"], dtype=np.float32).reshape(-1, 3))
        props += ["nx", "ny", "nz"]
    if mesh.get("uvs") is not None:
        uv = np.asarray(mesh["uvs"], dtype=np.float32).reshape(-1, 2).copy()
        if flip_v:
            uv[:, 1] = 1.0 - uv[:, 1]
        cols.append(uv)
        props += ["u", "v"]
    verts = np.ascontiguousarray(np.concatenate(cols, axis=1), dtype="<f4")
    head = ["ply", "format binary_little_endian 1.0", f"element vertex {len(p)}"]
    head += [f"property float {n}" for n in props]
    head += [f"element face {len(idx)}", "property list uchar int vertex_indices", "end_header", ""]
    faces = b"".join(struct.pack("<B3i", 3, *map(int, f)) for f in idx)
    path.write_bytes("\n".join(head).encode() + verts.tobytes() + faces)


def _identity_uv(t: dict, peer: str) -> None:
    if list(t.get("uv_scale", [1, 1])) != [1, 1] or list(t.get("uv_offset", [0, 0])) != [0, 0]:
        raise ValueError(f"texture {t['name']}: uv_scale/uv_offset have no {peer} mapping here")


def _pushed_back(mesh: dict) -> dict:
    """`mesh` with every vertex moved behind its front face by 1e-5 of the mesh's size (along
    the area-weighted mean of the adjacent face normals, the winding's front)."""
    p = np.asarray(mesh["positions"], dtype=np.float64).reshape(-1, 3)
    idx = np.asarray(mesh["indices"], dtype=np.int64).reshape(-1, 3)
    fn = np.cross(p[idx[:, 1]] - p[idx[:, 0]], p[idx[:, 2]] - p[idx[:, 0]])
    vn = np.zeros_like(p)
    for c in range(3):
        np.add.at(vn, idx[:, c], fn)
    vn /= np.maximum(np.linalg.norm(vn, axis=1, keepdims=True), 1e-30)
    eps = 1e-5 * float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))
    return dict(mesh, positions=(p - eps * vn).astype(np.float32))


# ------------------------------------------------------------------------ Mitsuba


def _eta(ior: float, specular: float) -> float:
    """The IOR whose F0 is covray's: F0(ior) scaled by specular / 0.5 (Mitsuba takes one of the two)."""
    f0 = ((ior - 1.0) / (ior + 1.0)) ** 2 * specular / 0.5
    r = math.sqrt(min(max(f0, 1e-8), 0.999))
    return (1.0 + r) / (1.0 - r)


def mitsuba_dict(desc: dict, spp: int, work: Path) -> dict:
    import mitsuba as mi

    T = mi.ScalarTransform4f
    tex = {t["name"]: t for t in desc.get("textures", [])}

    def texture(value: Any, raw: bool = False) -> Any:
        if isinstance(value, dict):
            t = tex[value["texture"]]
            if t["type"] != "image" or "path" not in t["source"]:
                raise ValueError(f"texture {t['name']}: only file textures have a Mitsuba mapping")
            _identity_uv(t, "Mitsuba")
            d = {
                "type": "bitmap",
                "filename": t["source"]["path"],
                "raw": raw or t.get("color_space") != "srgb",
                "filter_type": "bilinear",
                "wrap_mode": {"clamp": "clamp", "mirror": "mirror"}.get(t.get("wrap", "repeat"), "repeat"),
            }
            s = value.get("scale", [1, 1, 1])
            if max(abs(float(x) - 1.0) for x in (s if isinstance(s, list) else [s])) > 1e-6:
                raise ValueError(f"texture {t['name']}: scaled textures have no Mitsuba mapping here")
            return d
        v = [float(value)] * 3 if np.isscalar(value) else [float(x) for x in value]
        return {"type": "rgb", "value": v}

    def emission(m: dict) -> Any:
        strength = float(m.get("emission_strength") or 1.0)
        e = m["emission"]
        if isinstance(e, dict):
            if abs(strength - 1.0) > 1e-6:
                raise ValueError(f"material {m['name']}: a scaled textured emission has no Mitsuba mapping")
            return texture(e)
        return texture((np.asarray(e, dtype=np.float64) * np.ones(3) * strength).tolist())

    def bsdf(m: dict) -> dict:
        b = m["bsdf"]
        t = b["type"]
        if t == "diffuse":
            out: dict = {"type": "diffuse", "reflectance": texture(b.get("reflectance", 0.5))}
        elif t == "principled":
            out = {
                "type": "principled",
                "base_color": texture(b.get("base_color", [0.8] * 3)),
                "metallic": float(b.get("metallic", 0.0)),
                "roughness": float(b.get("roughness", 0.5)),
                "eta": _eta(float(b.get("ior", 1.5)), float(b.get("specular", 0.5))),
                "spec_tint": float(b.get("specular_tint", 0.0)),
                "spec_trans": float(b.get("transmission", 0.0)),
            }
        elif t == "dielectric":
            r = float(b.get("roughness", 0.0))
            out = {"type": "dielectric", "int_ior": float(b.get("ior", 1.5)), "ext_ior": 1.0}
            if r > 0:
                out = {"type": "roughdielectric", "alpha": r * r, "distribution": "ggx", **out}
            return out
        elif t == "conductor":
            f0 = b.get("fresnel", {}).get("schlick", 1.0)
            out = {
                "type": "principled",
                "base_color": texture(f0),
                "metallic": 1.0,
                "roughness": float(b.get("roughness", 0.0)),
            }
        else:
            raise ValueError(f"material {m['name']}: bsdf {t!r} has no Mitsuba mapping")
        if "normal_map" in m:
            nm = m["normal_map"]
            if abs(float(nm.get("strength", 1.0)) - 1.0) > 1e-6 or nm.get("flip_y"):
                raise ValueError(f"material {m['name']}: normal-map strength/flip_y has no Mitsuba mapping")
            out = {
                "type": "normalmap",
                "normalmap": texture({"texture": nm["texture"]}, raw=True),
                "bsdf": out,
            }
        return {"type": "twosided", "bsdf": out}

    mats = {m["name"]: m for m in desc["materials"]}
    meshes = {m["name"]: m for m in desc["meshes"]}
    cam = desc["camera"]
    if "matrix" in cam["placement"]:
        M = _m4(cam["placement"]["matrix"]) @ np.diag([-1.0, 1.0, -1.0, 1.0])
    else:
        la = cam["placement"]["look_at"]
        M = np.asarray(
            T().look_at(la["origin"], la["target"], la.get("up", [0, 0, 1])).matrix, dtype=np.float64
        )
    film = desc["film"]
    scene: dict[str, Any] = {
        "type": "scene",
        "integrator": {
            "type": "path",
            "max_depth": int(desc["integrator"].get("max_depth", 8)),
            "rr_depth": int(desc["integrator"].get("rr_depth", 5)),
        },
        "sensor": {
            "type": "perspective",
            "fov": float(cam["fov_deg"]),
            "fov_axis": cam.get("fov_axis", "x"),
            "near_clip": float(cam.get("near_clip", 1e-3)),
            "far_clip": float(cam.get("far_clip") or 1e7),
            "to_world": T(M.tolist()),
            "film": {
                "type": "hdrfilm",
                "width": int(film["width"]),
                "height": int(film["height"]),
                "rfilter": {"type": "box"},
                "pixel_format": "rgb",
            },
            "sampler": {"type": "independent", "sample_count": int(spp)},
        },
    }
    for k, inst in enumerate(desc["instances"]):
        mesh = meshes[inst["mesh"]]
        ply = work / f"mesh_{abs(hash(inst['mesh'])) % 10**8}.ply"
        if not ply.exists():
            write_ply(ply, mesh, flip_v=True)
        m = mats[inst["materials"][0]]
        shape: dict[str, Any] = {
            "type": "ply",
            "filename": str(ply),
            "to_world": T(_m4(inst.get("world_from_object", np.eye(4).ravel())).tolist()),
            "bsdf": bsdf(m)
            if "emission" not in m
            else {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0, 0, 0]}},
            "face_normals": mesh.get("normals") is None,
        }
        if "emission" in m:
            if m.get("emission_two_sided"):
                shape["bsdf"] = {"type": "twosided", "bsdf": shape["bsdf"]}
            shape["emitter"] = {"type": "area", "radiance": emission(m)}
            if m.get("emission_two_sided"):
                # Mitsuba's area emitter is one-sided: a flipped copy emits from the back. The
                # copy sits a hair behind the front (along -normal): two coincident surfaces
                # leave the nearest hit to the BVH's tie order, which differs between variants
                # (llvm_ad_rgb hit the flipped copy from the front and saw its dark back).
                back_ply = work / f"{ply.stem}_back.ply"
                if not back_ply.exists():
                    write_ply(back_ply, _pushed_back(mesh), flip_v=True)
                back = dict(shape, filename=str(back_ply), flip_normals=True)
                back["emitter"] = {"type": "area", "radiance": emission(m)}
                scene[f"shape{k}_back"] = back
        scene[f"shape{k}"] = shape
    for k, light in enumerate(desc.get("lights", [])):
        if light["type"] != "distant":
            raise ValueError(f"light {k}: {light['type']!r} has no Mitsuba mapping")
        scene[f"light{k}"] = {
            "type": "directional",
            "direction": [float(x) for x in light["direction"]],
            "irradiance": {"type": "rgb", "value": [float(x) for x in light["irradiance"]]},
        }
    w = desc.get("world", {"type": "none"})
    if w["type"] == "constant":
        rad = np.asarray(w["radiance"], dtype=np.float64) * np.ones(3)
        scene["world"] = {"type": "constant", "radiance": {"type": "rgb", "value": rad.tolist()}}
    elif w["type"] == "environment":
        t = tex[w["texture"]]
        rot = np.eye(4)
        rot[:3, :3] = [[0, 0, 1], [1, 0, 0], [0, 1, 0]]  # Mitsuba (+Y pole, centre +Z) -> covray frame
        z = math.radians(float(w.get("rotation_deg", 0.0)))
        rz = np.eye(4)
        rz[:2, :2] = [[math.cos(z), -math.sin(z)], [math.sin(z), math.cos(z)]]
        scene["world"] = {
            "type": "envmap",
            "filename": t["source"]["path"],
            "scale": float(w.get("strength", 1.0)),
            "to_world": T((rz @ rot).tolist()),
        }
    return scene


def run_mitsuba(desc: dict, variant: str, spps: list[int], threads: int, out: Path, tag: str) -> dict:
    import drjit as dr
    import mitsuba as mi

    mi.set_variant(variant)
    dr.set_thread_count(threads)
    work = out / "mitsuba"
    work.mkdir(exist_ok=True)
    scene = mi.load_dict(mitsuba_dict(desc, spps[0], work))
    mi.render(scene, spp=1)  # warm-up (JIT compilation in llvm variants)
    points = []
    for spp in spps:
        t0 = time.perf_counter()
        img = mi.render(scene, spp=spp, seed=0)
        arr = np.asarray(img, dtype=np.float32)[..., :3]
        secs = time.perf_counter() - t0
        np.save(out / f"{tag}_{spp}.npy", arr)
        points.append({"spp": spp, "seconds": secs, "image": f"{tag}_{spp}.npy"})
    return {"points": points, "version": f"mitsuba {mi.__version__} {variant}"}


# ------------------------------------------------------------------------ Cycles


def _linear_copy(path: str, work: Path) -> str:
    """A float EXR of the sRGB image at `path`, decoded with the sRGB transfer function.
    Cycles keeps 8-bit sRGB images encoded and decodes after interpolating, so bilinear lookups
    across a dark/bright texel edge come out darker than interpolating decoded values (as covray
    and Mitsuba do): 0.88x the mean on a fine checker."""
    import OpenImageIO as oiio

    # Written afresh every time: a copy kept from an earlier run under the same name would
    # silently stand in for a changed texture (it did, when the bench scenes were rebuilt).
    dst = work / (Path(path).stem + "_linear.exr")
    buf = oiio.ImageBuf(path)
    px = np.asarray(buf.get_pixels(oiio.FLOAT), dtype=np.float32)
    if px.ndim == 2:
        px = px[..., None]
    c = px[..., :3]
    px[..., :3] = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    spec = oiio.ImageSpec(px.shape[1], px.shape[0], px.shape[2], oiio.FLOAT)
    outb = oiio.ImageBuf(spec)
    outb.set_pixels(oiio.ROI(), px)
    if not outb.write(str(dst)):
        raise RuntimeError(f"texture {path}: could not write its linear copy {dst}: {outb.geterror()}")
    return str(dst)


def _cycles_image(nt: Any, t: dict, non_color: bool, work: Path) -> Any:
    import bpy

    if t["type"] != "image" or "path" not in t["source"]:
        raise ValueError(f"texture {t['name']}: only file textures have a Cycles mapping")
    _identity_uv(t, "Cycles")
    node = nt.nodes.new("ShaderNodeTexImage")
    path = t["source"]["path"]
    if t.get("color_space") == "srgb" and not non_color:
        path = _linear_copy(path, work)
    node.image = bpy.data.images.load(path, check_existing=True)
    node.image.colorspace_settings.name = "Non-Color"  # texels used as stored (linear)
    node.interpolation = "Linear"  # bilinear: the reference's point lookups
    node.extension = {"clamp": "EXTEND", "mirror": "MIRROR"}.get(t.get("wrap", "repeat"), "REPEAT")
    return node


def cycles_build(desc: dict, threads: int, work: Path) -> Any:
    """A bpy scene equivalent to `desc` (see the module docstring for the mapping)."""
    import bpy
    from mathutils import Matrix

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device = "CPU"
    c.use_adaptive_sampling = False
    c.use_denoising = False
    max_depth = int(desc["integrator"].get("max_depth", 8))
    if max_depth < 2:
        raise ValueError(f"max_depth {max_depth}: Cycles always traces direct lighting")
    bounces = max_depth - 2  # Cycles' max_bounces N is Mitsuba's / covray's max_depth N + 2
    c.max_bounces = c.diffuse_bounces = c.glossy_bounces = c.transmission_bounces = bounces
    c.volume_bounces = 0
    c.transparent_max_bounces = bounces
    c.caustics_reflective = c.caustics_refractive = True
    c.blur_glossy = 0.0
    c.sample_clamp_direct = c.sample_clamp_indirect = 0.0
    c.light_sampling_threshold = 0.0
    c.pixel_filter_type = "BOX"
    c.filter_width = 2.0 * float(desc["film"].get("filter", {}).get("radius", 0.5))
    if desc["film"].get("filter", {}).get("type", "box") != "box":
        raise ValueError("film filter: only the box filter has a Cycles mapping here")
    c.use_animated_seed = False
    scene.render.use_persistent_data = True  # later renders reuse the synced scene and BVH
    scene.render.threads_mode = "FIXED"
    scene.render.threads = threads
    scene.render.resolution_x = int(desc["film"]["width"])
    scene.render.resolution_y = int(desc["film"]["height"])
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    ims = scene.render.image_settings
    if hasattr(ims, "media_type"):
        ims.media_type = "IMAGE"
    ims.file_format = "OPEN_EXR"
    ims.color_mode = "RGB"
    ims.color_depth = "32"
    ims.exr_codec = "ZIP"

    tex = {t["name"]: t for t in desc.get("textures", [])}

    def color_input(nt: Any, sock: Any, value: Any, non_color: bool = False) -> None:
        if isinstance(value, dict):
            s = value.get("scale", [1, 1, 1])
            if max(abs(float(x) - 1.0) for x in (s if isinstance(s, list) else [s])) > 1e-6:
                raise ValueError(f"texture {value['texture']}: scaled textures have no Cycles mapping here")
            node = _cycles_image(nt, tex[value["texture"]], non_color, work)
            nt.links.new(node.outputs["Color"], sock)
            return
        v = [float(value)] * 3 if np.isscalar(value) else [float(x) for x in value]
        sock.default_value = (*v, 1.0) if len(sock.default_value) == 4 else v

    def material(m: dict) -> Any:
        mat = bpy.data.materials.new(m["name"])
        if mat.node_tree is None:
            mat.use_nodes = True
        nt = mat.node_tree
        for n in list(nt.nodes):
            if n.bl_idname != "ShaderNodeOutputMaterial":
                nt.nodes.remove(n)
        out = next(n for n in nt.nodes if n.bl_idname == "ShaderNodeOutputMaterial")
        b = m["bsdf"]
        t = b["type"]
        if t == "diffuse":
            sh = nt.nodes.new("ShaderNodeBsdfDiffuse")
            sh.inputs["Roughness"].default_value = 0.0
            color_input(nt, sh.inputs["Color"], b.get("reflectance", 0.5))
        elif t in ("principled", "conductor"):
            sh = nt.nodes.new("ShaderNodeBsdfPrincipled")
            sh.distribution = "GGX"  # single scattering, as Mitsuba's principled
            if t == "conductor":
                color_input(nt, sh.inputs["Base Color"], b.get("fresnel", {}).get("schlick", 1.0))
                sh.inputs["Metallic"].default_value = 1.0
                sh.inputs["Specular Tint"].default_value = (1.0, 1.0, 1.0, 1.0)
            else:
                color_input(nt, sh.inputs["Base Color"], b.get("base_color", [0.8] * 3))
                sh.inputs["Metallic"].default_value = float(b.get("metallic", 0.0))
                sh.inputs["IOR"].default_value = float(b.get("ior", 1.5))
                # Blender 4+: F0 = F0(IOR) * 2 * level, covray's `specular` (0.5 = the IOR's F0).
                sh.inputs["Specular IOR Level"].default_value = float(b.get("specular", 0.5))
                tint = float(b.get("specular_tint", 0.0))
                if tint > 0.0:
                    base = b.get("base_color", [0.8] * 3)
                    if isinstance(base, dict):
                        raise ValueError(f"material {m['name']}: specular_tint over a textured base colour")
                    bc = np.asarray(base, dtype=np.float64) * np.ones(3)
                    sh.inputs["Specular Tint"].default_value = (*((1 - tint) + tint * bc), 1.0)
                sh.inputs["Transmission Weight"].default_value = float(b.get("transmission", 0.0))
            sh.inputs["Roughness"].default_value = float(b.get("roughness", 0.5))
        elif t == "dielectric":
            sh = nt.nodes.new("ShaderNodeBsdfGlass")
            r = float(b.get("roughness", 0.0))
            sh.distribution = "GGX"  # roughness 0: Cycles treats it as sharp
            sh.inputs["Roughness"].default_value = r
            sh.inputs["IOR"].default_value = float(b.get("ior", 1.5))
            sh.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
        else:
            raise ValueError(f"material {m['name']}: bsdf {t!r} has no Cycles mapping")
        if "normal_map" in m:
            nm = m["normal_map"]
            if nm.get("flip_y"):
                raise ValueError(f"material {m['name']}: normal-map flip_y has no Cycles mapping here")
            nmap = nt.nodes.new("ShaderNodeNormalMap")
            nmap.space = "TANGENT"
            nmap.uv_map = "UVMap"
            nmap.inputs["Strength"].default_value = float(nm.get("strength", 1.0))
            img = _cycles_image(nt, tex[nm["texture"]], True, work)
            nt.links.new(img.outputs["Color"], nmap.inputs["Color"])
            nt.links.new(nmap.outputs["Normal"], sh.inputs["Normal"])
        surface = sh.outputs[0]
        if "emission" in m:
            em = nt.nodes.new("ShaderNodeEmission")
            strength = float(m.get("emission_strength") or 1.0)
            color_input(nt, em.inputs["Color"], m["emission"])
            em.inputs["Strength"].default_value = strength  # Cycles: strength 1 = radiance 1 on a mesh
            add = nt.nodes.new("ShaderNodeAddShader")
            nt.links.new(sh.outputs[0], add.inputs[0])
            if m.get("emission_two_sided"):
                nt.links.new(em.outputs[0], add.inputs[1])
                sampling = "FRONT_BACK"
            else:  # Cycles' emission is two-sided: black on the back face
                geo = nt.nodes.new("ShaderNodeNewGeometry")
                mix = nt.nodes.new("ShaderNodeMixShader")
                nt.links.new(geo.outputs["Backfacing"], mix.inputs["Fac"])
                nt.links.new(em.outputs[0], mix.inputs[1])
                nt.links.new(mix.outputs[0], add.inputs[1])
                sampling = "FRONT"
            for owner in (mat, getattr(mat, "cycles", None)):
                if owner is not None and hasattr(owner, "emission_sampling"):
                    owner.emission_sampling = sampling
            surface = add.outputs[0]
        nt.links.new(surface, out.inputs["Surface"])
        return mat

    mats = {m["name"]: material(m) for m in desc["materials"]}
    meshes: dict[str, Any] = {}
    for md in desc["meshes"]:
        p = np.asarray(md["positions"], dtype=np.float64).reshape(-1, 3)
        idx = np.asarray(md["indices"], dtype=np.int64).reshape(-1, 3)
        me = bpy.data.meshes.new(md["name"])
        me.from_pydata(p.tolist(), [], idx.tolist())
        me.update()
        if md.get("uvs") is not None:
            uv = np.asarray(md["uvs"], dtype=np.float32).reshape(-1, 2)
            layer = me.uv_layers.new(name="UVMap")
            lv = np.empty(len(me.loops), dtype=np.int64)
            me.loops.foreach_get("vertex_index", lv)
            layer.uv.foreach_set("vector", uv[lv].ravel())
        if md.get("normals") is not None:
            n = np.asarray(md["normals"], dtype=np.float64).reshape(-1, 3)
            me.polygons.foreach_set("use_smooth", [True] * len(me.polygons))
            me.normals_split_custom_set_from_vertices(n.tolist())
        if md.get("tangents") is not None:
            raise ValueError(f"mesh {md['name']}: given tangents have no Cycles mapping (MikkTSpace only)")
        meshes[md["name"]] = me
    for k, inst in enumerate(desc["instances"]):
        if len(set(inst["materials"])) != 1:
            raise ValueError(f"instance {inst['name']}: per-face materials are not mapped for Cycles")
        me = meshes[inst["mesh"]]
        if len(me.users_collection if hasattr(me, "users_collection") else []) or me.users:
            me = me.copy()  # one material slot per object: a shared mesh gets a copy per material
        me.materials.clear()
        me.materials.append(mats[inst["materials"][0]])
        ob = bpy.data.objects.new(f"inst{k}", me)
        ob.matrix_world = Matrix(_m4(inst.get("world_from_object", np.eye(4).ravel())).tolist())
        scene.collection.objects.link(ob)
    for k, light in enumerate(desc.get("lights", [])):
        if light["type"] != "distant":
            raise ValueError(f"light {k}: {light['type']!r} has no Cycles mapping here")
        irr = np.asarray(light["irradiance"], dtype=np.float64) * np.ones(3)
        ld = bpy.data.lights.new(f"sun{k}", "SUN")
        ld.energy = float(irr.max())  # a sun's strength is its irradiance (W/m²)
        ld.color = (irr / irr.max()).tolist()
        ld.angle = 0.0
        ob = bpy.data.objects.new(f"sun{k}", ld)
        d = np.asarray(light["direction"], dtype=np.float64)
        ob.rotation_mode = "QUATERNION"
        from mathutils import Vector

        ob.rotation_quaternion = Vector(d.tolist()).to_track_quat("-Z", "Y")
        scene.collection.objects.link(ob)
    world = bpy.data.worlds.new("World")
    if world.node_tree is None:
        world.use_nodes = True
    wnt = world.node_tree
    bg = next(n for n in wnt.nodes if n.bl_idname == "ShaderNodeBackground")
    w = desc.get("world", {"type": "none"})
    if w["type"] == "none":
        bg.inputs["Strength"].default_value = 0.0
    elif w["type"] == "constant":
        rad = np.asarray(w["radiance"], dtype=np.float64) * np.ones(3)
        bg.inputs["Color"].default_value = (*rad.tolist(), 1.0)
        bg.inputs["Strength"].default_value = 1.0
    elif w["type"] == "environment":
        # Blender's equirectangular map: +Z up, image centre towards +X, u growing towards -Y:
        # covray's frame (the Mitsuba mapping above is the same frame).
        env = wnt.nodes.new("ShaderNodeTexEnvironment")
        t = tex[w["texture"]]
        env.image = bpy.data.images.load(t["source"]["path"], check_existing=True)
        env.image.colorspace_settings.name = "Non-Color" if t.get("color_space") != "srgb" else "sRGB"
        env.interpolation = "Linear"
        rot = math.radians(float(w.get("rotation_deg", 0.0)))
        if abs(rot) > 0:
            coord = wnt.nodes.new("ShaderNodeTexCoord")
            mp = wnt.nodes.new("ShaderNodeMapping")
            mp.inputs["Rotation"].default_value = (0.0, 0.0, -rot)
            wnt.links.new(coord.outputs["Generated"], mp.inputs["Vector"])
            wnt.links.new(mp.outputs["Vector"], env.inputs["Vector"])
        wnt.links.new(env.outputs["Color"], bg.inputs["Color"])
        bg.inputs["Strength"].default_value = float(w.get("strength", 1.0))
    else:
        raise ValueError(f"world {w['type']!r} has no Cycles mapping")
    scene.world = world

    cam = desc["camera"]
    cd = bpy.data.cameras.new("Cam")
    cd.type = "PERSP"
    axis = cam.get("fov_axis", "x")
    cd.sensor_fit = {"x": "HORIZONTAL", "y": "VERTICAL"}.get(axis, "AUTO")
    cd.lens_unit = "FOV"
    cd.angle = math.radians(float(cam["fov_deg"]))
    cd.clip_start = float(cam.get("near_clip", 1e-3))
    cd.clip_end = float(cam.get("far_clip") or 1e7)
    sx, sy = (cam.get("shift") or [0.0, 0.0])[:2]
    if abs(sx) + abs(sy) > 0:
        raise ValueError("camera shift has no Cycles mapping here")
    ob = bpy.data.objects.new("Cam", cd)
    if "matrix" in cam["placement"]:
        M = _m4(cam["placement"]["matrix"])  # both look down -Z with +Y up
    else:
        la = cam["placement"]["look_at"]
        o, tgt = np.asarray(la["origin"], float), np.asarray(la["target"], float)
        up = np.asarray(la.get("up", [0, 0, 1]), float)
        zc = o - tgt
        zc /= np.linalg.norm(zc)
        xc = np.cross(up, zc)
        xc /= np.linalg.norm(xc)
        yc = np.cross(zc, xc)
        M = np.eye(4)
        M[:3, 0], M[:3, 1], M[:3, 2], M[:3, 3] = xc, yc, zc, o
    ob.matrix_world = Matrix(M.tolist())
    scene.collection.objects.link(ob)
    scene.camera = ob
    return scene


def run_cycles(desc: dict, spps: list[int], threads: int, out: Path, tag: str) -> dict:
    """Renders the sweep. Blender's render operator also syncs the scene and writes the EXR;
    with persistent data the sync happens once (the warm-up), and the remaining fixed cost of
    an operator call is measured by 1-spp renders and taken off: seconds = (t(spp) - t(1)) *
    spp / (spp - 1), the time of the spp sample passes alone."""
    import bpy
    import OpenImageIO as oiio

    work = out / "cycles"
    work.mkdir(exist_ok=True)
    scene = cycles_build(desc, threads, work)

    def once(spp: int, seed: int, name: str) -> float:
        scene.cycles.samples = spp
        scene.cycles.seed = seed
        scene.render.filepath = str(work / name)
        t = time.perf_counter()
        bpy.ops.render.render(write_still=True)
        return time.perf_counter() - t

    warm = once(1, 0, "warmup.exr")
    t1 = min(once(1, 0, "one.exr") for _ in range(3))
    points = []
    for spp in spps:
        wall = once(spp, 0, f"{tag}_{spp}.exr")
        secs = (wall - t1) * spp / (spp - 1) if spp > 1 else wall
        buf = oiio.ImageBuf(str(work / f"{tag}_{spp}.exr"))
        arr = buf.get_pixels(oiio.FLOAT)
        if arr is None or arr.size == 0:
            raise RuntimeError(f"Cycles wrote no readable {tag}_{spp}.exr: {buf.geterror()}")
        arr = np.asarray(arr, dtype=np.float32)[..., :3]
        np.save(out / f"{tag}_{spp}.npy", arr)
        points.append({"spp": spp, "seconds": max(secs, 1e-6), "wall": wall, "image": f"{tag}_{spp}.npy"})
    return {
        "points": points,
        "version": f"Blender {bpy.app.version_string} Cycles CPU",
        "warmup_seconds": warm,
        "fixed_seconds": t1,
    }


def main() -> int:
    job = json.loads(Path(sys.argv[1]).read_text())
    out = Path(job["out"])
    result: dict[str, Any] = {}
    for peer in job["peers"]:
        try:
            if peer in ("mitsuba_llvm", "mitsuba_scalar"):
                variant = "llvm_ad_rgb" if peer == "mitsuba_llvm" else "scalar_rgb"
                result[peer] = run_mitsuba(job["desc"], variant, job["spp"], job["threads"], out, peer)
            elif peer == "cycles":
                result[peer] = run_cycles(job["desc"], job["spp"], job["threads"], out, peer)
            else:
                result[peer] = {"error": f"unknown peer {peer!r}"}
        except (ImportError, ValueError, RuntimeError) as e:
            result[peer] = {
                "error": f"{type(e).__name__}: {str(e).strip().splitlines()[0] if str(e).strip() else ''}"
            }
        print(f"{peer}: {result[peer].get('error') or 'ok'}", flush=True)
    (out / "result.json").write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
