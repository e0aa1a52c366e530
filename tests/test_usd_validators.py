"""Every bundled shot passes USD's own validators (issue 14, part 4): the UsdValidation framework of
the usd-core wheel, every validator its plugins register (stage metadata, unresolvable
dependencies, material bindings, GeomSubset families, usdz packaging, ...)."""

from __future__ import annotations

import glob
import os

import pytest
from shotkit import REPO

from pxr import Sdf, Usd, UsdUtils, UsdValidation

SHOTS = sorted(glob.glob(os.path.join(REPO, "shots", "*", "shot.usda")))

#: validators that must be among those run, or the test would pass on an empty registry
REQUIRED = {"usdValidation:StageMetadataChecker", "usdGeomValidators:StageMetadataChecker",
            "usdUtilsValidators:MissingReferenceValidator", "usdShadeValidators:MaterialBindingApiAppliedValidator",
            "usdShadeValidators:SubsetsMaterialBindFamily", "usdUtilsValidators:UsdzPackageValidator",
            "usdValidation:CompositionErrorTest"}


@pytest.fixture(scope="module")
def context():
    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    names = {v.GetMetadata().name for v in validators}
    assert REQUIRED <= names, sorted(REQUIRED - names)
    return UsdValidation.ValidationContext(validators)


def _report(errors) -> list[str]:
    return [f"{e.GetName()} ({e.GetType()}): {e.GetMessage()}" for e in errors]


def test_every_bundled_shot_is_checked():
    assert len(SHOTS) >= 12, SHOTS


@pytest.mark.parametrize("shot", SHOTS, ids=lambda p: os.path.basename(os.path.dirname(p)))
def test_bundled_shot_passes_usd_validators(context, shot):
    stage = Usd.Stage.Open(shot)
    assert not _report(context.Validate(stage))


def test_validators_do_find_what_they_look_for(context, tmp_path):
    """The same context reports a missing reference and missing stage metadata (so a clean
    result above means something)."""
    bad = tmp_path / "bad.usda"
    bad.write_text('#usda 1.0\n(\n    upAxis = "Y"\n)\n\ndef Xform "A" (\n    references = @./absent.usda@\n)\n{\n}\n')
    names = {e.GetName() for e in context.Validate(Usd.Stage.Open(str(bad)))}
    assert {"MissingMetersPerUnitMetadata", "MissingDefaultPrim", "UnresolvableDependency", "CompositionError"} <= names


def test_usdz_packaged_shot_passes_usd_validators(context, tmp_path):
    """sunlit_box packed by USD's own packager is a valid usdz (the package validators included)."""
    usdz = str(tmp_path / "sunlit_box.usdz")
    assert UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(os.path.join(REPO, "shots", "sunlit_box", "shot.usda")), usdz)
    assert not _report(context.Validate(Usd.Stage.Open(usdz)))
