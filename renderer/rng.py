"""Counter-based random streams: every lane's numbers depend only on (seed, frame, pixel, pass).

A lane (one pixel, or one pixel sample) gets its own PCG32 stream whose state and increment are
TEA hashes of the lane's index and a 64-bit key mixed from ``settings.seed``, ``frame_seed`` and
the pass id. Nothing depends on the wavefront's width or on which other pixels are traced, so a
culled render, a re-render and a render after another frame give bit-identical numbers.
"""

from __future__ import annotations

from qcusd.backend import mitsuba

mi = mitsuba()
import drjit as dr  # noqa: E402  (after mitsuba(): Dr.Jit must load with the right LLVM)

PASS_SHADOW = 1
PASS_AO = 2
PASS_OBJECT = 3
PASS_REFLECT = 4
PASS_REFRACT = 5
PASS_SHADOW_UNDER = 6  # the G-buffer's under layer (anti-aliased mask edges)
PASS_AO_UNDER = 7
PASS_BLEED = 8  # the object's light onto the ambient receivers (renderer/bleed_pass.py)

_MASK64 = (1 << 64) - 1


def _splitmix64(x: int) -> int:
    x = (x + 0x9E3779B97F4A7C15) & _MASK64
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _MASK64
    return x ^ (x >> 31)


def stream_key(seed: int, frame_seed: int, pass_id: int) -> int:
    """A 64-bit key for one pass of one frame (pure Python, platform independent)."""
    k = _splitmix64(int(seed) & _MASK64)
    k = _splitmix64(k ^ (int(frame_seed) & _MASK64))
    return _splitmix64(k ^ (int(pass_id) & _MASK64))


def lane_rng(key: int, lane, sub=None) -> "mi.PCG32":
    """A PCG32 per lane, seeded from ``key``, the lane's UInt32 index ``lane`` (the pixel) and
    an optional UInt32 ``sub`` index (the pixel sample).

    The key enters as an opaque value so a new frame seed does not recompile the pass's kernel.
    """
    lane = mi.UInt32(lane)
    k_lo = dr.opaque(mi.UInt32, key & 0xFFFFFFFF)
    k_hi = dr.opaque(mi.UInt32, (key >> 32) & 0xFFFFFFFF)
    if sub is not None:
        sub = mi.UInt32(sub)
        k_lo = k_lo ^ (sub * 0x9E3779B9)
        k_hi = k_hi + sub * 0x85EBCA6B
    state = mi.sample_tea_64(lane, k_lo, 8)
    seq = mi.sample_tea_64(k_hi, lane, 8)
    # PCG32(size, initstate, initseq) would add arange(size) to both — a dependence on the lane's
    # position in the wavefront; seed() takes the per-lane values as they are.
    rng = mi.PCG32(dr.width(lane))
    rng.seed(state, seq)
    return rng


class LaneSampler:
    """The ``mi.Sampler`` interface qc_aov needs (next_1d/next_2d) over one PCG32 per lane.

    Declared as a Dr.Jit struct so it can be the state of a symbolic loop.
    """

    DRJIT_STRUCT = {"rng": mi.PCG32}

    def __init__(self, rng: "mi.PCG32 | None" = None):
        self.rng = rng if rng is not None else mi.PCG32()

    def next_1d(self, active=True):
        return self.rng.next_float32()

    def next_2d(self, active=True):
        u = self.rng.next_float32()
        v = self.rng.next_float32()
        return mi.Point2f(u, v)
