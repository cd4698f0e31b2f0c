"""Image Texture, Checker Texture, Mapping and UV Map nodes to SceneDesc textures.

Images are read through Blender (``Image.pixels``), so packed, generated and every file format
Blender reads work alike; texels are sent inline, top row first. 8-bit colour images stay
sRGB-encoded (the core decodes them before filtering); float images are linear in the working
space and are converted to Rec.709; non-colour images are raw.
"""

import math
import os
from typing import Any

import numpy as np

from .context import ExportContext
from .nodes import upstream, value
from .report import ExportError

WRAP = {"REPEAT": "repeat", "EXTEND": "clamp", "MIRROR": "mirror", "CLIP": "clamp"}
SRGB_NAMES = {"sRGB", "sRGB IEC61966-2.1"}
LINEAR_NAMES = {"Linear Rec.709", "Linear", "Linear CIE-XYZ E", "Scene Linear"}


def image_source(img: Any, ctx: ExportContext, where: str) -> tuple[dict[str, Any], str]:
    """The inline source of ``img`` and its colour space (``srgb``, ``linear`` or ``raw``)."""
    cs_name = img.colorspace_settings.name
    key = (img.as_pointer(), cs_name)
    cached = ctx.image_sources.get(key)
    if cached is not None:
        return cached
    label = f"image '{img.name}'"
    if img.source in {"SEQUENCE", "MOVIE"}:
        ctx.report.warn(label, "image sequences and movies render their first frame")
    result = _read(img, ctx, where, label)
    ctx.image_sources[key] = result
    return result


def _read(img: Any, ctx: ExportContext, where: str, label: str) -> tuple[dict[str, Any], str]:
    """``img``'s texels as an inline source, and its colour space."""
    w, h = img.size
    if w * h == 0 or (not img.has_data and not _load(img)):
        path = img.filepath_from_user() if img.filepath else "no file"
        raise ExportError(f"{where}: {label} cannot be read ({path})")
    ch = img.channels
    px = np.empty(w * h * ch, dtype=np.float32)
    img.pixels.foreach_get(px)
    texels = np.ascontiguousarray(px.reshape(h, w, ch)[::-1])  # Blender stores the bottom row first
    if ch == 2:  # grey + alpha
        texels = np.ascontiguousarray(texels[..., :1])
    space = color_space(img, ctx, label)
    if img.is_float and not img.colorspace_settings.is_data:
        ctx.color.image(texels)
    source = {"inline": {"width": w, "height": h, "channels": texels.shape[2], "data": texels}}
    return source, space


def color_space(img: Any, ctx: ExportContext, label: str) -> str:
    """How covray decodes ``img``: ``raw`` (data), ``linear`` (float images, converted from the
    working space, and linear colour spaces) or ``srgb``."""
    cs_name = img.colorspace_settings.name
    if img.colorspace_settings.is_data:
        return "raw"
    if img.is_float or cs_name in LINEAR_NAMES:
        return "linear"
    if cs_name not in SRGB_NAMES:
        ctx.report.warn(label, f"colour space '{cs_name}' is read as sRGB")
    return "srgb"


def udim_tiles(img: Any, ctx: ExportContext, where: str) -> list[dict[str, Any]] | None:
    """Every tile of a tiled (UDIM) image as ``{"tile": n, "source": ...}``, each read from its
    file (Blender's pixels show the first tile only); None, reported, when the tiles are not on
    disk (packed or generated tiles render their first tile)."""
    import bpy

    label = f"image '{img.name}'"
    path = bpy.path.abspath(img.filepath) if img.filepath else ""
    if "<UDIM>" not in path or img.packed_file is not None:
        ctx.report.warn(label, "UDIM tiles not on disk (packed or generated) render the first tile only")
        return None
    tiles = []
    for tile in img.tiles:
        file = path.replace("<UDIM>", str(tile.number))
        if not os.path.isfile(file):
            ctx.report.warn(label, f"UDIM tile {tile.number} is missing ({file}): black there")
            continue
        part = bpy.data.images.load(file, check_existing=False)
        try:
            part.colorspace_settings.name = img.colorspace_settings.name
            source, _ = _read(part, ctx, where, f"{label} tile {tile.number}")
        finally:
            bpy.data.images.remove(part)
        tiles.append({"tile": int(tile.number), "source": source})
    return tiles or None


def srgb_to_linear(a: np.ndarray) -> np.ndarray:
    """The sRGB EOTF on colour channels (alpha, a 4th channel, is left alone)."""
    out = a.copy()
    c = out[..., :3]
    out[..., :3] = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return out


