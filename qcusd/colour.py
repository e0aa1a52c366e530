"""Colour management: every colour conversion qcusd makes, through OpenColorIO.

The config is ``$OCIO``, else OCIO's built-in default config (``ocio://default``), read through
OpenImageIO's :class:`~OpenImageIO.ColorConfig` (OIIO is built with OCIO; its ColorConfig
answers everything qcusd asks — names, aliases, linearity, chromaticities, displays and views —
so the separate ``opencolorio`` package would add a dependency for nothing). No transfer function
or matrix is written here: :func:`convert` hands the pixels to OCIO.

A plate's colour spaces (:class:`PlateSpaces`, from the shot's declaration by
:func:`plate_spaces`):

* ``plate`` — what the file's values are: an OCIO colour-space name. The old tokens are
  aliases: ``"encoded"`` and ``"linear"`` both mean an sRGB-encoded plate
  (:data:`SRGB_ENCODED`).
* ``algebra`` — where the book's algebra runs: the plate's values as sampled (``plate``),
  except for ``"linear"``, which decodes the plate and every colour sampled from it to linear
  Rec.709 (:data:`LINEAR_REC709`) first, the meaning it had before OCIO.
* ``light`` — the scene-linear space in which light adds (the bounce light on the object, the
  colour it bleeds onto the real scene): ``algebra`` when that is scene-linear, else the
  config's scene-linear space with the plate's primaries (linear Rec.709 for an sRGB plate,
  ACEScg for an sRGB-encoded AP1 one), else the config's ``scene_linear`` role.

The EXR's colour layers go to a scene-linear *working space* (:func:`working_space`, default
:data:`LINEAR_REC709`), named in the file by :func:`exr_metadata`.

Conversions are pure functions on numpy arrays ``(…, 3)``; OCIO evaluates in float32, so they
return float32 (its CPU path uses a fast power approximation: the sRGB curve is within 2.5e-5
of the exact curve on [0, 1]). NaN propagates (a matrix spreads it to the pixel's other
channels), nothing is clamped.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass

import numpy as np
import OpenImageIO as oiio
from numpy.typing import ArrayLike, NDArray

from .exceptions import ColourSpaceError
from .vocabulary import COLOR_SPACE_ENCODED, COLOR_SPACE_LINEAR

__all__ = [
    "SRGB_ENCODED", "LINEAR_REC709", "DEFAULT_WORKING_SPACE", "PlateSpaces", "OutputColour",
    "config_path", "config", "resolve", "is_scene_linear", "chromaticities", "convert", "convert_premultiplied",
    "srgb_to_linear", "linear_to_srgb",
    "display_view", "parse_display_view", "plate_spaces", "working_space", "exr_metadata", "exr_colour_space",
    "EXR_PLATE_SPACE_KEY", "from_exr",
]

#: OCIO's name of the sRGB-encoded Rec.709 space (the bundled 8-bit plates), and of linear Rec.709
SRGB_ENCODED = "sRGB Encoded Rec.709 (sRGB)"
LINEAR_REC709 = "Linear Rec.709 (sRGB)"
#: the EXR's working space unless ``--working-space`` says otherwise
DEFAULT_WORKING_SPACE = LINEAR_REC709

# other spellings of the same two spaces, for configs (``$OCIO``) that name them differently
_SRGB_NAMES = (SRGB_ENCODED, "srgb_tx", "sRGB - Texture", "Utility - sRGB - Texture", "sRGB")
_LINEAR_NAMES = (LINEAR_REC709, "lin_rec709", "lin_srgb", "Utility - Linear - sRGB", "linear")

#: the EXR header key naming the plate's colour space (so `qcusd report --exr` and `qcusd eval`
#: can bring the colour layers back to the plate's values)
EXR_PLATE_SPACE_KEY = "qcusd:plateColorSpace"


def config_path() -> str:
    """The OCIO config qcusd uses: ``$OCIO``, else OCIO's built-in default."""
    return os.environ.get("OCIO") or "ocio://default"


