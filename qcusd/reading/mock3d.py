"""Mock-3D proxies (QcMock3D, Ch. 6–7): a depth map decoded to view depth (scale, offset,
perspective; no-data pixels NaN) or a normal map decoded to normals (and thickness when it is
in blue), with its mask and the positions its surface points take."""

from __future__ import annotations

import os

import numpy as np

from .. import schema as qc
from ..exceptions import ImageError
from ..imageio import DEPTH_CHANNELS, image_info, read_channel, read_image
from ..proxy import decode_depth, decode_normal_map
from ..values import ProxySpec
from .assets import read_asset
from .context import ReadContext

MAX_DEPTH = 1e10  # a decoded depth beyond this (world units) is no data


def read_mock3d(ctx: ReadContext, prim, mock, m: np.ndarray) -> ProxySpec | None:
    """The ProxySpec of a QcMock3D prim whose world matrix is ``m``; None (with a problem) when
    its map type, map file or decoded map cannot make a proxy."""
    path = str(prim.GetPath())
    map_type = str(ctx.value(mock.GetMapTypeAttr(), qc.MAP_TYPE_DEPTH))
    if map_type not in qc.MAP_TYPES:
        ctx.problems.add(path, mock.GetMapTypeAttr().GetName(),
                         f"{map_type!r} (expected one of {', '.join(qc.MAP_TYPES)})")
        return None
    spec = ProxySpec(path, map_type, to_world=m)
    spec.mask = ctx.image(mock.GetMaskAttr(), prim, what="mask")
    map_attr = mock.GetMapAttr()
    map_path = ctx.asset(map_attr, prim)
    if map_path is None:
        if not (map_attr and map_attr.HasAuthoredValue()):
            ctx.problems.add(path, map_attr.GetName(), f"not authored (expected a {map_type} map image)")
        return None
    try:
        source = read_asset(map_path)  # through USD's resolver, once: header and pixels from these bytes
        info = image_info(source)
        if (info.width, info.height) != (ctx.width, ctx.height) and ctx.width:
            ctx.problems.add(path, map_attr.GetName(),
                             f"{os.path.basename(map_path)} is {info.width}x{info.height} "
                             f"(expected the plate's {ctx.width}x{ctx.height})")
            return None
        if map_type == qc.MAP_TYPE_DEPTH:
            raw = read_channel(source, DEPTH_CHANNELS)
            bad = np.isinf(raw)
            if bad.any():
                ctx.problems.add(path, map_attr.GetName(),
                                 f"{int(bad.sum())} inf pixels in {os.path.basename(map_path)} "
                                 "(expected finite depth; 0 or NaN mark no data)")
                return None
            spec.map = decode_depth(raw, float(ctx.value(mock.GetDepthScaleAttr(), 1.0)),
                                    float(ctx.value(mock.GetDepthOffsetAttr(), 0.0)),
                                    bool(ctx.value(mock.GetPerspectiveDepthAttr(), False)))
            with np.errstate(invalid="ignore"):
                far = spec.map > MAX_DEPTH
            spec.map[far] = np.nan  # 1e30 is no distance: no data, like NaN and ≤ 0
            if not np.any(np.isfinite(spec.map)):
                ctx.problems.add(path, map_attr.GetName(),
                                 f"no valid pixel in {os.path.basename(map_path)}: "
                                 f"{int(np.isnan(raw).sum())} NaN, {int(far.sum())} beyond {MAX_DEPTH:g}, "
                                 f"the other {int(raw.size - np.isnan(raw).sum() - far.sum())} ≤ 0 after "
                                 "scale and offset (expected a depth map with data: depth·qc:depthScale "
                                 "+ qc:depthOffset > 0)")
                return None
        else:
            rgb = read_image(source, channels=3)
            bad = ~np.isfinite(rgb)
            if bad.any():
                ctx.problems.add(path, map_attr.GetName(),
                                 f"{int(bad.any(axis=-1).sum())} NaN/inf pixels in "
                                 f"{os.path.basename(map_path)} (expected a finite normal map)")
                return None
            in_blue = bool(ctx.value(mock.GetThicknessInBlueAttr(), False))
            spec.map, thickness = decode_normal_map(rgb, in_blue)
            # without thicknessInBlue, c = N·E per pixel (the G-buffer computes it)
            spec.thickness_map = thickness if in_blue else None
            positions = str(ctx.value(mock.GetNormalPositionsAttr(), qc.NORMAL_POSITIONS_PLANE))
            if positions not in qc.NORMAL_POSITIONS:
                ctx.problems.add(path, mock.GetNormalPositionsAttr().GetName(),
                                 f"{positions!r} (expected one of {', '.join(qc.NORMAL_POSITIONS)})")
                positions = qc.NORMAL_POSITIONS_PLANE
            spec.normal_positions = positions
    except ImageError as exc:
        ctx.problems.add(path, map_attr.GetName(), f"{exc} (expected a {map_type} map)")
        return None
    return spec
