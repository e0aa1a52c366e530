"""What files a shot depends on — every layer of its stage, every asset an attribute names (all
time samples), the plate's per-frame files — for the batch's shot hash (resumable outputs)."""

from __future__ import annotations

import os

from .assets import asset_exists, backing_file
from .plate import Plate

from pxr import Sdf, Usd  # noqa: E402  (after qcusd registers schemas)


def _asset_values(value) -> list:
    """The asset paths in an attribute's value (one, or an array of them)."""
    if value is None:
        return []
    if hasattr(value, "resolvedPath"):
        return [value]
    try:
        return [v for v in value if hasattr(v, "resolvedPath")]
    except TypeError:
        return []


def shot_files(stage: Usd.Stage, plate: Plate | None) -> tuple[list[str], list[str]]:
    """(layer identifiers, asset files) a shot depends on: every layer of the stage and every
    resolved asset-valued attribute (all time samples), plus the plate's per-frame files. An
    asset inside a package (``shot.usdz[plate.png]``) is listed as its package file, the file
    whose bytes hold it."""
    layers = sorted(layer.identifier for layer in stage.GetUsedLayers())
    assets: set[str] = set()
    asset_types = (Sdf.ValueTypeNames.Asset, Sdf.ValueTypeNames.AssetArray)
    for prim in stage.Traverse(Usd.TraverseInstanceProxies()):
        for attr in prim.GetAttributes():
            if attr.GetTypeName() not in asset_types or not attr.HasAuthoredValue():
                continue
            times = [Usd.TimeCode.Default()] + [Usd.TimeCode(t) for t in attr.GetTimeSamples()]
            for tc in times:
                for v in _asset_values(attr.Get(tc)):
                    if asset_exists(v.resolvedPath):
                        assets.add(os.path.abspath(backing_file(v.resolvedPath)))
    if plate is not None:
        for f in [plate.path, *plate.files_by_time.values()]:
            if asset_exists(f):
                assets.add(os.path.abspath(backing_file(f)))
    return layers, sorted(assets)
