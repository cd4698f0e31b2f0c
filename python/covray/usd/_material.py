"""UsdShade materials (UsdPreviewSurface networks) as covray materials and textures.

A UsdPreviewSurface becomes covray's ``principled`` BSDF: diffuseColor -> base_color, metallic,
roughness (covray's alpha = roughness^2, as UsdPreviewSurface), ior; emissiveColor -> emission.
The specular workflow scales the dielectric F0 to specularColor's luminance; a surface whose
specular reflectance is zero (specular workflow, specularColor 0, no clearcoat) is exactly
Lambertian and becomes covray's ``diffuse`` BSDF.

UsdUVTexture nodes become image textures (file, sourceColorSpace, wrapS/T per axis, scale and
bias, fallback, the rgb/r/g/b/a outputs); a UsdTransform2d between the texture and its
UsdPrimvarReader_float2 becomes the texture's uv scale, rotation and offset. Texture files the
core decodes itself (PNG, JPEG, TIFF, HDR, EXR) are passed by path; other formats are read with
OpenImageIO into memory. UDIM paths (``<UDIM>``) become a ``udim`` texture of every tile on disk,
the node's fallback where a tile is missing.

``normal`` fed by a UsdUVTexture becomes the material's ``normal_map`` (the texture's scale and
bias become strength and flip_y, or are baked into the texels when no strength says the same);
``displacement`` fed by a UsdUVTexture becomes ``displacement`` (midlevel = -bias / scale,
scale = scale, in stage units along the normal, object space). Both maps are data (never
sRGB-decoded) and filtered with EWA (:meth:`Materials._extra_inputs`).

``opacity`` becomes the material's coverage (``opacityThreshold`` > 0: a cutout); a constant
``clearcoat`` is folded into the specular layer. What covray's SceneDesc cannot express yet
(clearcoatRoughness, bias on emissiveColor, rotations on normal and displacement maps, ...) is
listed in the warning summary with the material's path (docs/usd.md).
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pxr import Sdf, UsdShade

from covray.usd._inputs import checked
from covray.usd._summary import Summary

# Formats covray-core decodes from a path (rust/core's image crate features).
CORE_FORMATS = frozenset({".png", ".jpg", ".jpeg", ".tif", ".tiff", ".hdr", ".exr"})
FLOAT_FORMATS = frozenset({".exr", ".hdr"})

DEFAULT_MATERIAL = "covray:default"
BAD_INPUT = "shader inputs of another type than the spec's, or not finite (the spec's fallback used)"
_MAX_DEPTH = 32


def default_material(
    name: str = DEFAULT_MATERIAL, color: tuple[float, float, float] = (0.18, 0.18, 0.18)
) -> dict[str, Any]:
    """UsdPreviewSurface's defaults (diffuseColor 0.18, roughness 0.5, ior 1.5)."""
    return {
        "name": name,
        "bsdf": {"type": "principled", "base_color": list(color), "roughness": 0.5, "ior": 1.5},
    }


def _luminance(c: list[float]) -> float:
    return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]


@dataclass
class TexRef:
    """A texture lookup feeding a material input."""

    name: str  # covray texture name
    output: str  # rgb, r, g, b, a
    scale: list[float]
    bias: list[float]
    fallback: list[float]
    channels: int


