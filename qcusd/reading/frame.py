"""One frame of a shot as plain values (:class:`Frame`): what the pipeline's stages need at
one time — the plate's pixels, camera, proxies, lights, shadow models, materials, the CG
objects' meshes and the render settings — with no Usd.Stage inside. :meth:`Shot.frame
<qcusd.reading.shot.Shot.frame>` reads it."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..values import Camera, CGMesh, LightSpec, MaterialSpec, ProxySpec, RenderSettings, ShadowModelSpec
from .lights import LightViews
from .plate import Plate


@dataclass
class Frame(LightViews):
    """The shot at ``time``: every value read (and checked) at that time, the plate decoded."""

    time: float
    plate: Plate
    #: (H, W, 3) float32 encoded plate colours at ``time`` (finite)
    pixels: np.ndarray
    camera: Camera
    proxies: list[ProxySpec]
    lights: list[LightSpec]
    shadow_models: list[ShadowModelSpec]
    materials: list[MaterialSpec]
    #: the CG objects' visible meshes, triangulated, in world space (finite points)
    meshes: list[CGMesh]
    settings: RenderSettings
    #: prims of the shot whose transform or attributes are time-sampled (``Shot.animated``)
    animated: list[str] = field(default_factory=list)
    #: (H, W, 3) float32 the caustic-free plate (qc:causticFreeFile, Ch. 17), None without one
    caustic_free: np.ndarray | None = None
