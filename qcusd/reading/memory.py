"""Stages that are not (only) files: a host's in-memory or edited stage, as qcusd reads it, and
as one flattened layer string that a batch worker elsewhere rebuilds.

A stage whose root layer is anonymous (``Usd.Stage.CreateInMemory()``) has no folder of its
own: USD resolves its relative asset paths against the process's current working directory.
:func:`anchored` gives a copy (the stage flattened, session layer included) whose relative
paths resolve against a chosen folder instead — an in-memory layer with an identifier in that
folder, never saved. A stage opened from a file keeps its own anchoring: flattening makes its
asset paths absolute.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass

from ..exceptions import ShotError

from pxr import Sdf, Tf, Usd  # noqa: E402  (after qcusd registers schemas)


@dataclass(frozen=True)
class FlatShot:
    """A stage as plain, picklable values: its flattened layer text, the folder its relative
    asset paths resolve against, and the names it is known by."""

    text: str
    anchor: str  # absolute folder
    label: str  # for messages and the batch summary (the root layer's identifier)
    name: str  # the shot's name (output stems, the default output folder)

    @property
    def digest(self) -> str:
        return hashlib.blake2b(self.text.encode(), digest_size=16).hexdigest()


def is_in_memory(stage: Usd.Stage) -> bool:
    """The stage's root layer is anonymous (``Usd.Stage.CreateInMemory()``): no file of its own."""
    return bool(stage.GetRootLayer().anonymous)


def stage_label(stage: Usd.Stage) -> str:
    """How messages name a stage: its root layer's file, or its identifier when in memory (for
    a flattened copy, the stage it was made from)."""
    layer = stage.GetRootLayer()
    copied = layer.customLayerData.get(LABEL_KEY)
    if isinstance(copied, str) and copied:
        return copied
    return layer.identifier if layer.anonymous else (layer.realPath or layer.identifier)


#: customLayerData keys of a flattened copy's layer: the name and label of the stage it was made from
NAME_KEY = "qcusdShotName"
LABEL_KEY = "qcusdShotLabel"


def stage_name(stage: Usd.Stage) -> str:
    """The shot's name: its file's stem (``shots/<name>/shot.usda`` → ``<name>``), or the stem
    of an in-memory root layer's display name (``CreateInMemory("pub.usda")`` → ``pub``), or
    for a flattened copy (:func:`open_flat`) the name of the stage it was made from."""
    layer = stage.GetRootLayer()
    copied = layer.customLayerData.get(NAME_KEY)
    if isinstance(copied, str) and copied:
        return copied
    if layer.anonymous:
        return os.path.splitext(layer.GetDisplayName())[0] or "untitled"
    return name_of_file(layer.realPath or layer.identifier)


def name_of_file(path: str) -> str:
    name = os.path.splitext(os.path.basename(path))[0]
    if name == "shot":  # shots/<name>/shot.usda -> <name>
        name = os.path.basename(os.path.dirname(os.path.abspath(path))) or name
    return name


def default_anchor(stage: Usd.Stage, base_dir: str | None = None) -> str:
    """Where the stage's relative asset paths resolve: ``base_dir`` when given, else the root
    layer's folder, else (in memory) the current working directory, as USD does."""
    if base_dir is not None:
        return os.path.abspath(os.fspath(base_dir))
    layer = stage.GetRootLayer()
    if not layer.anonymous and layer.realPath:
        return os.path.dirname(os.path.abspath(layer.realPath))
    return os.getcwd()


def flatten(stage: Usd.Stage, *, base_dir: str | None = None, name: str | None = None) -> FlatShot:
    """The stage as one layer string (``Usd.Stage.Flatten``: session layer, sublayers, references
    and unsaved edits composed in), with the folder its relative paths resolve against."""
    try:
        text = stage.Flatten().ExportToString()
    except Tf.ErrorException as exc:
        raise ShotError(f"{stage_label(stage)}: cannot flatten the stage ({str(exc).strip().splitlines()[-1]})") from None
    return FlatShot(text, default_anchor(stage, base_dir), stage_label(stage), name or stage_name(stage))


def open_flat(flat: FlatShot) -> Usd.Stage:
    """The stage of a :class:`FlatShot`: an in-memory layer whose identifier lies in its anchor
    folder (so relative asset paths resolve there), never saved."""
    if not os.path.isdir(flat.anchor):
        raise ShotError(f"{flat.label}: its asset folder {flat.anchor} is not a folder here (expected the "
                        "folder the stage's relative asset paths resolve against)")
    identifier = os.path.join(flat.anchor, f".qcusd-memory-{flat.digest}.usda")
    layer = Sdf.Layer.Find(identifier)
    if layer is None:
        layer = Sdf.Layer.New(Sdf.FileFormat.FindById("usda"), identifier)
        if layer is None:
            raise ShotError(f"{flat.label}: cannot make an in-memory layer in {flat.anchor}")
        try:
            ok = layer.ImportFromString(flat.text)
        except Tf.ErrorException as exc:
            raise ShotError(f"{flat.label}: its flattened layer does not parse "
                            f"({str(exc).strip().splitlines()[-1]})") from None
        if not ok:
            raise ShotError(f"{flat.label}: its flattened layer does not parse")
        data = dict(layer.customLayerData)
        data[NAME_KEY], data[LABEL_KEY] = flat.name, flat.label
        layer.customLayerData = data
    stage = Usd.Stage.Open(layer)
    if stage is None:
        raise ShotError(f"{flat.label}: cannot open its flattened layer as a stage")
    return stage


def anchored(stage: Usd.Stage, base_dir: str) -> Usd.Stage:
    """A copy of ``stage`` whose relative asset paths resolve against ``base_dir``."""
    return open_flat(flatten(stage, base_dir=base_dir))
