"""UsdGeomCamera and UsdRender settings as covray's camera and film.

Apertures, offsets and the focal length are in tenths of a stage unit (UsdGeomCamera); the
field of view depends only on their ratio. The aperture is conformed to the image's aspect as
UsdRender's ``aspectRatioConformPolicy`` says (``expandAperture`` by default). A thin lens
(``fStop > 0``) has radius ``focalLength / (2 fStop)``; it and ``focusDistance`` and the clipping
range are converted to metres by the stage frame. An orthographic camera
(``projection = orthographic``) has no focal length: its conformed aperture is the view's
extent itself, in tenths of a stage unit, and becomes ``ortho_size`` in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pxr import Tf, Usd, UsdGeom, UsdRender

from covray.usd._frame import StageFrame, decompose, from_gf, row_major
from covray.usd._inputs import read
from covray.usd._summary import Summary, first_line


@dataclass
class RenderSettings:
    """What a UsdRender RenderSettings prim (and its first product) asked for."""

    path: str | None = None
    camera: str | None = None
    resolution: tuple[int, int] | None = None
    crop_ndc: tuple[float, float, float, float] | None = None
    conform: str = "expandAperture"
    aovs: list[str] = field(default_factory=list)
    output: str | None = None


def find_settings(stage: Any, explicit: str | None, summary: Summary) -> RenderSettings:
    """The RenderSettings to use: `explicit`, else the stage's renderSettingsPrimPath, else the
    only RenderSettings prim; an empty record when there is none."""
    prim = None
    if explicit:
        prim = stage.GetPrimAtPath(explicit)
        if not prim or not prim.IsA(UsdRender.Settings):
            raise ValueError(f"--settings {explicit}: no RenderSettings prim at that path")
    else:
        s = UsdRender.Settings.GetStageRenderSettings(stage)
        if s:
            prim = s.GetPrim()
        else:
            found = [p for p in stage.Traverse() if p.IsA(UsdRender.Settings)]
            if len(found) == 1:
                prim = found[0]
    out = RenderSettings()
    if prim is None:
        return out
    rs = UsdRender.Settings(prim)
    out.path = str(prim.GetPath())

    def apply(base: Any) -> None:
        cams = base.GetCameraRel().GetForwardedTargets()
        if cams:
            out.camera = str(cams[0])
        r = read(base.GetResolutionAttr(), Usd.TimeCode.Default(), ("int", 2), summary)
        if r is not None:
            out.resolution = (r[0], r[1])
        v = read(base.GetDataWindowNDCAttr(), Usd.TimeCode.Default(), ("float", 4), summary)
        if v is not None and tuple(v) != (0.0, 0.0, 1.0, 1.0):
            out.crop_ndc = tuple(v)  # type: ignore[assignment]
        pol = read(base.GetAspectRatioConformPolicyAttr(), Usd.TimeCode.Default(), "token", summary)
        if pol is not None:
            out.conform = pol
        par = read(base.GetPixelAspectRatioAttr(), Usd.TimeCode.Default(), "float", summary)
        if par is not None and abs(par - 1.0) > 1e-6:
            summary.unsupported("pixelAspectRatio other than 1 (square pixels used)", base.GetPath())

    apply(rs)
    products = rs.GetProductsRel().GetForwardedTargets()
    if len(products) > 1:
        summary.unsupported("more than one RenderProduct (the first used)", prim.GetPath())
    if products:
        pp = stage.GetPrimAtPath(products[0])
        if pp and pp.IsA(UsdRender.Product):
            prod = UsdRender.Product(pp)
            apply(prod)
            name = prod.GetProductNameAttr().Get()
            if name:
                out.output = str(name)
            for vp in prod.GetOrderedVarsRel().GetForwardedTargets():
                v = stage.GetPrimAtPath(vp)
                if not v or not v.IsA(UsdRender.Var):
                    summary.missing("RenderVars that do not exist (ignored)", vp)
                    continue
                src = UsdRender.Var(v).GetSourceNameAttr().Get()
                out.aovs.append(str(src or v.GetName()))
    return out


def find_camera(stage: Any, explicit: str | None, settings: RenderSettings) -> Any | None:
    """The camera prim: `explicit`, else the settings', else the first camera on the stage."""
    path = explicit or settings.camera
    if path:
        prim = stage.GetPrimAtPath(path)
        if not prim or not prim.IsA(UsdGeom.Camera):
            raise ValueError(f"camera {path}: no UsdGeomCamera prim at that path")
        return prim
    for p in stage.Traverse():
        if p.IsA(UsdGeom.Camera):
            return p
    return None


