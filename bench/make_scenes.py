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
            {"type": "checker", "name": "checks", "color0": [1, 1, 1], "color1": [0, 0, 0],
             "checks": [CHECKS, CHECKS]},
        ],
        "materials": [
            {"name": "floor", "bsdf": {"type": "conductor", "roughness": ROUGHNESS,
                                       "fresnel": {"schlick": 1.0}}},
            {"name": "wall", "bsdf": {"type": "diffuse", "reflectance": {"texture": "checks"}}},
            {"name": "light", "bsdf": {"type": "diffuse", "reflectance": 0.0},
             "emission": [LIGHT_RADIANCE] * 3},
        ],
        "meshes": [
            quad("ground", [(-4, -7, 0), (4, -7, 0), (4, 2, 0), (-4, 2, 0)]),
            quad("wall", [(-3, 2, 0), (3, 2, 0), (3, 2, 6), (-3, 2, 6)]),
            quad("light", [(lx - h, ly - h, lz), (lx - h, ly + h, lz),
                           (lx + h, ly + h, lz), (lx + h, ly - h, lz)]),
        ],
        "instances": [
            {"mesh": "ground", "materials": ["floor"]},
            {"mesh": "wall", "materials": ["wall"]},
            {"mesh": "light", "materials": ["light"]},
        ],
    }


def main():
    os.makedirs(os.path.join(HERE, "scenes"), exist_ok=True)
    path = os.path.join(HERE, "scenes", "glossy_checker.json")
    with open(path, "w") as f:
        json.dump(glossy_checker(), f, indent=1)
    print("wrote", path)


if __name__ == "__main__":
    main()
