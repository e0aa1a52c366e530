"""Import Mitsuba 3 (variant ``llvm_ad_rgb``) on first use, with a usable LLVM.

qcusd's import stays light; everything that renders calls :func:`mitsuba` instead of
``import mitsuba``, so the LLVM library is chosen before Dr.Jit initialises (see qcusd.llvm).
"""

from __future__ import annotations

VARIANT = "llvm_ad_rgb"

_mi = None


def mitsuba():
    """The ``mitsuba`` module with the ``llvm_ad_rgb`` variant set and qcusd's plugins registered."""
    global _mi
    if _mi is not None:
        return _mi
    from .llvm import configure_llvm

    configure_llvm()
    import mitsuba as mi

    mi.set_variant(VARIANT)
    _mi = mi
    # qcusd.renderer registers its qc_aov integrator when it is imported (by whoever renders):
    # importing it from here would tie every Mitsuba user — the proxy stage's mesh ray casts
    # too — to the renderer stage
    return _mi