@functools.lru_cache(maxsize=4)
def _config(path: str) -> oiio.ColorConfig:
    cfg = oiio.ColorConfig(path)
    error = cfg.geterror()
    if error:
        raise ColourSpaceError(f"$OCIO={path}: {error.strip().splitlines()[0]} (expected an OCIO config file, "
                               "or OCIO unset for the built-in default config)")
    return cfg


@functools.lru_cache(maxsize=1)
def _oiio_default() -> str:
    return oiio.ColorConfig.default_colorconfig().configname()


def _oiio_options(row: np.ndarray) -> dict:
    """ImageBufAlgo's keyword options: no ``colorconfig`` — OIIO's shared default config, read
    once from the same $OCIO, whose processors it caches (45 µs a small conversion) — when that
    is qcusd's config, else its path (OIIO then reads the config on every call, ~0.2 s: only
    when $OCIO changed after OIIO first read it); one thread for a few colours."""
    path = config_path()
    options = {"nthreads": 1 if row.shape[1] < 65536 else 0}
    if path != _oiio_default():
        options["colorconfig"] = path
    return options


def config() -> oiio.ColorConfig:
    """The OCIO config (cached per ``$OCIO`` value); ColourSpaceError when ``$OCIO`` cannot be read."""
    return _config(config_path())


def _some_names(cfg: oiio.ColorConfig, count: int = 6) -> str:
    names = [n for n in cfg.getColorSpaceNames() if cfg.isColorSpaceActive(n)] if hasattr(cfg, "isColorSpaceActive") \
        else list(cfg.getColorSpaceNames())
    prefer = [n for n in (SRGB_ENCODED, LINEAR_REC709, "ACEScg", "ACES2065-1", "Raw") if n in names]
    shown = list(dict.fromkeys(prefer + names))[:count]
    return ", ".join(repr(n) for n in shown) + (", …" if len(names) > count else "")


def resolve(name: str) -> str:
    """The config's own name of colour space ``name`` (an alias or role resolved); ColourSpaceError
    naming a few valid names when the config has no such space."""
    cfg = config()
    text = str(name)
    if text and cfg.getColorSpaceIndex(cfg.resolve(text)) >= 0:
        return cfg.resolve(text)
    raise ColourSpaceError(f"{text!r} is not a colour space of the OCIO config {config_path()} ($OCIO, else "
                           f"OCIO's built-in default config; expected one of its names, aliases or roles, e.g. "
                           f"{_some_names(cfg)}, or qcusd's aliases \"encoded\"/\"linear\")")


def _first_known(names: tuple[str, ...], what: str) -> str:
    cfg = config()
    for n in names:
        if cfg.getColorSpaceIndex(cfg.resolve(n)) >= 0:
            return cfg.resolve(n)
    raise ColourSpaceError(f"the OCIO config {config_path()} has no {what} space (expected one named "
                           f"{' or '.join(repr(n) for n in names[:3])})")


def is_scene_linear(name: str) -> bool:
    """Colour space ``name`` holds linear light (not data, not encoded)."""
    cfg = config()
    space = resolve(name)
    return bool(cfg.isColorSpaceLinear(space)) and not cfg.isData(space)


def chromaticities(name: str) -> tuple[float, ...] | None:
    """(red x, y, green x, y, blue x, y, white x, y) of colour space ``name``, from the config
    (its interop id or its reference space), or None when the config cannot tell."""
    values = config().get_chromaticities(resolve(name))
    return None if values is None else tuple(float(v) for v in values)


