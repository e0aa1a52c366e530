"""The AOV table: every EXR layer qcusd writes, and the ``qc_aov`` integrator's per-sample outputs.

Declared once, here, in plain Python (no pxr, no Mitsuba, no NumPy), and read by

* the renderer: ``QcAovIntegrator.aov_names`` (renderer/aov_integrator.py), the object pass's
  per-pixel reduction (``reduce_samples`` in renderer/object_pass.py) and the per-pixel arrays
  the frame renderer stores in :class:`qcusd.values.AOVs` (renderer/frame.py) — :data:`SAMPLES`;
* the output stage: the EXR layout, precision and parts (:mod:`qcusd.output`) — :data:`LAYERS`;
* ``qcusd check`` / the batch (``qcusd.batch.naming.KNOWN_LAYERS``, the RenderProduct's
  orderedVars) and ``qcusd report`` (reading an EXR back).

A layer's ``channels`` are written ``layer.channel``; the channel :data:`PER_LIGHT` stands for
one channel per light, ``L0`` … ``L<n-1>``. Channels are half floats but for those in
``full_float`` (float32); ``lossy`` layers may take a lossy compression (DWAA), all others are
written losslessly. ``colour`` says which layers hold colour and so are converted to the EXR's
scene-linear working space by the output stage (:mod:`qcusd.colour`): :data:`PLATE_COLOUR` —
premultiplied colour points in the plate's colour space — or :data:`LINEAR_LIGHT` — light in the
plate's scene-linear space; None — data (depth, masks, coverage, normals, ratios), written as
computed. ``source`` says where the output stage finds each group of channels: one
path for all of them, or (channels, path) pairs; a path is ``aovs.<field>`` (the renderer's /
compositor's :class:`qcusd.values.AOVs`), ``result.<field>`` (the pipeline's FrameResult) or
``gbuffer.<field>`` (the proxy stage's G-buffer), and ``a or b`` takes b where a is None. An
(H, W) source gives one channel, (H, W, k) k channels, (n, H, W) the per-light channels.

Adding an AOV: a row here, the code that computes it, and — for a new array — its field on
:class:`qcusd.values.AOVs` (README "Where to change what").
"""

from __future__ import annotations

from dataclasses import dataclass

#: the channel name that stands for one channel per light (L0 … Ln−1)
PER_LIGHT = "L*"

# when a layer is written
ALWAYS = "always"
WITH_UNDER = "with an under layer"  # the G-buffer has an under layer (anti-aliased mask edges)
WITH_MIRRORS_OR_GLASS = "for shots with mirrors or glass"  # a proxy receives reflection/refraction
WHEN_PRESENT = "when present"  # the frame has it (its source is not None)

# which stage makes it
PROXY = "proxy (G-buffer)"
SHADOW_PASS = "renderer: shadow pass (renderer/shadow_pass.py)"
AO_PASS = "renderer: ambient pass (renderer/ao_pass.py)"
OBJECT_PASS = "renderer: object pass (qc_aov; renderer/object_pass.py)"
SECONDARY_PASS = "renderer: reflection/refraction pass (renderer/secondary_pass.py)"
BLEED_PASS = "renderer: bleed pass (renderer/bleed_pass.py)"
COMPOSITOR = "compositor (qcusd/composite/)"

# what a colour layer holds before the output stage converts it to the EXR's working space
PLATE_COLOUR = "plate colour"  # premultiplied colour points in the plate's colour space
LINEAR_LIGHT = "linear light"  # light in the plate's scene-linear space (PlateSpaces.light)


