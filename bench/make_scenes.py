"""Write covray scene descriptions of the benchmark scenes into bench/scenes/.

    python bench/make_scenes.py

glossy_checker.json is the exact equivalent of the shared peer scene (../shared/peers/
checker_scene.py): the same triangles, camera, light and materials. Its 256x256 one-texel-per-
check texture with nearest lookup is written as covray's procedural checker with 256 checks per
uv unit, which samples identically (white at uv (0, 0), the image's bottom-left texel).
"""

import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))

RES = 256
CAM_ORIGIN = [0.0, -6.0, 1.2]
CAM_TARGET = [0.0, 1.0, 0.6]
FOV_DEG = 40.0
ROUGHNESS = 0.1
LIGHT_CENTER = (1.0, -0.5, 6.5)
LIGHT_HALF = 1.0
LIGHT_RADIANCE = 50.0
MAX_DEPTH = 8  # Mitsuba max_depth 8 == Cycles max_bounces 6
CHECKS = 256


def quad(name, p):
    return {
        "name": name,
        "positions": [c for v in p for c in v],
        "indices": [0, 1, 2, 0, 2, 3],
        "uvs": [0, 0, 1, 0, 1, 1, 0, 1],
    }


def glossy_checker():
    lx, ly, lz = LIGHT_CENTER
    h = LIGHT_HALF
    return {
        "camera": {
            "placement": {"look_at": {"origin": CAM_ORIGIN, "target": CAM_TARGET, "up": [0, 0, 1]}},
            "fov_deg": FOV_DEG,
            "fov_axis": "x",
        },
        "film": {"width": RES, "height": RES, "filter": {"type": "box", "radius": 0.5}},
        "integrator": {"type": "pt", "max_depth": MAX_DEPTH, "rr_depth": 5},
        "sampler": {"type": "sobol", "spp": 64, "seed": 0},
        "textures": [
            {
                "type": "checker",
                "name": "checks",
                "color0": [1, 1, 1],
                "color1": [0, 0, 0],
                "checks": [CHECKS, CHECKS],
            },
        ],
        "materials": [
            {
                "name": "floor",
                "bsdf": {"type": "conductor", "roughness": ROUGHNESS, "fresnel": {"schlick": 1.0}},
            },
            {"name": "wall", "bsdf": {"type": "diffuse", "reflectance": {"texture": "checks"}}},
            {
                "name": "light",
                "bsdf": {"type": "diffuse", "reflectance": 0.0},
                "emission": [LIGHT_RADIANCE] * 3,
            },
        ],
        "meshes": [
            quad("ground", [(-4, -7, 0), (4, -7, 0), (4, 2, 0), (-4, 2, 0)]),
            quad("wall", [(-3, 2, 0), (3, 2, 0), (3, 2, 6), (-3, 2, 6)]),
            quad(
                "light",
                [(lx - h, ly - h, lz), (lx - h, ly + h, lz), (lx + h, ly + h, lz), (lx + h, ly - h, lz)],
            ),
        ],
        "instances": [
            {"mesh": "ground", "materials": ["floor"]},
            {"mesh": "wall", "materials": ["wall"]},
            {"mesh": "light", "materials": ["light"]},
        ],
    }


def icosphere(name, center, radius, subdivisions):
    """Icosphere mesh with smooth per-vertex normals."""
    t = (1.0 + 5.0**0.5) / 2.0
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

    def unit(v):
        n = sum(c * c for c in v) ** 0.5
        return tuple(c / n for c in v)

    verts = [unit(v) for v in verts]

    def mid(a, b, cache):
        key = (min(a, b), max(a, b))
        if key not in cache:
            verts.append(unit(tuple((verts[a][k] + verts[b][k]) / 2 for k in range(3))))
            cache[key] = len(verts) - 1
        return cache[key]

    for _ in range(subdivisions):
        cache = {}
        new = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b, cache), mid(b, c, cache), mid(c, a, cache)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new

    def r6(x):
        return round(x, 6)

    return {
        "name": name,
        "positions": [r6(center[k] + radius * v[k]) for v in verts for k in range(3)],
        "normals": [r6(v[k]) for v in verts for k in range(3)],
        "indices": [i for f in faces for i in f],
    }