@dataclass
class Materials:
    """Translates and caches materials; collects the textures they use."""

    stage: Any
    time: Any
    summary: Summary
    purpose: str = "full"
    materials: dict[str, dict[str, Any]] = field(default_factory=dict)
    textures: dict[tuple[Any, ...], dict[str, Any]] = field(default_factory=dict)
    uv_names: dict[str, str] = field(default_factory=dict)
    _info: dict[str, Any] = field(default_factory=dict)

    # ---- bindings ------------------------------------------------------------------------------

    def bound(self, prim: Any) -> Any | None:
        """The material bound to `prim` (binding strength, inheritance and purpose resolved)."""
        api = UsdShade.MaterialBindingAPI(prim)
        for purpose in (self.purpose, UsdShade.Tokens.allPurpose):
            mat, _rel = api.ComputeBoundMaterial(purpose)
            if mat:
                return mat
        return None

    def name_for(self, prim: Any, material: Any | None, two_sided_emission: bool, display: Any) -> str:
        """The covray material name for `material` on `prim`, translating it on first use."""
        if material is None:
            if display is not None:
                c = tuple(round(float(x), 4) for x in display)
                name = f"covray:displayColor({c[0]:g},{c[1]:g},{c[2]:g})"
                if name not in self.materials:
                    self.materials[name] = default_material(name, c)  # type: ignore[arg-type]
                return name
            if DEFAULT_MATERIAL not in self.materials:
                self.materials[DEFAULT_MATERIAL] = default_material()
            return DEFAULT_MATERIAL
        name = str(material.GetPath())
        if name not in self.materials:
            self.materials[name] = self._translate(material, name, False)
        if two_sided_emission and "emission" in self.materials[name]:
            variant = name + "#double_sided"
            if variant not in self.materials:
                self.materials[variant] = {
                    **self.materials[name],
                    "name": variant,
                    "emission_two_sided": True,
                }
            return variant
        return name

    def uv_name(self, material: Any | None) -> str:
        """The primvar the material's textures read (UsdPrimvarReader_float2 varname), or st."""
        if material is None:
            return "st"
        key = str(material.GetPath())
        if key not in self.uv_names:
            self.uv_names[key] = self._find_varname(material) or "st"
        return self.uv_names[key]

    # ---- network walking -----------------------------------------------------------------------

    def _source(
        self, inp: Any, depth: int = 0, consumer: tuple[str, str] | None = None
    ) -> tuple[str, Any, str] | None:
        """Follows `inp`'s connection: ("value", v, "") or ("shader", shader, output) or None.
        A value is checked against the spec's type of the input it feeds (`consumer`: the
        node's id and the input's name); one that does not fit is recorded and gives None."""
        if depth > _MAX_DEPTH:
            return None
        if consumer is None:
            consumer = (str(UsdShade.Shader(inp.GetPrim()).GetShaderId() or ""), inp.GetBaseName())
        sources, _invalid = inp.GetConnectedSources()
        if not sources:
            if inp.GetAttr().HasValue():
                v = inp.Get(self.time)
                if v is not None:
                    v, why = checked(*consumer, v)
                    if why is not None:
                        self.summary.missing(BAD_INPUT, inp.GetAttr().GetPath(), why)
                        return None
                    return ("value", v, "")
            return None
        src = sources[0]
        prim = src.source.GetPrim()
        if prim.IsA(UsdShade.Shader):
            return ("shader", UsdShade.Shader(prim), str(src.sourceName))
        # A NodeGraph or Material interface input: follow it.
        up = src.source.GetInput(src.sourceName)
        if not up:
            up_out = src.source.GetOutput(src.sourceName)
            if up_out:
                srcs, _ = up_out.GetConnectedSources()
                if srcs and srcs[0].source.GetPrim().IsA(UsdShade.Shader):
                    return ("shader", UsdShade.Shader(srcs[0].source.GetPrim()), str(srcs[0].sourceName))
            return None
        return self._source(up, depth + 1, consumer)

    def _find_varname(self, material: Any) -> str | None:
        for prim in _descendants(material.GetPrim()):
            if not prim.IsA(UsdShade.Shader):
                continue
            sh = UsdShade.Shader(prim)
            if str(sh.GetShaderId() or "").startswith("UsdPrimvarReader_float2"):
                inp = sh.GetInput("varname")
                src = self._source(inp) if inp else None
                if src and src[0] == "value" and str(src[1]):
                    return str(src[1])
        return None

    # ---- the surface ---------------------------------------------------------------------------

    def _translate(self, material: Any, name: str, two_sided_emission: bool) -> dict[str, Any]:
        path = material.GetPath()
        shader = material.ComputeSurfaceSource("")[0]
        if not shader:
            self.summary.missing("materials without a surface shader (default material used)", path)
            return default_material(name)
        sid = str(shader.GetShaderId() or "")
        if sid != "UsdPreviewSurface":
            self.summary.missing(
                "unknown surface shaders (default material used)", shader.GetPath(), sid or "no info:id"
            )
            return default_material(name)
        return self._preview_surface(shader, name, two_sided_emission)

    def _input(self, shader: Any, name: str) -> tuple[str, Any, str] | None:
        inp = shader.GetInput(name)
        return self._source(inp) if inp else None

    def _color(self, shader: Any, name: str, default: list[float]) -> Any:
        s = self._input(shader, name)
        if s is None:
            return list(default)
        if s[0] == "value":
            return [float(x) for x in s[1]]
        tex = self._texture(s[1], s[2], shader.GetPath(), name)
        if tex is None:
            return list(default)
        if isinstance(tex, list):
            return tex[:3] if len(tex) >= 3 else [tex[0]] * 3
        if tex.output != "rgb" and tex.channels > 1:
            self.summary.unsupported(
                "a colour input fed by one texture channel (the texture's rgb used)", shader.GetPath(), name
            )
        k = "rgb"
        ch = _CHANNEL.get(tex.output, 0)
        scale = tex.scale[:3] if tex.output == k else [tex.scale[ch]] * 3
        bias = tex.bias[:3] if tex.output == k else [tex.bias[ch]] * 3
        out: dict[str, Any] = {"texture": tex.name, "scale": scale}
        if any(abs(b) > 0.0 for b in bias):
            if name == "emissiveColor":
                self.summary.unsupported(
                    "UsdUVTexture bias on emissiveColor (ignored)", shader.GetPath(), _fmt(bias)
                )
            else:
                out["bias"] = bias
        return out

    def _float(self, shader: Any, name: str, default: float) -> Any:
        s = self._input(shader, name)
        if s is None:
            return default
        if s[0] == "value":
            return float(s[1])
        tex = self._texture(s[1], s[2], shader.GetPath(), name)
        if tex is None:
            return default
        if isinstance(tex, list):
            return float(tex[0])
        ch = _CHANNEL.get(tex.output, 0)
        out: dict[str, Any] = {"texture": tex.name, "channel": ch, "scale": tex.scale[ch]}
        if tex.bias[ch] != 0.0:
            out["bias"] = tex.bias[ch]
        return out

    def _is_set(self, shader: Any, name: str) -> tuple[str, Any, str] | None:
        return self._input(shader, name)

    def _preview_surface(self, sh: Any, name: str, two_sided_emission: bool) -> dict[str, Any]:
        path = sh.GetPath()
        base = self._color(sh, "diffuseColor", [0.18, 0.18, 0.18])
        roughness = self._float(sh, "roughness", 0.5)
        ior_src = self._input(sh, "ior")
        ior = 1.5
        if ior_src is not None:
            if ior_src[0] == "value" and float(ior_src[1]) > 0.0:
                ior = float(ior_src[1])
            elif ior_src[0] == "value":
                self.summary.missing(
                    "an ior that is not above 0 (the spec's fallback 1.5 used)",
                    f"{path}.inputs:ior",
                    f"ior = {ior_src[1]}",
                )
            else:
                self.summary.unsupported("textured ior (the default 1.5 used)", path)
        spec_src = self._input(sh, "useSpecularWorkflow")
        spec_workflow = spec_src is not None and spec_src[0] == "value" and int(spec_src[1]) == 1
        clearcoat = self._input(sh, "clearcoat")
        has_clearcoat = clearcoat is not None and (clearcoat[0] != "value" or float(clearcoat[1]) > 0)
        # covray's principled model has no coat: a constant clearcoat c is folded into the one
        # specular layer, whose F0 gains c times the coat's 0.04 (UsdPreviewSurface's coat
        # has ior 1.5); the coat's own roughness is not represented.
        coat_f0 = 0.0
        if has_clearcoat and clearcoat is not None and clearcoat[0] == "value":
            coat_f0 = 0.04 * min(max(float(clearcoat[1]), 0.0), 1.0)
            self.summary.unsupported(
                "clearcoat (folded into the specular layer: F0 + 0.04 clearcoat; "
                "clearcoatRoughness not used)",
                path,
            )
        elif has_clearcoat:
            self.summary.unsupported("textured clearcoat (ignored)", path)
        bsdf: dict[str, Any]
        if spec_workflow:
            sc = self._color(sh, "specularColor", [0.0, 0.0, 0.0])
            if isinstance(sc, dict):
                self.summary.unsupported("textured specularColor (its mean used: 0.04)", path)
                f0 = 0.04
            else:
                f0 = _luminance(sc)
                if max(sc) - min(sc) > 1e-3:
                    self.summary.unsupported("coloured specularColor (its luminance used)", path)
            f0 += coat_f0
            if f0 <= 0.0 and not has_clearcoat:
                bsdf = {"type": "diffuse", "reflectance": base}
            else:
                f0_ior = ((ior - 1.0) / (ior + 1.0)) ** 2
                level = 0.5 * f0 / f0_ior if f0_ior > 0 else 0.5
                bsdf = {
                    "type": "principled",
                    "base_color": base,
                    "roughness": roughness,
                    "ior": ior,
                    "specular": level,
                }
        else:
            bsdf = {
                "type": "principled",
                "base_color": base,
                "metallic": self._float(sh, "metallic", 0.0),
                "roughness": roughness,
                "ior": ior,
            }
            if coat_f0 > 0.0:
                f0_ior = ((ior - 1.0) / (ior + 1.0)) ** 2
                bsdf["specular"] = 0.5 * (f0_ior + coat_f0) / f0_ior if f0_ior > 0 else 0.5
        mat: dict[str, Any] = {"name": name, "bsdf": bsdf}
        emission = self._color(sh, "emissiveColor", [0.0, 0.0, 0.0])
        if isinstance(emission, dict) or max(emission) > 0:
            mat["emission"] = emission
            mat["emission_two_sided"] = two_sided_emission
        self._extra_inputs(sh, mat)
        return mat

    def _extra_inputs(self, sh: Any, mat: dict[str, Any]) -> None:
        """Inputs beyond the BSDF: opacity (and its cutout threshold), the normal map and
        displacement."""
        path = sh.GetPath()
        op = self._input(sh, "opacity")
        if op is not None and (op[0] != "value" or float(op[1]) < 1.0):
            opacity = self._float(sh, "opacity", 1.0)
            if isinstance(opacity, dict) or float(opacity) < 1.0:
                mat["opacity"] = opacity if isinstance(opacity, dict) else min(max(float(opacity), 0.0), 1.0)
                th = self._input(sh, "opacityThreshold")
                if th is not None and th[0] == "value" and float(th[1]) > 0.0:
                    mat["opacity_threshold"] = min(float(th[1]), 1.0)
                elif th is not None and th[0] != "value":
                    self.summary.unsupported("textured opacityThreshold (0 used)", path)
        nm = self._input(sh, "normal")
        if nm is not None and nm[0] == "shader":
            normal_map = self._normal_map(nm[1], nm[2], path)
            if normal_map is not None:
                mat["normal_map"] = normal_map
        elif nm is not None and nm[0] == "value":
            n = [float(x) for x in nm[1]]
            if max(abs(n[0]), abs(n[1])) > 1e-6 or n[2] <= 0.0:
                self.summary.unsupported("a constant normal input other than (0, 0, 1) (ignored)", path)
        disp = self._input(sh, "displacement")
        if disp is not None and disp[0] == "shader":
            displacement = self._displacement_map(disp[1], disp[2], path)
            if displacement is not None:
                mat["displacement"] = displacement
        elif disp is not None and float(disp[1]) != 0.0:
            # A constant offset along the normal: a one-texel height map says exactly that.
            mat["displacement"] = self._constant_height(path, float(disp[1]))

    def _normal_map(self, shader: Any, output: str, owner: Any) -> dict[str, Any] | None:
        """UsdPreviewSurface ``normal`` fed by a UsdUVTexture, as a SceneDesc ``normal_map``.

        The texture gives n = scale · texel + bias per channel, a tangent-space normal (x along
        +u, y along +v, USD's OpenGL convention). covray reads n = 2 · texel - 1 and scales the
        slopes n_x/n_z, n_y/n_z by ``strength`` (``flip_y`` negates n_y), so scale (2k, ±2k, 2c)
        with bias (-k, ∓k, -c) and c > 0 is exactly strength k/c (flip_y for the lower sign).
        Any other scale/bias is baked into an in-memory copy of the map (exact, read with
        OpenImageIO); without OpenImageIO it is reported and the map is read as scale 2 bias -1.
        """
        tex = self._texture(shader, output, owner, "normal", raw=True)
        if tex is None or isinstance(tex, list):
            return None  # unknown node or missing file: already in the summary, surface flat
        if tex.output != "rgb" or tex.channels < 3:
            self.summary.unsupported(
                "normal maps from fewer than three texture channels (ignored)",
                owner,
                f"{shader.GetPath()}.outputs:{tex.output}",
            )
            return None
        s, b = tex.scale[:3], tex.bias[:3]
        affine = all(abs(b[i] + 0.5 * s[i]) <= 1e-6 * max(1.0, abs(s[i])) for i in range(3))
        if affine and s[2] > 0.0 and s[0] >= 0.0 and abs(abs(s[1]) - s[0]) <= 1e-6 * max(1.0, s[0]):
            out: dict[str, Any] = {"texture": tex.name, "strength": s[0] / s[2]}
            if s[1] < 0.0 and s[0] > 0.0:
                out["flip_y"] = True
            return out
        if s[2] * 1.0 + b[2] <= 0.0 and s[2] * 0.0 + b[2] <= 0.0:
            self.summary.unsupported(
                "normal maps whose z is never positive (ignored)", owner, f"scale {s}, bias {b}"
            )
            return None
        texture = next(t for t in self.textures.values() if t["name"] == tex.name)
        file = texture["source"].get("path")
        data = _read_with_oiio(file) if file else _inline_array(texture["source"])
        if data is None or data.shape[2] < 3:
            self.summary.unsupported(
                "normal-map scale/bias other than (2k, 2k, 2c) / (-k, -k, -c) without OpenImageIO "
                "(read as scale 2, bias -1)",
                owner,
                f"scale {s}, bias {b}",
            )
            return {"texture": tex.name}
        # covray decodes n = 2 t' - 1; choose t' = (scale t + bias + 1) / 2 so n is the stage's.
        baked = (data[:, :, :3] * np.asarray(s, np.float32) + np.asarray(b, np.float32) + 1.0) * 0.5
        name = f"{tex.name}#normal(scale={_fmt(s)},bias={_fmt(b)})"
        key = ("baked-normal", name)
        if key not in self.textures:
            self.textures[key] = {
                **texture,
                "name": name,
                "source": _inline_source(np.ascontiguousarray(baked, dtype=np.float32)),
                "color_space": "linear",
            }
        return {"texture": name}

    def _displacement_map(self, shader: Any, output: str, owner: Any) -> dict[str, Any] | None:
        """UsdPreviewSurface ``displacement`` fed by a UsdUVTexture, as SceneDesc ``displacement``.

        USD displaces along the normal by d = scale[c] · texel[c] + bias[c] stage units (object
        space; the instance transform, metersPerUnit included, applies afterwards). covray moves
        by (h - midlevel) · scale with h the map's first channel: so scale = scale[c] and
        midlevel = -bias[c] / scale[c]. A channel other than the first, or a scale of 0 with a
        bias (a constant offset), is baked into a one-channel in-memory map.
        """
        tex = self._texture(shader, output, owner, "displacement", raw=True)
        if tex is None:
            return None
        if isinstance(tex, list):  # the file is missing: the fallback is a constant height
            if abs(tex[0]) <= 0.0:
                return None
            return self._constant_height(owner, float(tex[0]))
        ch = _CHANNEL.get(tex.output, 0)
        if tex.output == "rgb":
            self.summary.unsupported(
                "displacement fed by a texture's rgb output (its r channel used)",
                owner,
                str(shader.GetPath()),
            )
        s, b = tex.scale[ch], tex.bias[ch]
        if ch == 0 or tex.channels == 1:
            if s == 0.0:
                return self._constant_height(owner, b) if b != 0.0 else None
            return {"texture": tex.name, "midlevel": -b / s, "scale": s}
        texture = next(t for t in self.textures.values() if t["name"] == tex.name)
        file = texture["source"].get("path")
        data = _read_with_oiio(file) if file else _inline_array(texture["source"])
        if data is None or data.shape[2] <= ch:
            self.summary.unsupported(
                "displacement from a channel other than r without OpenImageIO (r used)",
                owner,
                f"{shader.GetPath()}.outputs:{tex.output}",
            )
            return {"texture": tex.name, "midlevel": -b / s, "scale": s} if s != 0.0 else None
        name = f"{tex.name}#{tex.output}"
        key = ("channel", name)
        if key not in self.textures:
            self.textures[key] = {
                **texture,
                "name": name,
                "source": _inline_source(np.ascontiguousarray(data[:, :, ch : ch + 1])),
                "color_space": "linear",
            }
        if s == 0.0:
            return self._constant_height(owner, b) if b != 0.0 else None
        return {"texture": name, "midlevel": -b / s, "scale": s}

    def _constant_height(self, owner: Any, height: float) -> dict[str, Any]:
        name = f"{owner}#displacement"
        key = ("constant-displacement", name)
        if key not in self.textures:
            self.textures[key] = _inline_texture(name, np.full((1, 1, 1), height, dtype=np.float32))
        return {"texture": name, "midlevel": 0.0, "scale": 1.0}

    # ---- textures ------------------------------------------------------------------------------

    def _texture(
        self, shader: Any, output: str, owner: Any, input_name: str, raw: bool = False
    ) -> TexRef | list[float] | None:
        """A UsdUVTexture feeding an input, as a texture reference; its fallback (a list) when the
        file cannot be used; None when the node is not a texture covray understands."""
        sid = str(shader.GetShaderId() or "")
        if sid != "UsdUVTexture":
            self.summary.missing(
                "unknown shader nodes feeding a material input (input's default used)",
                shader.GetPath(),
                f"{sid or 'no info:id'} -> {input_name}",
            )
            return None

        def val(name: str, default: Any) -> Any:
            s = self._input(shader, name)
            return s[1] if s is not None and s[0] == "value" else default

        scale = [float(x) for x in val("scale", (1.0, 1.0, 1.0, 1.0))]
        bias = [float(x) for x in val("bias", (0.0, 0.0, 0.0, 0.0))]
        fallback = [float(x) for x in val("fallback", (0.0, 0.0, 0.0, 1.0))]
        files = self._resolve_file(shader, single=raw)
        if files is None:
            return [fallback[_CHANNEL[output]]] * 3 if output in _CHANNEL else fallback[:3]
        cs_token = str(val("sourceColorSpace", "auto"))
        file, info, tiles = files
        tokens = [str(val("wrapS", "useMetadata")), str(val("wrapT", "useMetadata"))]
        wrap = [_wrap_mode(t, info, axis) for axis, t in enumerate(tokens)]
        uv_scale, uv_rot, uv_offset = self._uv_transform(shader)
        if raw:
            # Normal and height maps take one wrap mode, no rotation and no black border.
            if uv_rot != 0.0:
                self.summary.unsupported(
                    "rotated UsdTransform2d on normal or displacement maps (rotation ignored)",
                    shader.GetPath(),
                )
                uv_rot = 0.0
            if wrap[0] != wrap[1]:
                self.summary.unsupported(
                    "different wrapS and wrapT on normal or displacement maps (wrapS used for both)",
                    shader.GetPath(),
                )
            if wrap[0] == "black":
                self.summary.unsupported(
                    "wrap mode black on normal or displacement maps (clamp used)", shader.GetPath()
                )
                wrap[0] = "clamp"
            wrap[1] = wrap[0]
        color_space = _color_space(cs_token, info, raw)
        key = (file, color_space, tuple(wrap), tuple(uv_scale), uv_rot, tuple(uv_offset), tuple(fallback))
        tex = self.textures.get(key)
        if tex is None:
            tex = {"name": f"{shader.GetPath()}"}
            if tiles is not None:
                tex.update(
                    {
                        "type": "udim",
                        "tiles": [
                            {"tile": n, "source": self._source_for(f, self._file_info(f), shader.GetPath())}
                            for n, f in sorted(tiles.items())
                        ],
                        "color_space": color_space,
                        "filter": "ewa",
                        "missing": (fallback + [1.0] * 4)[:4],
                    }
                )
            else:
                tex.update(
                    {
                        "type": "image",
                        "source": self._source_for(file, info, shader.GetPath()),
                        "color_space": color_space,
                        # EWA over a mip pyramid: lookups read the integrator's footprint (ray
                        # differentials for pt, covariance for cpt); point lookups stay bilinear.
                        "filter": "ewa",
                        "wrap": wrap[0],
                    }
                )
                if wrap[1] != wrap[0]:
                    tex["wrap_v"] = wrap[1]
            tex["uv_scale"] = uv_scale
            tex["uv_offset"] = uv_offset
            if uv_rot != 0.0:
                tex["uv_rotation_deg"] = uv_rot
            if any(t["name"] == tex["name"] for t in self.textures.values()):
                tex["name"] = f"{shader.GetPath()}#{len(self.textures)}"
            self.textures[key] = tex
        if output not in ("rgb", *_CHANNEL):
            self.summary.unsupported("unknown UsdUVTexture outputs (rgb used)", shader.GetPath(), output)
            output = "rgb"
        return TexRef(tex["name"], output, scale, bias, fallback, info.get("channels", 3))

    def _uv_transform(self, tex: Any) -> tuple[list[float], float, list[float]]:
        """The UsdTransform2d feeding `tex`'s st: scale, rotation (degrees, counter-clockwise
        about the origin) and translation, applied in that order (UsdPreviewSurface spec)."""
        s = self._input(tex, "st")
        scale, offset = [1.0, 1.0], [0.0, 0.0]
        if s is None or s[0] != "shader":
            return scale, 0.0, offset
        node, sid = s[1], str(s[1].GetShaderId() or "")
        if sid == "UsdTransform2d":

            def val(name: str, default: Any) -> Any:
                v = self._input(node, name)
                return v[1] if v is not None and v[0] == "value" else default

            sc = [float(x) for x in val("scale", (1.0, 1.0))]
            rot = float(val("rotation", 0.0))
            tr = [float(x) for x in val("translation", (0.0, 0.0))]
            return sc, rot, tr
        if not sid.startswith("UsdPrimvarReader"):
            self.summary.unsupported("st driven by an unknown node (mesh uvs used)", node.GetPath(), sid)
        return scale, 0.0, offset

    def _resolve_file(
        self, shader: Any, single: bool = False
    ) -> tuple[str, dict[str, Any], dict[int, str] | None] | None:
        """The texture's file and what OIIO says about it, and for a UDIM set every tile on disk
        (tile number -> file; the first tile's file and info stand for the set). With `single`
        (normal and height maps) a set is read as its tile 1001."""
        inp = shader.GetInput("file")
        src = self._source(inp) if inp else None
        if src is None or src[0] != "value":
            self.summary.missing("UsdUVTexture without a file (fallback used)", shader.GetPath())
            return None
        asset: Sdf.AssetPath = src[1]
        raw = str(asset.path)
        resolved = str(asset.resolvedPath or "")
        tiles: dict[int, str] | None = None
        if "<UDIM>" in raw:
            tiles = _udim_tiles(inp.GetAttr(), raw)
            if not tiles:
                self.summary.missing("missing textures (fallback used)", shader.GetPath(), raw)
                return None
            gaps = _udim_gaps(tiles)
            if single and len(tiles) > 1:
                self.summary.unsupported(
                    "UDIM sets as normal or displacement maps (tile 1001 used)",
                    shader.GetPath(),
                    f"{len(tiles)} tiles",
                )
            elif gaps:
                self.summary.unsupported(
                    "UDIM sets with missing tiles (the fallback shows there)",
                    shader.GetPath(),
                    ", ".join(str(t) for t in gaps),
                )
            for t, f in list(tiles.items()):
                tinfo = self._file_info(f)
                if tinfo.get("error"):
                    self.summary.missing(
                        "unreadable textures (fallback used)", shader.GetPath(), f"{f}: {tinfo['error']}"
                    )
                    del tiles[t]
            if not tiles:
                return None
            resolved = tiles.get(1001) or tiles[min(tiles)]
            if single:
                tiles = None
        if not resolved or not os.path.isfile(resolved):
            self.summary.missing("missing textures (fallback used)", shader.GetPath(), raw or "empty path")
            return None
        info = self._file_info(resolved)
        if info.get("error"):
            self.summary.missing(
                "unreadable textures (fallback used)", shader.GetPath(), f"{raw}: {info['error']}"
            )
            return None
        return resolved, info, tiles

    def _file_info(self, path: str) -> dict[str, Any]:
        info = self._info.get(path)
        if info is None:
            info = self._info[path] = _image_info(path)
        return info

    def _source_for(self, file: str, info: dict[str, Any], owner: Any) -> Any:
        if Path(file).suffix.lower() in CORE_FORMATS:
            return {"path": file}
        data = _read_with_oiio(file)
        if data is None:
            self.summary.missing(
                "textures in formats only OpenImageIO reads, without OpenImageIO", owner, file
            )
            return {"inline": {"width": 1, "height": 1, "channels": 1, "data": [0.0]}}
        h, w, c = data.shape
        return {"inline": {"width": w, "height": h, "channels": c, "data": data}}