def _rows(rgb: ArrayLike) -> tuple[NDArray[np.float32], tuple[int, ...]]:
    """``rgb`` as one row of float32 pixels (1, N, 3) and the shape to give back; a 0-d value is
    an achromatic colour (v, v, v)."""
    arr = np.asarray(rgb, dtype=np.float32)
    if arr.ndim == 0:
        arr = np.full(3, arr, np.float32)
    if arr.shape[-1] != 3:
        raise ColourSpaceError(f"colours must have 3 channels in their last axis; got shape {arr.shape}")
    return np.ascontiguousarray(arr.reshape(1, -1, 3)), arr.shape


def convert(rgb: ArrayLike, src: str, dst: str) -> NDArray[np.float32]:
    """``rgb`` (…, 3; a scalar is the grey (v, v, v)) from colour space ``src`` to ``dst``, by OCIO;
    float32 of the same shape. Same space: the values unchanged."""
    source, target = resolve(src), resolve(dst)
    row, shape = _rows(rgb)
    if source == target or row.shape[1] == 0:
        return row.reshape(shape).copy()
    out = oiio.ImageBufAlgo.colorconvert(oiio.ImageBuf(row), source, target, unpremult=False,
                                         **_oiio_options(row))
    if out.has_error:
        raise ColourSpaceError(f"OCIO cannot convert {source!r} to {target!r}: {out.geterror().strip()}")
    return np.asarray(out.get_pixels(oiio.FLOAT), np.float32).reshape(shape)


def srgb_to_linear(rgb: ArrayLike) -> NDArray[np.float32]:
    """sRGB-encoded Rec.709 → linear Rec.709 (the sRGB decode), by OCIO: :func:`convert`."""
    return convert(rgb, SRGB_ENCODED, LINEAR_REC709)


def linear_to_srgb(rgb: ArrayLike) -> NDArray[np.float32]:
    """Linear Rec.709 → sRGB-encoded Rec.709 (the sRGB encode), by OCIO: :func:`convert`."""
    return convert(rgb, LINEAR_REC709, SRGB_ENCODED)


