"""Build covray's statistical-test scenes and write them as SceneDesc JSON.

Two small scenes, in covray's SceneDesc schema (rust/scene/src/desc.rs: Z up,
row-major world_from_object matrices, camera looking down local -Z):

- ``cornell``: a 2x2x2 Cornell-like room (red wall on the left of the image,
  green on the right), a tall rotated Lambertian box, a rough gold icosphere
  and a one-sided 0.5x0.5 area light under the ceiling facing down.
- ``glass``: a diffuse floor and back wall, a smooth dielectric icosphere and a
  rough dielectric box, a one-sided area light above and a constant world.

Meshes carry no normals, uvs or tangents, so shading is faceted and the same in
every renderer. Run (from the repository root)::

    /work/.peers-venv/bin/python tests/peers/scenes.py [--out tests/scenes]

which writes ``cornell.json`` and ``glass.json`` (compact JSON) into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

RES = 64
DEFAULT_OUT = Path(__file__).resolve().parent.parent / "scenes"


# --------------------------------------------------------------------------- geometry


def quad(center, u, v):
    """Rectangle centre +- u +- v; its front face (CCW winding) has normal u x v."""
    c, u, v = (np.asarray(a, np.float64) for a in (center, u, v))
    pos = np.array([c - u - v, c + u - v, c + u + v, c - u + v])
    idx = np.array([[0, 1, 2], [0, 2, 3]])
    return pos, idx


def box(size):
    """Axis-aligned box [-sx/2, sx/2] x [-sy/2, sy/2] x [0, sz] with outward faces."""
    sx, sy, sz = (s / 2.0 for s in size)
    parts = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = sign
            a, b = [(axis + 1) % 3, (axis + 2) % 3]
            u = np.zeros(3)
            v = np.zeros(3)
            u[a] = 1.0
            v[b] = sign
            half = np.array([sx, sy, sz])
            parts.append(quad(n * half, u * half, v * half))
    pos, idx = merge(parts)
    pos[:, 2] += sz  # sit on z = 0
    return pos, idx


def icosphere(subdivisions, radius=1.0):
    """Icosahedron refined `subdivisions` times, vertices on a sphere; faces point out."""
    t = (1.0 + math.sqrt(5.0)) / 2.0
    verts = [
        (-1, t, 0),
        (1, t, 0),
        (-1, -t, 0),
        (1, -t, 0),
        (0, -1, t),
        (0, 1, t),
        (0, -1, -t),
        (0, 1, -t),
        (t, 0, -1),
        (t, 0, 1),
        (-t, 0, -1),
        (-t, 0, 1),
    ]
    faces = [
        (0, 11, 5),
        (0, 5, 1),
        (0, 1, 7),
        (0, 7, 10),
        (0, 10, 11),
        (1, 5, 9),
        (5, 11, 4),
        (11, 10, 2),
        (10, 7, 6),
        (7, 1, 8),
        (3, 9, 4),
        (3, 4, 2),
        (3, 2, 6),
        (3, 6, 8),
        (3, 8, 9),
        (4, 9, 5),
        (2, 4, 11),
        (6, 2, 10),
        (8, 6, 7),
        (9, 8, 1),
    ]
    verts = [np.array(p, np.float64) / np.linalg.norm(p) for p in verts]
    for _ in range(subdivisions):
        cache = {}
        refined = []
        for a, b, c in faces:
            ab, bc, ca = (_midpoint(verts, cache, i, j) for i, j in ((a, b), (b, c), (c, a)))
            refined += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = refined
    pos = np.array(verts) * radius
    idx = np.array(faces)
    check_outward(pos, idx, pos.mean(axis=0))
    return pos, idx


def _midpoint(verts, cache, i, j):
    """Index of the unit-sphere midpoint of edge (i, j), appending it to `verts` once."""
    key = (min(i, j), max(i, j))
    if key not in cache:
        m = verts[i] + verts[j]
        verts.append(m / np.linalg.norm(m))
        cache[key] = len(verts) - 1
    return cache[key]


def merge(parts):
    """Concatenate (positions, indices) pairs into one mesh."""
    pos, idx, base = [], [], 0
    for p, i in parts:
        pos.append(p)
        idx.append(i + base)
        base += len(p)
    return np.concatenate(pos), np.concatenate(idx)


def face_normals(pos, idx):
    """Geometric normals normalize(cross(p1 - p0, p2 - p0)), one per triangle."""
    p0, p1, p2 = (pos[idx[:, k]] for k in range(3))
    n = np.cross(p1 - p0, p2 - p0)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def check_outward(pos, idx, inside):
    """Assert every face of a convex mesh points away from the point `inside`."""
    centroids = pos[idx].mean(axis=1)
    if not np.all(np.einsum("ij,ij->i", face_normals(pos, idx), centroids - inside) > 0):
        raise AssertionError("mesh has inward-facing triangles")


def check_facing(pos, idx, normal):
    """Assert every face of a flat mesh has the given geometric normal."""
    if not np.allclose(face_normals(pos, idx), np.asarray(normal, np.float64), atol=1e-9):
        raise AssertionError(f"quad does not face {normal}")


# --------------------------------------------------------------------------- SceneDesc


def rot_z_translate(deg, t):
    """Row-major world_from_object: rotation about +Z by `deg`, then translation `t`."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    m = [c, -s, 0.0, t[0], s, c, 0.0, t[1], 0.0, 0.0, 1.0, t[2], 0.0, 0.0, 0.0, 1.0]
    return [round(x, 7) + 0.0 for x in m]  # + 0.0 turns -0.0 into 0.0


