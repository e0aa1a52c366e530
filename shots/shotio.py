"""Helpers the example shots' generator scripts share (8-bit/16-bit PNG output, masks,
affine matrices). Imported by ``shots/<name>/make_shot.py`` with this folder on sys.path."""

from __future__ import annotations

import numpy as np


def affine(linear, translation):
    m = np.eye(4)
    m[:3, :3] = linear
    m[:3, 3] = translation
    return m


def write_png(path, pixels):
    import OpenImageIO as oiio

    pixels = np.ascontiguousarray(pixels)
    if pixels.ndim == 2:
        pixels = pixels[..., None]
    fmt = {np.dtype(np.uint8): oiio.UINT8, np.dtype(np.uint16): oiio.UINT16}[pixels.dtype]
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], pixels.shape[2], fmt)
    spec.attribute("oiio:ColorSpace", "sRGB" if pixels.shape[2] == 3 else "Raw")
    out = oiio.ImageOutput.create(path)
    if out is None or not out.open(path, spec):
        raise RuntimeError(f"{path}: cannot write ({oiio.geterror()})")
    out.write_image(pixels)
    out.close()


def mask16(cov):
    return np.clip(np.round(cov * 65535.0), 0, 65535).astype(np.uint16)


def mask8(cov):
    return np.clip(np.round(cov * 255.0), 0, 255).astype(np.uint8)


def author_render_settings(stage, camera, width: int, height: int, name: str):
    """/Render/Settings (QcRenderSettingsAPI: 256 shadow samples, 64 AO samples, seed 0) with
    one product /Render/Products/Comp named ``<name>.####.exr`` (qcusd expands the frame tokens;
    no orderedVars: every AOV is written). Returns the settings' QcRenderSettingsAPI, for the
    shot's own extra settings."""
    from pxr import Gf, UsdRender

    from qcusd import schema as qc

    settings = UsdRender.Settings.Define(stage, "/Render/Settings")
    settings.CreateCameraRel().SetTargets([camera.GetPath()])
    settings.CreateResolutionAttr(Gf.Vec2i(width, height))
    rs = qc.RenderSettingsAPI.Apply(settings.GetPrim())
    rs.CreateShadowSamplesAttr(256)
    rs.CreateAoSamplesAttr(64)
    rs.CreateSeedAttr(0)
    product = UsdRender.Product.Define(stage, "/Render/Products/Comp")
    product.CreateProductNameAttr(f"{name}.####.exr")
    product.CreateCameraRel().SetTargets([camera.GetPath()])
    product.CreateResolutionAttr(Gf.Vec2i(width, height))
    settings.CreateProductsRel().SetTargets([product.GetPath()])
    return rs