@dataclass(frozen=True)
class Layer:
    """One EXR layer (see the module docstring)."""

    name: str
    channels: tuple[str, ...]
    source: str | tuple[tuple[tuple[str, ...], str], ...]
    stage: str
    when: str
    doc: str
    full_float: tuple[str, ...] = ()
    lossy: bool = False
    #: written without the layer's name (``R`` rather than ``rgba.R``: Nuke's rgba)
    unprefixed: bool = False
    #: other sourceNames a RenderVar may use for the layer (``comp``) or, written ``layer.channel``,
    #: for one of its channels (``obj.Z`` for ``depth.Z``): the names of earlier versions
    aliases: tuple[str, ...] = ()
    #: non-finite pixels (no object: +inf from the renderer) are written as the far value
    far_background: bool = False
    colour: str | None = None  # PLATE_COLOUR, LINEAR_LIGHT or None (data: never converted)

    def sources(self) -> tuple[tuple[tuple[str, ...], str], ...]:
        """(channels, path) for every group of channels, in the layer's channel order."""
        return ((self.channels, self.source),) if isinstance(self.source, str) else self.source

    def channel_names(self, n_lights: int) -> list[str]:
        """The layer's ``layer.channel`` names with ``n_lights`` lights (index names ``L<i>``)."""
        return [self.full_name(c) for c in _expand(self.channels, n_lights)]

    def full_name(self, ch: str) -> str:
        """The name channel ``ch`` of this layer is written under (``layer.ch``, or ``ch`` unprefixed)."""
        return ch if self.unprefixed else f"{self.name}.{ch}"


def _expand(channels: tuple[str, ...], n_lights: int) -> list[str]:
    out = []
    for c in channels:
        out += [f"L{i}" for i in range(n_lights)] if c == PER_LIGHT else [c]
    return out


#: Every EXR layer, in the order qcusd writes them (DESIGN.md "AOVs").
LAYERS: tuple[Layer, ...] = (
    Layer("shadow", (PER_LIGHT,), "aovs.shadow", SHADOW_PASS, ALWAYS,
          "fraction of light i reaching the proxy point past the CG object (Ch. 10)"),
    Layer("ao", ("A",), "aovs.ao", AO_PASS, ALWAYS,
          "ambient visibility of the proxy point past the CG object (Ch. 10.3)"),
    Layer("shadowUnder", (PER_LIGHT,), "aovs.shadow_under", SHADOW_PASS, WITH_UNDER,
          "the shadow of the proxy under the winner at anti-aliased mask edges"),
    Layer("aoUnder", ("A",), "aovs.ao_under", AO_PASS, WITH_UNDER,
          "the ambient visibility of the proxy under the winner at anti-aliased mask edges"),
    Layer("refl", ("R", "G", "B", "A"), "result.refl", COMPOSITOR + " from the " + SECONDARY_PASS, WHEN_PRESENT,
          "the CG object seen in real mirrors, premultiplied (Ch. 7.2, 14)", lossy=True, colour=PLATE_COLOUR),
    Layer("refr", ("R", "G", "B", "A"), "result.refr", COMPOSITOR + " from the " + SECONDARY_PASS, WHEN_PRESENT,
          "the CG object seen through real glass, premultiplied (Ch. 7.3, 15)", lossy=True, colour=PLATE_COLOUR),
    Layer("fresnel", ("F",), "aovs.fresnel", SECONDARY_PASS, WITH_MIRRORS_OR_GLASS,
          "Fresnel / reflectance weight of the mirror or glass receiver (Ch. 7.4)"),
    Layer("thickness", ("C",), "aovs.thickness or gbuffer.thickness", SECONDARY_PASS + ", else " + PROXY, ALWAYS,
          "the glass thickness factor c (0 at silhouettes; Ch. 7.3)"),
    Layer("obj", ("R", "G", "B", "A"), "result.obj", COMPOSITOR, ALWAYS,
          "the shaded CG object, premultiplied (plate colour; in the EXR, the working space)", lossy=True,
          colour=PLATE_COLOUR),
    Layer("depth", ("Z",), "aovs.obj_depth", OBJECT_PASS, ALWAYS,
          "the CG object's view depth (distance along the camera's −Z axis, world units); finite everywhere: "
          "where no object is (obj.A = 0) it holds the far value (the plate camera's far clipping distance, "
          "see FAR_DEFAULT)", full_float=("Z",), aliases=("obj.Z",), far_background=True),
    Layer("objlight", (PER_LIGHT, "a"), (((PER_LIGHT,), "aovs.objlight"), (("a",), "aovs.objlight_a")),
          OBJECT_PASS, ALWAYS,
          "the object's own illumination: t_i per light and a of the hemispherical light (Ch. 8, 12)"),
    Layer("bounce", ("R", "G", "B"), "result.bounce", COMPOSITOR + " (filtered) from the " + OBJECT_PASS, WHEN_PRESENT,
          "light the CG object gathers from the real scene (the re-lit plate, linear E/π, filtered as "
          "the shading uses it; beyond the book)", colour=LINEAR_LIGHT),
    Layer("bleed", ("R", "G", "B"), "result.bleed", COMPOSITOR + " from the " + BLEED_PASS, WHEN_PRESENT,
          "light the CG object adds to the real scene (colour bleeding ρ ⊙ G, linear; beyond the book)",
          colour=LINEAR_LIGHT),
    Layer("P", ("X", "Y", "Z"), "gbuffer.position", PROXY, ALWAYS,
          "world position of the proxy point", full_float=("X", "Y", "Z")),
    Layer("N", ("X", "Y", "Z"), "gbuffer.normal", PROXY, ALWAYS,
          "proxy normal", full_float=("X", "Y", "Z")),
    Layer("rgba", ("R", "G", "B", "A"), "result.comp", COMPOSITOR, ALWAYS,
          "the composite: the plate with the CG object, its shadows and reflections (plate colour; in the "
          "EXR, the working space); written unprefixed (R, G, B, A: a compositor's rgba) in the EXR's first part",
          lossy=True, unprefixed=True, aliases=("comp",), colour=PLATE_COLOUR),
)

