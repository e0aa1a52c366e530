"""Light kinds (qcusd.light_kinds): the enum, each kind's geometry, and that every layer that
needs a kind has it — the reader, the renderer's model — so a kind is declared in one place."""

from __future__ import annotations

import numpy as np
import pytest

from qcusd.exceptions import RendererParameterError, ShotError
from qcusd.light_kinds import DistantLight, DomeLight, LightKind, SphereLight, light
from qcusd.reading.lights import READERS
from qcusd.renderer.lights import MODELS, DistantModel, LightModel, SphereModel
from qcusd.values import LightSpec


def test_kind_reads_as_its_name_in_messages_and_compares_with_it():
    assert f"{LightKind.DISTANT}" == "distant" and str(LightKind.DOME) == "dome"
    assert f"{LightKind.SPHERE:>8}" == "  sphere"
    assert LightKind.SPHERE == "sphere"


def test_light_spec_takes_a_kind_name_and_refuses_an_unknown_one_in_one_line():
    assert LightSpec("/a", "distant").kind is LightKind.DISTANT
    with pytest.raises(ShotError) as e:
        LightSpec("/rect", "rect")
    msg = str(e.value)
    assert "\n" not in msg and "/rect" in msg and "'rect'" in msg and "distant, sphere, dome" in msg


def test_indexed_is_a_shadow_casting_kind_with_an_index():
    assert LightSpec("/s", LightKind.DISTANT, index=0).indexed
    assert not LightSpec("/s", LightKind.SPHERE).indexed  # index −1: not one of L0…Ln−1
    assert not LightSpec("/d", LightKind.DOME, index=0).indexed


def test_every_kind_has_a_geometry_class_a_reader_and_if_it_casts_shadows_a_renderer_model():
    read = {kind for kind, _ in READERS.values()}
    for kind in LightKind:
        spec = LightSpec("/l", kind, index=0, direction=np.array([0.0, 0.0, 1.0]), position=np.zeros(3))
        assert light(spec).kind is kind
        assert kind in read
        assert (kind in MODELS) == kind.casts_shadows


def test_distant_directions_are_the_unit_direction_everywhere():
    spec = LightSpec("/sun", LightKind.DISTANT, direction=np.array([0.0, 3.0, 4.0]))
    d = light(spec).directions(np.zeros((2, 5, 3)))
    assert d.shape == (2, 5, 3)
    np.testing.assert_allclose(d, np.broadcast_to([0.0, 0.6, 0.8], (2, 5, 3)))


def test_sphere_directions_point_at_the_centre_and_nan_at_it():
    spec = LightSpec("/lamp", LightKind.SPHERE, position=np.array([1.0, 2.0, 3.0]))
    p = np.array([[1.0, 2.0, 0.0], [4.0, 6.0, 3.0], [1.0, 2.0, 3.0]])
    d = light(spec).directions(p)
    np.testing.assert_allclose(d[:2], [[0.0, 0.0, 1.0], [-0.6, -0.8, 0.0]])
    assert np.all(np.isnan(d[2]))


def test_dome_has_no_direction():
    with pytest.raises(NotImplementedError):
        light(LightSpec("/dome", LightKind.DOME)).directions(np.zeros(3))


# -------------------------------------------------------------- images in a mirror (Ch. 15)

N = np.array([0.0, 0.0, 1.0])  # the mirror z = 1, facing +z
P0 = np.array([5.0, -3.0, 1.0])


def test_distant_light_in_front_of_a_mirror_is_reflected_about_its_plane():
    spec = LightSpec("/sun", LightKind.DISTANT, direction=np.array([0.6, 0.0, 0.8]))
    image = DistantLight(spec).mirrored(N, P0)
    np.testing.assert_allclose(image.direction, [0.6, 0.0, -0.8])
    assert image.kind is LightKind.DISTANT and spec.direction[2] == 0.8  # the spec is not changed


def test_sphere_light_image_is_its_mirror_point_with_its_spot_axis_reflected():
    spec = LightSpec("/lamp", LightKind.SPHERE, position=np.array([2.0, 1.0, 4.0]), radius=0.5,
                     axis=np.array([0.0, 0.6, -0.8]), cone_angle=30.0)
    image = SphereLight(spec).mirrored(N, P0)
    np.testing.assert_allclose(image.position, [2.0, 1.0, -2.0])  # 3 in front → 3 behind
    np.testing.assert_allclose(image.axis, [0.0, 0.6, 0.8])
    assert image.radius == 0.5 and image.cone_angle == 30.0


@pytest.mark.parametrize("spec", [
    LightSpec("/sun", LightKind.DISTANT, direction=np.array([0.0, 0.6, -0.8])),
    LightSpec("/lamp", LightKind.SPHERE, position=np.array([0.0, 0.0, 0.5])),
    LightSpec("/dome", LightKind.DOME),
])
def test_a_light_behind_the_mirror_or_a_dome_has_no_image(spec):
    assert light(spec).mirrored(N, P0) is None


def test_check_describes_each_kind():
    assert DistantLight(LightSpec("/sun", "distant", index=1)).describe() == "L1 distant /sun"
    assert DomeLight(LightSpec("/env", "dome")).describe() == "dome /env"


# -------------------------------------------------------------- the renderer's models


def test_light_model_is_the_model_of_the_kind():
    sun = LightModel(LightSpec("/sun", LightKind.DISTANT, direction=np.array([0.0, 0.0, 2.0]), angle=2.0))
    lamp = LightModel(LightSpec("/lamp", LightKind.SPHERE, position=np.array([0.0, 0.0, 5.0]), radius=1.0))
    assert type(sun) is DistantModel and type(lamp) is SphereModel
    assert sun.table_row()[0] == 0.0 and lamp.table_row()[0] == 1.0
    np.testing.assert_allclose(sun.table_row()[1:4], [0.0, 0.0, 1.0])
    assert sun.table_row()[4] == pytest.approx(np.cos(np.radians(1.0)))
    assert lamp.table_row()[1:] == [0.0, 0.0, 5.0, 1.0, 1.0]


def test_a_dome_is_no_shadow_casting_model_and_the_error_names_the_light():
    with pytest.raises(RendererParameterError, match=r"'/env'.*cannot cast shadows"):
        LightModel(LightSpec("/env", LightKind.DOME))


@pytest.mark.parametrize("spec, attribute", [
    (LightSpec("/sun", LightKind.DISTANT), "LightSpec.direction"),
    (LightSpec("/sun", LightKind.DISTANT, direction=np.array([0.0, 0.0, 1.0]), angle=400.0), "LightSpec.angle"),
    (LightSpec("/lamp", LightKind.SPHERE), "LightSpec.position"),
    (LightSpec("/lamp", LightKind.SPHERE, position=np.zeros(3), radius=-1.0), "LightSpec.radius"),
    (LightSpec("/lamp", LightKind.SPHERE, position=np.zeros(3), cone_angle=30.0), "LightSpec.axis"),
])
def test_each_model_validates_its_own_parameters_by_name(spec, attribute):
    with pytest.raises(RendererParameterError, match=attribute):
        LightModel(spec)
