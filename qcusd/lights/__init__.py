"""Lights reconstructed from the photograph (Akleman, Ch. 8 and 11.3).

* :mod:`.correspondences` — a directional light from occluder/shadow pixel pairs (parallel
  lines or a vanishing point, Ch. 8.2).
* :mod:`.chrome_ball` — a light direction from a chrome (gazing) ball's highlight (Ch. 11.3).
* :mod:`.hemisphere` — the hemispherical light's ground normal (Ch. 8.3).
"""

from .chrome_ball import (
    ChromeBallLight,
    Pinhole,
    ball_cone,
    light_from_chrome_ball,
    perspective_ball_normal,
    reflect_view,
)
from .correspondences import LightFit, angle_between, fit_directional_light
from .hemisphere import ground_normal_from_points, plane_normal

__all__ = ["ChromeBallLight", "LightFit", "Pinhole", "angle_between", "ball_cone", "fit_directional_light",
           "ground_normal_from_points", "light_from_chrome_ball", "perspective_ball_normal", "plane_normal",
           "reflect_view"]