LAYER: dict[str, Layer] = {layer.name: layer for layer in LAYERS}
#: the layer names, in file order
LAYER_NAMES: tuple[str, ...] = tuple(layer.name for layer in LAYERS)
#: every alias (a RenderVar sourceName of an earlier version) → the layer or channel it stands for
ALIASES: dict[str, str] = {alias: (layer.name if "." not in alias else layer.full_name(alias.partition(".")[2]))
                           for layer in LAYERS for alias in layer.aliases}

#: The depth layer's far value where no camera far clip is known (the largest finite float32)
FAR_DEFAULT: float = 3.4028234663852886e38


def channel(layer: str, ch: str) -> str:
    """The name channel ``ch`` of ``layer`` is written under (``layer.ch``; ``R`` for rgba's R),
    checked against the table (KeyError for a channel qcusd does not write). ``layer`` may be
    an alias (``comp``)."""
    row = LAYER[ALIASES.get(layer, layer)]
    if ch not in row.channels and not (PER_LIGHT in row.channels and ch[:1] == "L" and ch[1:].isdigit()):
        raise KeyError(f"{layer}.{ch}: not a channel of the {row.name} layer {row.channels}")
    return row.full_name(ch)


def layer_of(name: str) -> Layer | None:
    """The table row a written channel name belongs to (``R`` → rgba, ``shadow.L0`` → shadow)."""
    layer, dot, _ = name.partition(".")
    if dot:
        return LAYER.get(layer)
    return next((row for row in LAYERS if row.unprefixed and name in row.channels), None)


# --------------------------------------------------------------------------------------------
# Per-light channels named after the UsdLux light
# --------------------------------------------------------------------------------------------

#: the header attribute that maps every index name to the light's channel name (JSON text,
#: ``{"L0": "Sun", "L1": "Lamp"}``), so a reader can find the light channels by index
LIGHTS_ATTRIBUTE = "qcusd:lightChannels"


def light_channel_names(paths) -> list[str]:
    """The channel name of each indexed light (``shadow.<name>``, ``objlight.<name>``), in light
    order: the last element of its prim path, with every character but ASCII letters, digits and
    ``_`` replaced by ``_`` (what Nuke accepts in a channel name), and made unique: a name that
    another light took, that is another light's index name (``L3``), or that a layer uses for
    one of its own channels (``objlight.a``) gets ``_2``, ``_3``, … appended."""
    reserved = {c for layer in LAYERS if PER_LIGHT in layer.channels for c in layer.channels if c != PER_LIGHT}
    index_names = {f"L{i}" for i in range(len(paths))}
    out: list[str] = []
    for i, path in enumerate(paths):
        base = "".join(ch if (ch.isascii() and ch.isalnum()) or ch == "_" else "_" for ch in str(path).rsplit("/", 1)[-1])
        base = base or f"L{i}"
        if base[0].isdigit():
            base = "_" + base
        name, k = base, 1
        while name in out or name in reserved or (name in index_names and name != f"L{i}"):
            k += 1
            name = f"{base}_{k}"
        out.append(name)
    return out


