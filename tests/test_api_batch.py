"""qcusd.render_batch on a host's stage: the workers get the stage as one flattened layer string,
so an unsaved edit — or a stage that only exists in memory — reaches a worker process that never
saw the host's memory (pool workers are spawned, Dask's are separate processes)."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

import qcusd
from qcusd.cli import main
from qcusd.imageio import read_exr

from pxr import Gf, Usd, UsdGeom

from shotkit import make_shot

SPP = 2


def _channels(out) -> dict[str, np.ndarray]:
    (exr,) = [p for p in os.listdir(out) if p.endswith(".exr")]
    return read_exr(os.path.join(out, exr))[0]


def _assert_identical(a: dict, b: dict) -> None:
    assert set(a) == set(b)
    for name in a:
        assert np.array_equal(a[name], b[name], equal_nan=True), name


@pytest.fixture()
def edited(tmp_path):
    """A shot, the same shot with the sun turned left unsaved, and that edit saved elsewhere."""
    path = make_shot(str(tmp_path / "shot"))
    stage = Usd.Stage.Open(path)
    UsdGeom.XformCommonAPI(stage.GetPrimAtPath("/Shot/Lights/Sun")).SetRotate(Gf.Vec3f(-35, 25, 0))
    saved = os.path.join(os.path.dirname(path), "edited.usda")
    stage.GetRootLayer().Export(saved)
    truth = tmp_path / "truth"
    assert main(["render", saved, "-o", str(truth), "--spp", str(SPP), "--compression", "zip", "-q"]) == 0
    yield path, stage, _channels(truth)
    stage.GetRootLayer().Reload()  # the shot's layer is shared through USD's registry: drop the edit


def test_an_unsaved_edit_reaches_pool_workers(edited, tmp_path):
    path, stage, truth = edited
    assert stage.GetRootLayer().dirty
    out = tmp_path / "pool"
    assert qcusd.render_batch(stage, out, workers=2, spp=SPP, compression="zip") == 0
    _assert_identical(_channels(out), truth)
    with open(out / "shot.summary.json") as f:
        summary = json.load(f)
    assert summary["backend"] == "process pool" and summary["workers"] == 2
    assert summary["frames"][0]["worker"].split(":")[-1] != str(os.getpid())  # rendered in another process
    assert summary["shot"] == path  # named by its file, though rendered from the flattened copy


def test_an_in_memory_stage_reaches_dask_workers(edited, tmp_path):
    path, stage, truth = edited
    memory = Usd.Stage.CreateInMemory("edit.usda")
    memory.GetRootLayer().TransferContent(stage.Flatten())
    out = tmp_path / "dask"
    assert qcusd.render_batch(memory, out, base_dir=os.path.dirname(path), dask_local=2, spp=SPP,
                              compression="zip") == 0
    _assert_identical(_channels(out), truth)
    with open(out / "edit.summary.json") as f:
        summary = json.load(f)
    assert summary["backend"].startswith("dask")
    assert summary["frames"][0]["worker"].split(":")[-1] != str(os.getpid())