def mesh_desc(name, pos, idx):
    """A MeshDesc with rounded positions (the JSON numbers are the geometry)."""
    return {
        "name": name,
        "positions": [round(float(x), 6) for x in pos.reshape(-1)],
        "indices": [int(i) for i in idx.reshape(-1)],
    }


def diffuse(name, rgb):
    return {"name": name, "bsdf": {"type": "diffuse", "reflectance": list(rgb)}}


def light_material(name, radiance):
    """A one-sided emitter with a black Lambertian BSDF."""
    return {
        "name": name,
        "bsdf": {"type": "diffuse", "reflectance": [0.0, 0.0, 0.0]},
        "emission": [radiance] * 3,
    }


def common(origin, target, fov, max_depth):
    return {
        "camera": {
            "placement": {"look_at": {"origin": origin, "target": target, "up": [0.0, 0.0, 1.0]}},
            "fov_deg": fov,
            "fov_axis": "x",
        },
        "film": {"width": RES, "height": RES, "filter": {"type": "box", "radius": 0.5}},
        "integrator": {"type": "pt", "max_depth": max_depth, "rr_depth": 5},
        "sampler": {"type": "sobol", "spp": 64, "seed": 0},
    }


def cornell():
    """Room x, y in [-1, 1], z in [0, 2]; open towards the camera at -y."""
    walls = {
        # name: (center, u, v, material); u x v is the inward normal
        "floor": ((0, 0, 0), (1, 0, 0), (0, 1, 0), "white", (0, 0, 1)),
        "ceiling": ((0, 0, 2), (0, 1, 0), (1, 0, 0), "white", (0, 0, -1)),
        "back": ((0, 1, 1), (1, 0, 0), (0, 0, 1), "white", (0, -1, 0)),
        "left": ((-1, 0, 1), (0, 1, 0), (0, 0, 1), "red", (1, 0, 0)),
        "right": ((1, 0, 1), (0, 0, 1), (0, 1, 0), "green", (-1, 0, 0)),
    }
    meshes, instances = [], []
    for name, (c, u, v, mat, n) in walls.items():
        pos, idx = quad(c, u, v)
        check_facing(pos, idx, n)
        meshes.append(mesh_desc(name, pos, idx))
        instances.append({"name": name, "mesh": name, "materials": [mat]})

    # light: 0.5 x 0.5 at z = 1.98, facing down
    pos, idx = quad((0.0, 0.0, 1.98), (0, 0.25, 0), (0.25, 0, 0))
    check_facing(pos, idx, (0, 0, -1))
    meshes.append(mesh_desc("light", pos, idx))
    instances.append({"name": "light", "mesh": "light", "materials": ["light"]})

    pos, idx = box((0.6, 0.6, 1.2))
    check_outward(pos, idx, np.array([0.0, 0.0, 0.6]))
    meshes.append(mesh_desc("tall_box", pos, idx))
    instances.append(
        {
            "name": "tall_box",
            "mesh": "tall_box",
            "materials": ["white"],
            "world_from_object": rot_z_translate(20.0, (-0.38, 0.35, 0.0)),
        }
    )

    pos, idx = icosphere(2, 0.4)
    meshes.append(mesh_desc("gold_sphere", pos, idx))
    instances.append(
        {
            "name": "gold_sphere",
            "mesh": "gold_sphere",
            "materials": ["gold"],
            # rest just above the floor
            "world_from_object": rot_z_translate(0.0, (0.42, -0.3, 1e-3 - pos[:, 2].min())),
        }
    )

    # fov 37: the room fills the frame (39.3 leaves a one-pixel black ring at the open front)
    scene = common([0.0, -3.9, 1.0], [0.0, 0.0, 1.0], 37.0, 8)
    scene["materials"] = [
        diffuse("white", (0.725, 0.71, 0.68)),
        diffuse("red", (0.63, 0.065, 0.05)),
        diffuse("green", (0.14, 0.45, 0.091)),
        {
            "name": "gold",
            "bsdf": {
                "type": "conductor",
                "roughness": 0.5,
                "fresnel": {"complex": {"eta": [0.143, 0.374, 1.442], "k": [3.983, 2.385, 1.603]}},
            },
        },
        light_material("light", 17.0),
    ]
    scene["meshes"] = meshes
    scene["instances"] = instances
    scene["world"] = {"type": "none"}
    return scene


