"""The bias of normal-map filtering on periodic bumps: SNAILS with the sin·sin normal map of
`cpt_scenes._bumpy_normal_map` instead of random bumps.

    python bench/periodic_bumps.py [--out docs/figures/snails_periodic_bumps.png] [--ref-spp 256]

Writes one PNG, three panels: unfiltered `pt` (the reference), unfiltered `pt` at 4 spp and
`cpt` at 4 spp, tone-mapped x/(1+x). The sin·sin bumps' slopes are bounded and their aggregate
NDF is square, so the sun's highlight in the reference is a diamond; the filtered lobe, a GGX
widened by the slopes' covariance, is round. That shape error is a bias no sample count
removes, and it is why the SNAILS benchmark uses random bumps. Prints the MSE of both 4-spp
images against the reference.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import cpt_scenes  # noqa: E402
from PIL import Image  # noqa: E402

import covray  # noqa: E402


def periodic_snails(integrator: str, filt: bool, spp: int) -> dict:
    d = cpt_scenes.snails(integrator, filt, spp)
    d["textures"] = [t for t in d["textures"] if t["name"] != "bumps"]
    d["textures"].append(cpt_scenes._bumpy_normal_map(freq=24, amp=0.35))
    for m in d["meshes"]:
        if m["name"].startswith("shell"):
            # 8 repeats of 24 bumps around: about two pixels per bump.
            m["uvs"] = [x * 0.25 for x in m["uvs"]]
    return d


def render(integrator: str, filt: bool, spp: int, seed: int) -> np.ndarray:
    d = periodic_snails(integrator, filt, spp)
    d["sampler"]["seed"] = seed
    res = covray.render(covray.Scene.from_dict(d), spp=spp, threads=2)
    return np.asarray(res.layers["beauty"][..., :3], dtype=np.float64)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=os.path.join(HERE, "..", "docs", "figures", "snails_periodic_bumps.png"))
    ap.add_argument("--ref-spp", type=int, default=256)
    a = ap.parse_args()
    ref = render("pt", False, a.ref_spp, 99)
    pt4 = render("pt", False, 4, 0)
    cpt4 = render("cpt", True, 4, 0)
    for name, img in (("pt (point) 4 spp", pt4), ("cpt 4 spp", cpt4)):
        print(f"{name}: MSE {np.mean((img - ref) ** 2):.3e}")

    def tone(x: np.ndarray) -> np.ndarray:
        return np.clip(x / (1.0 + x), 0.0, 1.0) ** (1 / 2.2)

    strip = np.concatenate([tone(ref), tone(pt4), tone(cpt4)], axis=1)
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    Image.fromarray((strip * 255 + 0.5).astype(np.uint8)).save(a.out)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