def _load(img: Any) -> bool:
    """Forces Blender to load the image's pixels; True if it has data afterwards."""
    try:
        _ = img.pixels[0]  # reading a texel loads the buffer
    except (IndexError, RuntimeError):
        return False
    return bool(img.has_data) and img.size[0] * img.size[1] > 0


def uv_transform(node: Any, ctx: ExportContext, where: str) -> tuple[list[float], list[float]]:
    """uv scale and offset of the Mapping nodes between a texture node and the UV map."""
    chain = []
    src, out = upstream(node.inputs["Vector"])
    while src is not None:
        if src.bl_idname == "ShaderNodeMapping":
            chain.append(src)
            src, out = upstream(src.inputs["Vector"])
            continue
        if src.bl_idname == "ShaderNodeUVMap":
            ctx.report.warn(where, "UV Map nodes use the active render UV map")
        elif src.bl_idname == "ShaderNodeTexCoord" and out.identifier == "UV":
            pass
        elif src.bl_idname == "ShaderNodeTexCoord":
            ctx.report.warn(where, f"texture coordinates '{out.name}' are not supported (UV used)")
        else:
            ctx.report.unsupported_node(where, src.name, src.bl_idname, "UV used as the texture vector")
        break
    scale, offset = np.ones(2), np.zeros(2)
    for m in reversed(chain):  # the mapping nearest the UV map applies first
        s = np.array(value(m.inputs["Scale"])[:2], dtype=np.float64)
        loc_sock = m.inputs.get("Location")
        loc = np.array(value(loc_sock)[:2], dtype=np.float64) if loc_sock is not None else np.zeros(2)
        rot = value(m.inputs["Rotation"]) if m.inputs.get("Rotation") is not None else (0.0, 0.0, 0.0)
        if any(abs(r) > 1e-6 for r in rot):
            ctx.report.warn(f"{where}: node '{m.name}'", "Mapping rotation is not supported (ignored)")
        if m.vector_type == "TEXTURE":
            s, loc = 1.0 / np.where(s == 0, 1e-12, s), -loc / np.where(s == 0, 1e-12, s)
        elif m.vector_type in {"VECTOR", "NORMAL"}:
            loc = np.zeros(2)
        scale, offset = s * scale, s * offset + loc
    return [float(x) for x in scale], [float(x) for x in offset]


def image_texture(node: Any, ctx: ExportContext, where: str, placement: bool = True) -> str | None:
    """The texture name for an Image Texture node, or None (reported) when it has no image.
    With ``placement`` the Mapping nodes on its Vector become the texture's uv scale and offset;
    without, the texture is unplaced (a pattern graph carries the Vector's chain itself)."""
    img = node.image
    if img is None:
        ctx.report.warn(f"{where}: node '{node.name}'", "Image Texture without an image (magenta used)")
        return None
    if node.projection != "FLAT":
        ctx.report.warn(f"{where}: node '{node.name}'", f"{node.projection} projection is rendered as FLAT")
    if node.extension == "CLIP":
        ctx.report.warn(f"{where}: node '{node.name}'", "CLIP extension is rendered as EXTEND")
    scale, offset = uv_transform(node, ctx, where) if placement else ([1.0, 1.0], [0.0, 0.0])
    if node.interpolation == "Closest":
        filt = "nearest"
    else:
        filt = "ewa" if ctx.options.filter_textures else "bilinear"
    tiled = img.source == "TILED"
    # A tiled image's texels come from its tile files: Blender's pixels (its first tile) are
    # read only if the tiles are not on disk.
    space = color_space(img, ctx, f"image '{img.name}'") if tiled else image_source(img, ctx, where)[1]
    key = ("image", img.as_pointer(), space, filt, node.extension, tuple(scale), tuple(offset))
    name = ctx.texture_names.get(key)
    if name is None:
        tiles = udim_tiles(img, ctx, where) if tiled else None
        name = ctx.unique_name(f"tex:{img.name}")
        ctx.texture_names[key] = name
        common = {"name": name, "color_space": space, "filter": filt, "uv_scale": scale, "uv_offset": offset}
        if tiles is not None:
            ctx.textures.append({"type": "udim", "tiles": tiles, "missing": [0.0, 0.0, 0.0, 1.0], **common})
        else:
            source = image_source(img, ctx, where)[0]
            ctx.textures.append(
                {"type": "image", "source": source, "wrap": WRAP.get(node.extension, "repeat"), **common}
            )
    return name


