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
``path`` with covray's max depth and Russian-roulette depth.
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
                result[peer] = {
                    "error": "the Cycles conversion (bpy build from the SceneDesc) is not written yet"
                }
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