_CHANNEL = {"r": 0, "g": 1, "b": 2, "a": 3}
_WRAP = {"repeat": "repeat", "mirror": "mirror", "clamp": "clamp", "black": "black"}
# OpenImageIO's "wrapmodes" metadata ("periodic,clamp", ...) as UsdUVTexture tokens.
_OIIO_WRAP = {"periodic": "repeat", "mirror": "mirror", "clamp": "clamp", "black": "black"}


def _wrap_mode(token: str, info: dict[str, Any], axis: int) -> str:
    """A wrapS/wrapT token as covray's wrap mode. ``useMetadata`` reads the file's wrap-mode
    metadata (OpenImageIO's ``wrapmodes``) and, when the file has none, repeats (as Blender's
    importer and exporter assume) rather than the spec's black."""
    if token == "useMetadata":
        modes = str(info.get("wrapmodes") or "").split(",")
        return _OIIO_WRAP.get(modes[min(axis, len(modes) - 1)].strip(), "repeat")
    return _WRAP.get(token, "repeat")


def _udim_gaps(tiles: dict[int, str]) -> list[int]:
    """Tile numbers inside the rectangle of rows and columns the set spans that have no file."""
    cells = [((t - 1001) % 10, (t - 1001) // 10) for t in tiles]
    cols = range(min(c for c, _ in cells), max(c for c, _ in cells) + 1)
    rows = range(min(r for _, r in cells), max(r for _, r in cells) + 1)
    return [1001 + c + 10 * r for r in rows for c in cols if 1001 + c + 10 * r not in tiles]


def _color_space(token: str, info: dict[str, Any], raw: bool) -> str:
    """UsdUVTexture sourceColorSpace as covray's: sRGB, raw, or auto (sRGB for 8-bit colour)."""
    if raw or token == "raw":
        return "raw" if not info.get("float") else "linear"
    if token == "sRGB":
        return "srgb"
    if info.get("float"):
        return "linear"
    return "srgb" if info.get("channels", 3) >= 3 else "raw"


def _fmt(v: list[float]) -> str:
    return ",".join(f"{x:g}" for x in v)


def _inline_source(a: np.ndarray) -> dict[str, Any]:
    h, w, c = a.shape
    return {"inline": {"width": w, "height": h, "channels": c, "data": a}}


def _inline_array(source: dict[str, Any]) -> np.ndarray | None:
    inl = source.get("inline")
    if inl is None:
        return None
    a = np.asarray(inl["data"], dtype=np.float32)
    return a.reshape(int(inl["height"]), int(inl["width"]), int(inl["channels"]))


def _inline_texture(name: str, a: np.ndarray) -> dict[str, Any]:
    return {
        "type": "image",
        "name": name,
        "source": _inline_source(a),
        "color_space": "linear",
        "filter": "ewa",
    }


def _descendants(prim: Any) -> list[Any]:
    out, stack = [], [prim]
    while stack:
        p = stack.pop()
        out.append(p)
        stack.extend(reversed(list(p.GetChildren())))
    return out


def _udim_tiles(attr: Any, raw: str) -> dict[int, str]:
    """UDIM tile number -> file for a `<UDIM>` path, relative to the layer that authored it."""
    stack = attr.GetPropertyStack()
    base = ""
    if stack:
        base = Sdf.ComputeAssetPathRelativeToLayer(stack[0].layer, raw)
    folder = Path(base or raw).parent
    pattern = re.compile(re.escape(Path(raw).name).replace(re.escape("<UDIM>"), r"(1\d\d\d)") + "$")
    tiles: dict[int, str] = {}
    if folder.is_dir():
        for f in folder.iterdir():
            m = pattern.match(f.name)
            if m:
                tiles[int(m.group(1))] = str(f)
    return tiles


def _image_info(path: str) -> dict[str, Any]:
    """Channels and whether the file holds floats, from OpenImageIO when present."""
    ext = Path(path).suffix.lower()
    try:
        import OpenImageIO as oiio
    except ImportError:
        return {"channels": 3, "float": ext in FLOAT_FORMATS}
    inp = oiio.ImageInput.open(path)
    if inp is None:
        return {"error": oiio.geterror() or "cannot open"}
    spec = inp.spec()
    inp.close()
    base = str(spec.format).lower()
    out = {"channels": int(spec.nchannels), "float": base in ("float", "half", "double"), "format": base}
    wrap = spec.get_string_attribute("wrapmodes", "")
    if wrap:
        out["wrapmodes"] = wrap
    return out


def _read_with_oiio(path: str) -> np.ndarray | None:
    try:
        import OpenImageIO as oiio
    except ImportError:
        return None
    inp = oiio.ImageInput.open(path)
    if inp is None:
        return None
    px = inp.read_image(format="float")
    inp.close()
    if px is None:
        return None
    a = np.asarray(px, dtype=np.float32)
    if a.ndim == 2:
        a = a[:, :, None]
    if a.shape[2] == 2:
        a = np.concatenate([a, a[:, :, :1]], axis=2)
    elif a.shape[2] > 4:
        a = a[:, :, :4]
    return np.ascontiguousarray(a)


def blackbody_rgb(kelvin: float) -> list[float]:
    """UsdLux colorTemperature as linear Rec.709 RGB, normalised so 6500 K is white (the spec)."""
    from pxr import UsdLux

    c = UsdLux.BlackbodyTemperatureAsRgb(float(kelvin))
    w = UsdLux.BlackbodyTemperatureAsRgb(6500.0)
    return [float(c[i]) / float(w[i]) if float(w[i]) > 0 else 1.0 for i in range(3)]


def finite(x: float) -> bool:
    return math.isfinite(x)
