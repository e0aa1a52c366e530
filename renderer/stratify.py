"""Stratified (jittered grid) sample patterns, Ch. 10.3: N samples as a √N×√N jittered grid.

For N that is not a perfect square the grid is nx × ceil(N/nx) with nx = ⌊√N⌋ and sample k in
cell (k mod nx, k div nx); the last, partial row of r = N − nx·(ny − 1) cells is stretched over
the full width and the rows' heights are chosen so that every cell has area 1/N (full rows
nx/N high, the last r/N): the cells tile the unit square, so equal sample weights stay
unbiased and no part of a pixel or light is left unsampled. A second 2-D pattern that must be stratified *and* decorrelated from
the first (the light sample of a shadow sample whose pixel position is the first) uses stratum
(a·k + b) mod N, a bijection for a coprime to N, with a per-pixel random offset b.
"""

from __future__ import annotations

import math

from qcusd.backend import mitsuba
from qcusd.exceptions import RendererParameterError

mi = mitsuba()
import drjit as dr  # noqa: E402


def grid_shape(n: int) -> tuple[int, int]:
    """(nx, ny) of the jittered grid for n samples."""
    if n < 1:
        raise RendererParameterError(f"sample count must be >= 1, got {n}")
    nx = max(1, math.isqrt(n))
    return nx, -(-n // nx)


def coprime_multiplier(n: int) -> int:
    """An integer near 0.618·n that is coprime to n (1 for n <= 2)."""
    if n <= 2:
        return 1
    a = max(1, int(round(0.6180339887 * n)))
    while math.gcd(a, n) != 1:
        a += 1
    return a


def grid_sample(k, n: int, u: "mi.Point2f") -> "mi.Point2f":
    """The point of stratum k (UInt32) of the n-sample jittered grid, jittered by u ∈ [0,1)²."""
    nx, ny = grid_shape(n)
    r = n - nx * (ny - 1)  # cells in the last row (= nx when n = nx·ny)
    k = mi.UInt32(k)
    ix = k % nx
    iy = k // nx
    last = iy == (ny - 1)
    width = dr.select(last, mi.Float(r), mi.Float(nx))
    x = (mi.Float(ix) + u.x) / width
    y = (mi.Float(iy) * nx + u.y * width) * (1.0 / n)  # equal-area rows: nx/n high, the last r/n
    return mi.Point2f(x, y)


def permuted_stratum(k, n: int, offset) -> "mi.UInt32":
    """(a·k + offset) mod n: a per-pixel permutation of the n strata (offset: UInt32 in [0, n))."""
    a = coprime_multiplier(n)
    return (mi.UInt32(k) * a + mi.UInt32(offset)) % n


def random_offset(rng: "mi.PCG32", n: int) -> "mi.UInt32":
    """A per-lane random stratum offset in [0, n)."""
    return dr.minimum(mi.UInt32(rng.next_float32() * n), n - 1)


#: the side of the coarse grid of an adaptive first batch: its 4×4 = 16 samples, one per coarse cell
COARSE = 4


def nested_order(n: int) -> int:
    """The first-batch size B of an adaptive run over n samples (0: n cannot be nested).

    n must be a perfect square s² with s divisible by COARSE: the s×s grid is then COARSE×COARSE
    coarse cells of f×f strata (f = s/COARSE), and :func:`nested_stratum` visits them so that
    every block of B = COARSE² consecutive samples has one stratum in each coarse cell."""
    side = math.isqrt(n)
    if side * side != n or side % COARSE or side == COARSE:
        return 0
    return COARSE * COARSE


def nested_stratum(j, n: int) -> "mi.UInt32":
    """The stratum of loop index j (UInt32) in the nested order of :func:`nested_order`:
    j = B·m + l, coarse cell l = (la, lb), fine offset m = (ma, mb) within it; stratum
    (lb·f + mb)·s + la·f + ma. A bijection of [0, n), so a full run covers the same strata."""
    side = math.isqrt(n)
    f = side // COARSE
    b = COARSE * COARSE
    j = mi.UInt32(j)
    l, m = j % b, j // b
    ix = (l % COARSE) * f + m % f
    iy = (l // COARSE) * f + m // f
    return iy * side + ix


def nested_partner(j, n: int, offset) -> "mi.UInt32":
    """The second pattern's stratum (the light sample of shadow sample j) in the nested order: its
    coarse cell (a·l + o₁) mod B and fine index (a′·m + o₂) mod (n/B), for j = B·m + l, with
    a, a′ coprime to B and n/B and the per-pair offset o₁ = offset mod B, o₂ = offset div B. So
    every batch of B samples covers every coarse cell of the light as well as of the pixel,
    decorrelated from the pixel's (a bijection of [0, n) too)."""
    b = COARSE * COARSE
    fine = n // b
    j, offset = mi.UInt32(j), mi.UInt32(offset)
    l, m = j % b, j // b
    l2 = (l * coprime_multiplier(b) + offset % b) % b
    m2 = (m * coprime_multiplier(fine) + offset // b) % fine
    return nested_stratum(m2 * b + l2, n)