def index_name(light: int) -> str:
    """The index name of light ``light`` (``L0``): a per-light channel's alias."""
    return f"L{light}"


def light_count(names, layer: str) -> int:
    """How many per-light channels ``layer.L0``, ``layer.L1``, … run unbroken in ``names``."""
    if PER_LIGHT not in LAYER[layer].channels:
        raise KeyError(f"{layer}: no per-light channels")
    n = 0
    while f"{layer}.L{n}" in names:
        n += 1
    return n


def full_float(name: str) -> bool:
    """Is the written channel ``name`` (``layer.channel``) stored as float32 (else half)?"""
    row = layer_of(name)
    return row is not None and name.rpartition(".")[2] in row.full_float


# --------------------------------------------------------------------------------------------
# The qc_aov integrator's per-sample outputs and how the object pass reduces them per pixel
# --------------------------------------------------------------------------------------------

# reduction rules of renderer/object_pass.py's reduce_samples
COVERAGE = "coverage"  # Σ weight / spp (the weight of the other rules)
NEAREST = "nearest"  # the nearest visible sample (the minimum)
CENTRE = "centre"  # the visible sample nearest the pixel centre
WEIGHTED = "weighted"  # weight-averaged over the visible samples
SUM = "sum"  # not a pixel value: summed over every sample (a count)


@dataclass(frozen=True)
class Sample:
    """One per-sample output of ``qc_aov`` (named like the EXR channel it ends in, if any)."""

    name: str  # objlight.L* = one per light
    reduce: str  # one of the rules above
    key: str | None  # its per-pixel value in reduce_samples' result (None: not a pixel value)
    field: str | None  # the qcusd.values.AOVs field renderer/frame.py stores it in
    miss: float  # the pixel value where the object is not traced
    dtype: str
    doc: str
    #: a colour output: one sample per channel (``bounce.R`` …), a (…, k) pixel value
    channels: tuple[str, ...] = ()

    @property
    def per_light(self) -> bool:
        return self.name.endswith("." + PER_LIGHT)

    def names(self, n_lights: int) -> list[str]:
        base = self.name.rpartition(".")[0]
        if self.per_light:
            return [f"{base}.L{i}" for i in range(n_lights)]
        if self.channels:
            return [f"{base}.{c}" for c in self.channels]
        return [self.name]


#: qc_aov's outputs, in the order it returns them (QcAovIntegrator.aov_names).
SAMPLES: tuple[Sample, ...] = (
    Sample("obj.A", COVERAGE, "alpha", "obj_alpha", 0.0, "float32",
           "coverage weight after holdout: 0 (miss), 1 − c (held out by a proxy in front with coverage c), or 1"),
    Sample("depth.Z", NEAREST, "depth", "obj_depth", float("inf"), "float32",
           "view depth of the hit (+inf on a miss)"),
    Sample("obj.material", CENTRE, "material", "obj_material", -1, "int32",
           "material index of the hit mesh (−1 on a miss)"),
    Sample("objlight.L*", WEIGHTED, "objlight", "objlight", 0.0, "float32",
           "t_i = F(n_L·n_S)[θ0, θ1] × spot cone × visibility of light i (CG casters and proxy; Ch. 10.2)"),
    Sample("objlight.a", WEIGHTED, "objlight_a", "objlight_a", 0.0, "float32",
           "a = F(n_S·n_G)[ambient range] × sky visibility"),
    Sample("bounce.RGB", WEIGHTED, "bounce", "bounce", 0.0, "float32",
           "light gathered from the real scene: the mean, over the cosine-weighted hemisphere rays, of the "
           "re-lit plate (linear) where a ray meets the proxy mesh, the unseen ground below the horizon, "
           "0 for the sky and the object (E/π in plate units; beyond the book)", channels=("R", "G", "B")),
    Sample("qc.rays", SUM, None, None, 0.0, "float32", "rays traced for this sample"),
)

#: the sample that weights the others (its reduction is the coverage)
WEIGHT: str = next(s.name for s in SAMPLES if s.reduce == COVERAGE)
#: the sample that counts the rays traced
RAYS: str = "qc.rays"


def sample_names(n_lights: int) -> list[str]:
    """qc_aov's output names with ``n_lights`` lights, in order."""
    return [name for s in SAMPLES for name in s.names(n_lights)]