def checker_texture(node: Any, ctx: ExportContext, where: str) -> str:
    """A Checker Texture node (on UV coordinates) as a checker texture."""
    vec, _ = upstream(node.inputs["Vector"])
    if vec is None:
        ctx.report.warn(f"{where}: node '{node.name}'", "Checker on Generated coordinates uses UV instead")
    scale, offset = uv_transform(node, ctx, where)
    checks = float(node.inputs["Scale"].default_value)
    if upstream(node.inputs["Scale"])[0] is not None:
        ctx.report.warn(f"{where}: node '{node.name}'", "a linked checker Scale is not supported")
    if any(abs(o) > 1e-9 for o in offset):
        ctx.report.warn(f"{where}: node '{node.name}'", "Mapping location on a checker is ignored")
    c0 = ctx.color.rgb(value(node.inputs["Color1"]))
    c1 = ctx.color.rgb(value(node.inputs["Color2"]))
    checks_uv = [checks * scale[0], checks * scale[1]]
    key = ("checker", tuple(c0), tuple(c1), tuple(checks_uv))
    name = ctx.texture_names.get(key)
    if name is None:
        name = ctx.unique_name(f"checker:{node.name}")
        ctx.texture_names[key] = name
        ctx.textures.append(
            {"type": "checker", "name": name, "color0": c0, "color1": c1, "checks": checks_uv}
        )
    return name


def normal_map_texture(node: Any, ctx: ExportContext, where: str) -> dict[str, Any] | None:
    """The SceneDesc ``normal_map`` for a Normal Map node (None, reported, for anything else)."""
    if node.bl_idname != "ShaderNodeNormalMap":
        ctx.report.unsupported_node(where, node.name, node.bl_idname, "ignored")
        return None
    label = f"{where}: node '{node.name}'"
    if node.space != "TANGENT":
        ctx.report.warn(label, f"{node.space} normal maps are not supported (ignored)")
        return None
    tex, _ = upstream(node.inputs["Color"])
    if tex is None or tex.bl_idname != "ShaderNodeTexImage":
        if tex is not None:
            ctx.report.unsupported_node(where, tex.name, tex.bl_idname, "normal map ignored")
        return None
    if node.uv_map:
        ctx.report.warn(label, "normal maps use the active render UV map")
    if tex.image is not None and not tex.image.colorspace_settings.is_data:
        ctx.report.warn(
            f"{where}: image '{tex.image.name}'",
            "a normal map image should be Non-Color (its texels are read as data, not decoded)",
        )
    name = image_texture(tex, ctx, where)
    if name is None:
        return None
    strength_socket = node.inputs["Strength"]
    if upstream(strength_socket)[0] is not None:
        ctx.report.warn(label, "a linked Normal Map strength is read as its own value")
    strength = max(float(strength_socket.default_value), 0.0)
    return {"texture": name, "strength": strength}


def environment_texture(node: Any, ctx: ExportContext, where: str) -> tuple[str | None, float]:
    """An Environment Texture node as a linear lat-long texture and its rotation about +Z."""
    img = node.image
    if img is None:
        ctx.report.warn(f"{where}: node '{node.name}'", "Environment Texture without an image (black)")
        return None, 0.0
    if node.projection != "EQUIRECTANGULAR":
        ctx.report.warn(f"{where}: node '{node.name}'", f"{node.projection} is rendered as equirectangular")
    rotation = 0.0
    src, _ = upstream(node.inputs["Vector"])
    if src is not None and src.bl_idname == "ShaderNodeMapping":
        rot = value(src.inputs["Rotation"])
        rotation = math.degrees(rot[2])
        if abs(rot[0]) > 1e-6 or abs(rot[1]) > 1e-6:
            ctx.report.warn(where, "environment rotation about X or Y is not supported")
    elif src is not None:
        ctx.report.unsupported_node(where, src.name, src.bl_idname, "default direction used")
    source, space = image_source(img, ctx, where)
    if space == "srgb":  # the core wants a linear environment: decode here
        inline = dict(source["inline"])
        inline["data"] = srgb_to_linear(inline["data"])
        source, space = {"inline": inline}, "linear"
    key = ("env", img.as_pointer(), space)
    name = ctx.texture_names.get(key)
    if name is None:
        name = ctx.unique_name(f"env:{img.name}")
        ctx.texture_names[key] = name
        ctx.textures.append(
            {"type": "image", "name": name, "source": source, "color_space": space, "filter": "bilinear"}
        )
    return name, rotation
