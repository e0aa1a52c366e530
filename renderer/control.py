"""The illumination control function F of Ch. 8.2 (Eq. 8.1) and the spot-cone factor, traced.

F(c)[c0, c1] with c0 = cos θ0 ≤ c1 = cos θ1: 0 for c ≤ c0, (c − c0)/(c1 − c0) between, 1 for
c ≥ c1 (or, in the "ray" form, (c − c0)/(c1 − c0) on above c1); c0 == c1 is a step (0 at and below c0, 1 above) — cartoon shading. (0, 1) is the classic
max(n·l, 0); (−1, 1) is Gooch-like (the book's preferred start).
"""

from __future__ import annotations

from qcusd.backend import mitsuba

mi = mitsuba()
import drjit as dr  # noqa: E402


def illumination_control(c, c0, c1, ray=None):
    """F(c)[c0, c1] for Float arrays (c0, c1 may be per-lane).

    ``ray`` (a per-lane Bool, or None = nowhere): where set, the ramp is not clipped above
    (qc:illuminationForm "ray", the [0, ∞) form of Ch. 5): t = (c − c0)/(c1 − c0) > 1 for c > c1.
    """
    c = mi.Float(c)
    c0 = mi.Float(c0)
    c1 = mi.Float(c1)
    span = c1 - c0
    ramp = (c - c0) / dr.select(span > 0, span, 1.0)
    clipped = dr.clip(ramp, 0.0, 1.0)
    if ray is not None:
        clipped = dr.select(mi.Bool(ray), dr.maximum(ramp, 0.0), clipped)
    step = dr.select(c > c0, 1.0, 0.0)
    return dr.select(span > 0, clipped, step)


def smoothstep(e0, e1, x):
    """Hermite smoothstep from 0 at e0 to 1 at e1 (e0 < e1)."""
    t = dr.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)