def demo():
    """The bundled demo: metal, glass and plastic spheres on a finely checkered floor."""
    lamp = [(-1.0, -1.0, 4.0), (-1.0, 1.0, 4.0), (1.0, 1.0, 4.0), (1.0, -1.0, 4.0)]
    floor = quad("floor", [(-30, -30, 0), (30, -30, 0), (30, 30, 0), (-30, 30, 0)])
    floor["uvs"] = [0, 0, 60, 0, 60, 60, 0, 60]
    return {
        "camera": {
            "placement": {
                "look_at": {"origin": [0.0, -6.5, 1.6], "target": [0.0, 0.0, 0.6], "up": [0, 0, 1]}
            },
            "fov_deg": 38.0,
            "fov_axis": "x",
        },
        "film": {"width": 480, "height": 270, "filter": {"type": "gaussian", "radius": 1.5, "sigma": 0.5}},
        "integrator": {"type": "auto", "max_depth": 12, "rr_depth": 5},
        "sampler": {"type": "sobol", "spp": 64, "seed": 0},
        "textures": [
            {
                "type": "checker",
                "name": "checks",
                "color0": [0.8, 0.8, 0.8],
                "color1": [0.1, 0.1, 0.1],
                "checks": [4, 4],
            },
        ],
        "materials": [
            {"name": "floor", "bsdf": {"type": "diffuse", "reflectance": {"texture": "checks"}}},
            {
                "name": "gold",
                "bsdf": {
                    "type": "conductor",
                    "roughness": 0.25,
                    "fresnel": {"complex": {"eta": [0.143, 0.374, 1.442], "k": [3.983, 2.385, 1.603]}},
                },
            },
            {"name": "glass", "bsdf": {"type": "dielectric", "roughness": 0.0, "ior": 1.5}},
            {
                "name": "plastic",
                "bsdf": {"type": "principled", "base_color": [0.05, 0.2, 0.6], "roughness": 0.3},
            },
            {
                "name": "lamp",
                "bsdf": {"type": "diffuse", "reflectance": 0.0},
                "emission": [1.0, 0.95, 0.85],
                "emission_strength": 12.0,
            },
        ],
        "meshes": [
            floor,
            icosphere("ball", (0, 0, 0), 1.0, 3),
            quad("lamp", lamp),
        ],
        "instances": [
            {"mesh": "floor", "materials": ["floor"]},
            {
                "mesh": "ball",
                "materials": ["gold"],
                "world_from_object": [0.6, 0, 0, -1.5, 0, 0.6, 0, 0.2, 0, 0, 0.6, 0.6, 0, 0, 0, 1],
            },
            {
                "mesh": "ball",
                "materials": ["glass"],
                "world_from_object": [0.6, 0, 0, 0.0, 0, 0.6, 0, -0.6, 0, 0, 0.6, 0.6, 0, 0, 0, 1],
            },
            {
                "mesh": "ball",
                "materials": ["plastic"],
                "world_from_object": [0.6, 0, 0, 1.5, 0, 0.6, 0, 0.2, 0, 0, 0.6, 0.6, 0, 0, 0, 1],
            },
            {"mesh": "lamp", "materials": ["lamp"]},
        ],
        "world": {"type": "constant", "radiance": [0.25, 0.32, 0.45]},
    }


def write(path, scene):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        json.dump(scene, f, separators=(",", ":"))
    print("wrote", path)


def main():
    write(os.path.join(HERE, "scenes", "glossy_checker.json"), glossy_checker())
    write(os.path.join(HERE, "..", "scenes", "demo.json"), demo())


if __name__ == "__main__":
    main()