def convert_premultiplied(rgba: ArrayLike, src: str, dst: str) -> NDArray[np.float32]:
    """Premultiplied colour points ``rgba`` (…, 4) from ``src`` to ``dst``, α kept. Between two
    scene-linear spaces the conversion is linear and is applied to the premultiplied colour
    itself (so additive, α = 0 light is kept); otherwise the straight colour is converted and
    premultiplied again (α = 0 points stay 0)."""
    p = np.asarray(rgba, dtype=np.float32)
    if p.ndim < 1 or p.shape[-1] != 4:
        raise ColourSpaceError(f"premultiplied points must have 4 channels; got shape {p.shape}")
    alpha = p[..., 3:]
    if is_scene_linear(src) and is_scene_linear(dst):
        return np.concatenate([convert(p[..., :3], src, dst), alpha], axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        straight = np.where(alpha != 0, p[..., :3] / alpha, 0.0)
    colour = np.where(alpha != 0, convert(straight, src, dst) * alpha, 0.0)
    return np.concatenate([colour, alpha], axis=-1).astype(np.float32)


def parse_display_view(text: str) -> tuple[str, str]:
    """``"DISPLAY/VIEW"`` → (display, view), both checked against the config."""
    cfg = config()
    display, sep, view = str(text).partition("/")
    displays = list(cfg.getDisplayNames())
    if not sep or display not in displays:
        raise ColourSpaceError(f"{text!r}: expected DISPLAY/VIEW with a display of the OCIO config "
                               f"{config_path()} ({', '.join(repr(d) for d in displays[:4])}"
                               f"{', …' if len(displays) > 4 else ''})")
    views = list(cfg.getViewNames(display))
    if view not in views:
        raise ColourSpaceError(f"{text!r}: display {display!r} has no view {view!r} (expected one "
                               f"of {', '.join(repr(v) for v in views)})")
    return display, view


def display_view(rgb: ArrayLike, src: str, display: str, view: str) -> NDArray[np.float32]:
    """``rgb`` (…, 3) in colour space ``src`` through the OCIO display/view: display values."""
    source = resolve(src)
    row, shape = _rows(rgb)
    if row.shape[1] == 0:
        return row.reshape(shape).copy()
    out = oiio.ImageBufAlgo.ociodisplay(oiio.ImageBuf(row), display, view, source, unpremult=False,
                                        **_oiio_options(row))
    if out.has_error:
        raise ColourSpaceError(f"OCIO cannot show {source!r} on {display!r}/{view!r}: {out.geterror().strip()}")
    return np.asarray(out.get_pixels(oiio.FLOAT), np.float32).reshape(shape)


@dataclass(frozen=True)
class PlateSpaces:
    """A plate's colour spaces (OCIO names; see the module docstring)."""

    declared: str  # as the shot says it: "encoded", "linear" or an OCIO name
    plate: str  # the file's values
    algebra: str  # the book's algebra runs here
    light: str  # scene-linear: light adds here (bounce, bleeding)

    @property
    def decodes(self) -> bool:
        """The algebra does not run on the plate's values as sampled ("linear")."""
        return self.algebra != self.plate

    @property
    def algebra_is_light(self) -> bool:
        return self.algebra == self.light

    def to_algebra(self, values: ArrayLike) -> NDArray:
        """Plate values (…, 3) — the plate, or a colour sampled from it — in the algebra's space;
        float64 when nothing is to be done (control colours keep their precision)."""
        if not self.decodes:
            return np.asarray(values)
        return convert(values, self.plate, self.algebra)

    def to_plate(self, values: ArrayLike) -> NDArray:
        if not self.decodes:
            return np.asarray(values)
        return convert(values, self.algebra, self.plate)

    def plate_to_light(self, values: ArrayLike) -> NDArray[np.float32]:
        """Plate values (…, 3) — the file's, or a colour sampled from it — in linear light
        (``light``), for measurements on light (shadow ratios, luminance)."""
        return convert(values, self.plate, self.light)

    def to_light(self, values: ArrayLike) -> NDArray:
        """Algebra values (…, 3) in linear light."""
        if self.algebra_is_light:
            return np.asarray(values)
        return convert(values, self.algebra, self.light)

    def from_light(self, values: ArrayLike) -> NDArray:
        if self.algebra_is_light:
            return np.asarray(values)
        return convert(values, self.light, self.algebra)


def _linear_like(space: str) -> str:
    """The config's scene-linear space with the primaries and white of ``space``, else the
    ``scene_linear`` role."""
    cfg = config()
    target = chromaticities(space)
    role = cfg.getColorSpaceNameByRole("scene_linear")
    candidates = ([role] if role else []) + list(cfg.getColorSpaceNames())
    if target is not None:
        for name in candidates:
            if not is_scene_linear(name):
                continue
            have = chromaticities(name)
            if have is not None and np.allclose(have, target, atol=1e-4):
                return resolve(name)
    if role and is_scene_linear(role):
        return resolve(role)
    raise ColourSpaceError(f"the OCIO config {config_path()} has no scene-linear space for {space!r} "
                           "(expected a scene_linear role)")


@functools.lru_cache(maxsize=64)
def _plate_spaces(declared: str, path: str) -> PlateSpaces:
    if declared in (COLOR_SPACE_ENCODED, COLOR_SPACE_LINEAR):
        plate = _first_known(_SRGB_NAMES, "sRGB-encoded Rec.709")
        linear = _first_known(_LINEAR_NAMES, "linear Rec.709")
        algebra = linear if declared == COLOR_SPACE_LINEAR else plate
        return PlateSpaces(declared, plate, algebra, linear)
    plate = resolve(declared)
    if config().isData(plate):
        raise ColourSpaceError(f"{declared!r} is a data space (expected the colour space of a photograph)")
    light = plate if is_scene_linear(plate) else _linear_like(plate)
    return PlateSpaces(declared, plate, plate, light)


def plate_spaces(declared: str) -> PlateSpaces:
    """The spaces of a plate declared ``declared`` ("encoded", "linear" or an OCIO name)."""
    return _plate_spaces(str(declared), config_path())


def working_space(name: str | None) -> str:
    """The EXR working space ``name`` (None: :data:`DEFAULT_WORKING_SPACE`), resolved; it must be
    scene-linear with known chromaticities (the EXR declares them)."""
    if name is None:
        return _first_known(_LINEAR_NAMES, "linear Rec.709")
    space = resolve(name)
    if not is_scene_linear(space):
        raise ColourSpaceError(f"{name!r} is not a scene-linear space (expected one such as {LINEAR_REC709!r} "
                               "or 'ACEScg': compositors take an EXR's colour as scene-linear)")
    if chromaticities(space) is None:
        raise ColourSpaceError(f"the OCIO config {config_path()} gives no chromaticities for {name!r} (expected "
                               "a space with known primaries, e.g. 'ACEScg')")
    return space


@dataclass(frozen=True)
class OutputColour:
    """How a frame's colours are written: the EXR's scene-linear working space, and the preview's
    OCIO display/view (None: the preview is in the plate's own colour space — or, for a
    scene-linear plate, the config's default display and view)."""

    working_space: str = DEFAULT_WORKING_SPACE
    preview_view: tuple[str, str] | None = None

    @staticmethod
    def from_options(working: str | None = None, preview_view: str | None = None) -> "OutputColour":
        """From the command line's ``--working-space`` and ``--preview-view`` (or the shot's
        render settings), checked: ColourSpaceError naming the option."""
        try:
            space = working_space(working)
        except ColourSpaceError as exc:
            raise ColourSpaceError(f"--working-space: {exc}") from None
        try:
            view = None if preview_view is None else parse_display_view(preview_view)
        except ColourSpaceError as exc:
            raise ColourSpaceError(f"--preview-view: {exc}") from None
        return OutputColour(space, view)

    def preview(self, rgb: ArrayLike, spaces: PlateSpaces) -> NDArray[np.float32]:
        """The preview's values from the composite's (in the plate's space)."""
        view = self.preview_view
        if view is None and is_scene_linear(spaces.plate):
            cfg = config()
            view = (cfg.getDefaultDisplayName(), cfg.getDefaultViewName())
        if view is None:
            return np.asarray(rgb, np.float32)
        return display_view(rgb, spaces.plate, *view)


def exr_metadata(working: str, spaces: PlateSpaces) -> dict:
    """The EXR header entries that name the colour layers' space: the standard
    ``chromaticities`` (primaries and white of the working space), OIIO's ``oiio:ColorSpace``,
    and the plate's own space (:data:`EXR_PLATE_SPACE_KEY`)."""
    meta = {"oiio:ColorSpace": working, EXR_PLATE_SPACE_KEY: spaces.plate}
    chroma = chromaticities(working)
    if chroma is not None:
        meta["chromaticities"] = chroma
    return meta


def exr_colour_space(header: dict) -> tuple[str | None, str | None]:
    """(the colour layers' space, the plate's space) an EXR header names; None for what it
    does not say (an EXR written before qcusd was colour-managed holds plate values)."""
    def text(key):
        for k, v in header.items():
            if k.lower() == key.lower():
                return str(v)
        return None
    return text("oiio:ColorSpace"), text(EXR_PLATE_SPACE_KEY)


def from_exr(values: ArrayLike, header: dict, dst: str, *, premultiplied: bool = False) -> NDArray[np.float32]:
    """An EXR colour layer's values (…, 3, or premultiplied …, 4) from the space its header names
    (``oiio:ColorSpace``) to ``dst``; an EXR that names no space (written before qcusd managed
    colour) holds plate values and is returned as it is."""
    src, _ = exr_colour_space(header)
    arr = np.asarray(values, np.float32)
    if src is None:
        return arr
    return convert_premultiplied(arr, src, dst) if premultiplied else convert(arr, src, dst)