def glass():
    """Floor z = 0 and back wall y = 2; glass icosphere and rough glass box on the floor."""
    meshes, instances = [], []
    pos, idx = quad((0, -1.5, 0), (4, 0, 0), (0, 3.5, 0))
    check_facing(pos, idx, (0, 0, 1))
    meshes.append(mesh_desc("floor", pos, idx))
    instances.append({"name": "floor", "mesh": "floor", "materials": ["floor"]})

    pos, idx = quad((0, 2, 2), (4, 0, 0), (0, 0, 2))
    check_facing(pos, idx, (0, -1, 0))
    meshes.append(mesh_desc("wall", pos, idx))
    instances.append({"name": "wall", "mesh": "wall", "materials": ["wall"]})

    pos, idx = quad((0.3, -0.4, 3.0), (0, 0.6, 0), (0.6, 0, 0))
    check_facing(pos, idx, (0, 0, -1))
    meshes.append(mesh_desc("light", pos, idx))
    instances.append({"name": "light", "mesh": "light", "materials": ["light"]})

    pos, idx = icosphere(2, 0.5)
    meshes.append(mesh_desc("glass_sphere", pos, idx))
    instances.append(
        {
            "name": "glass_sphere",
            "mesh": "glass_sphere",
            "materials": ["glass"],
            "world_from_object": rot_z_translate(0.0, (-0.55, 0.0, 1e-3 - pos[:, 2].min())),
        }
    )

    pos, idx = box((0.6, 0.6, 0.6))
    meshes.append(mesh_desc("rough_box", pos, idx))
    instances.append(
        {
            "name": "rough_box",
            "mesh": "rough_box",
            "materials": ["rough_glass"],
            "world_from_object": rot_z_translate(30.0, (0.65, 0.15, 1e-3)),
        }
    )

    scene = common([0.0, -4.0, 1.6], [0.0, 0.0, 0.45], 40.0, 12)
    scene["materials"] = [
        diffuse("floor", (0.35, 0.45, 0.6)),
        diffuse("wall", (0.75, 0.55, 0.3)),
        {"name": "glass", "bsdf": {"type": "dielectric", "roughness": 0.0, "ior": 1.5}},
        {"name": "rough_glass", "bsdf": {"type": "dielectric", "roughness": 0.4, "ior": 1.5}},
        light_material("light", 15.0),
    ]
    scene["meshes"] = meshes
    scene["instances"] = instances
    scene["world"] = {"type": "constant", "radiance": [0.2, 0.2, 0.2]}
    return scene


SCENES = {"cornell": cornell, "glass": glass}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for name, build in SCENES.items():
        path = args.out / f"{name}.json"
        path.write_text(json.dumps(build(), separators=(",", ":")) + "\n")
        print(f"wrote {path} ({path.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