def translate_camera(
    prim: Any, time: Any, frame: StageFrame, width: int, height: int, conform: str, summary: Summary
) -> dict[str, Any]:
    cam = UsdGeom.Camera(prim)
    path = prim.GetPath()

    def get(attr: Any, default: float) -> float:
        v = read(attr, time, "float", summary)
        return default if v is None else v

    ortho = read(cam.GetProjectionAttr(), time, "token", summary) == UsdGeom.Tokens.orthographic
    f = get(cam.GetFocalLengthAttr(), 50.0)
    ha = get(cam.GetHorizontalApertureAttr(), 20.955)
    va = get(cam.GetVerticalApertureAttr(), 15.2908)
    ho = get(cam.GetHorizontalApertureOffsetAttr(), 0.0)
    vo = get(cam.GetVerticalApertureOffsetAttr(), 0.0)
    if f <= 0 or ha <= 0 or va <= 0:
        raise ValueError(f"camera {path}: focalLength and apertures must be positive (got {f}, {ha}, {va})")
    img = width / height
    ap = ha / va
    keep_h = {
        "expandAperture": img <= ap,
        "cropAperture": img > ap,
        "adjustApertureWidth": False,
        "adjustApertureHeight": True,
    }.get(conform)
    if keep_h is None:
        summary.unsupported("aspectRatioConformPolicy adjustPixelAspectRatio (expandAperture used)", path)
        keep_h = img <= ap
    extent = ha if keep_h else va
    fov = math.degrees(2.0 * math.atan(extent / (2.0 * f)))
    try:
        xf = UsdGeom.XformCache(time).GetLocalToWorldTransform(prim)
    except Tf.ErrorException as e:
        raise ValueError(f"camera {path}: USD cannot compute its transform ({first_line(e)})") from e
    m = frame.matrix(from_gf(xf))
    t, r, s = decompose(m)
    if np.any(np.abs(s / max(float(s.max()), 1e-30) - 1.0) > 1e-3):
        summary.unsupported("non-uniformly scaled cameras (scale removed)", path)
    placement = np.eye(4)
    placement[:3, :3] = r
    placement[:3, 3] = t
    clip = read(cam.GetClippingRangeAttr(), time, ("float", 2), summary) or (1.0, 1e6)
    desc: dict[str, Any] = {
        "placement": {"matrix": row_major(placement)},
        "fov_deg": fov,
        "fov_axis": "x" if keep_h else "y",
        "shift": [ho / extent, vo / extent],
    }
    if ortho:
        # The aperture is the view itself, in tenths of a stage unit (UsdGeomCamera).
        desc["projection"] = "orthographic"
        desc["ortho_size"] = frame.length(extent / 10.0)
        del desc["fov_deg"]
    # Lengths: tenths of a stage unit for lens data, stage units for distances; metres after.
    if clip is not None:
        near, far = float(clip[0]), float(clip[1])
        desc["near_clip"] = max(frame.length(near), 0.0)
        if math.isfinite(far) and far > near:
            desc["far_clip"] = frame.length(far)
    fstop = get(cam.GetFStopAttr(), 0.0)
    if fstop > 0 and ortho:
        summary.unsupported("depth of field on orthographic cameras (fStop ignored)", path)
    elif fstop > 0:
        desc["lens_radius"] = frame.length(f / (2.0 * fstop) / 10.0)
        desc["focus_distance"] = max(frame.length(get(cam.GetFocusDistanceAttr(), 0.0)), 1e-6)
    return desc


def default_camera(stage: Any, time: Any, frame: StageFrame) -> dict[str, Any]:
    """A camera framing the stage's bounds from the front-right, slightly above (Z up)."""
    cache = UsdGeom.BBoxCache(time, [UsdGeom.Tokens.default_, UsdGeom.Tokens.render])
    box = cache.ComputeWorldBound(stage.GetPseudoRoot()).ComputeAlignedRange()
    if box.IsEmpty():
        lo, hi = np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0])
    else:
        lo, hi = np.array(box.GetMin()), np.array(box.GetMax())
    corners = np.array(
        [[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    w = (frame.correction @ corners.T).T[:, :3]
    c = w.mean(axis=0)
    radius = float(np.linalg.norm(w - c, axis=1).max()) or 1.0
    d = np.array([1.0, -2.0, 0.8])
    d /= np.linalg.norm(d)
    origin = c + d * radius / math.sin(math.radians(20.0))
    return {
        "placement": {"look_at": {"origin": origin.tolist(), "target": c.tolist(), "up": [0.0, 0.0, 1.0]}},
        "fov_deg": 40.0,
    }


__all__ = ["RenderSettings", "Usd", "default_camera", "find_camera", "find_settings", "translate_camera"]
