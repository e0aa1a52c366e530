"""The declared domains of numeric attributes (qcusd.domains): parsing, membership on a scalar,
an n-d array and NaN, coverage of the schema, and the generated docs that show them."""

import math
import os

import numpy as np
import pytest

from qcusd import domains
from qcusd import schema as qc

from pxr import Sdf

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NUMERIC = ("float", "double", "int", "half", "color3f", "float2", "float3", "point3f", "vector3f", "normal3f",
           "int2", "double3")
#: numeric attributes deliberately without a domain, and why
UNBOUNDED = {"qc:kernel": "sampling metadata only: the reader notes a bad size, qcusd sample refuses it"}


@pytest.mark.parametrize("text, inside, outside", [
    ("finite", [0.0, -1e30, 1e30], [math.nan, math.inf, -math.inf]),
    ("> 0", [1e-30, 5.0], [0.0, -1.0, math.nan]),
    ("≥ 0", [0.0, 3.0], [-1e-9, math.inf]),
    ("[0, 1]", [0.0, 0.5, 1.0], [-0.1, 1.1, math.nan]),
    ("[0, 180)", [0.0, 179.9], [180.0, -1.0]),
    ("(0, 1]", [1.0, 0.1], [0.0]),
])
def test_scalar_membership(text, inside, outside):
    d = domains.parse(text)
    assert all(d.contains(v) for v in inside)
    assert not any(d.contains(v) for v in outside)


def test_array_membership_needs_every_component():
    d = domains.parse("[0, 1]")
    assert d.contains(np.full((4, 3, 2), 0.5))
    bad = np.full((4, 3, 2), 0.5)
    bad[2, 1, 0] = np.nan
    assert not d.contains(bad)
    assert np.isnan(d.first_outside(bad))
    assert d.first_outside([0.2, 7, 0.3]) == 7 and isinstance(d.first_outside([0.2, 7]), int)
    assert d.contains([])  # an empty array has nothing outside


def test_garbage_values_are_outside():
    d = domains.parse("finite")
    assert not d.contains("text") and not d.contains(None)


def test_bad_domain_text_is_refused():
    with pytest.raises(ValueError, match="expected finite"):
        domains.parse("between 0 and 1")


def test_every_declared_domain_parses():
    for text in domains.QC_DOMAINS.values():
        domains.parse(text)
    for table in domains.USD_DOMAINS.values():
        for text in table.values():
            domains.parse(text)


def test_every_numeric_schema_attribute_has_a_domain():
    missing = []
    for cls in qc.SCHEMA_CLASSES:
        for info in cls.GetPropertyInfos():
            if info.is_relationship or str(info.type_name).rstrip("[]") not in NUMERIC:
                continue
            if info.name not in domains.QC_DOMAINS and info.name not in UNBOUNDED:
                missing.append(info.name)
    assert not missing, f"numeric attributes without a declared domain: {missing}"
    known = qc.known_qc_attribute_names()
    assert set(domains.QC_DOMAINS) <= known


def test_generated_docs_state_each_domain():
    """The domain is declared once (qcusd/domains.py); tools/gen_schema.py writes it into the
    generated schema's docs, and the committed generatedSchema.usda is current (test_schema_plugin)."""
    layer = Sdf.Layer.FindOrOpen(os.path.join(REPO, "schemas", "generatedSchema.usda"))
    briefs = {prop.name: prop.customData.get("userDocBrief", "") for prim in layer.rootPrims
              for prop in prim.properties}
    for name, text in domains.QC_DOMAINS.items():
        assert briefs[name].endswith(f"Domain: {text}."), name


def test_light_index_limit_agrees_with_its_domain():
    from qcusd.limits import MAX_INDEXED_LIGHTS

    assert domains.parse(domains.QC_DOMAINS["qc:light:index"]).hi == MAX_INDEXED_LIGHTS - 1


def test_sample_count_domains_agree_with_the_renderer_limit():
    from qcusd.vocabulary import MAX_SAMPLES

    for name in ("qc:render:shadowSamples", "qc:render:aoSamples", "qc:render:spp"):
        d = domains.parse(domains.QC_DOMAINS[name])
        assert (d.lo, d.hi) == (1, MAX_SAMPLES) and not d.lo_open and not d.hi_open
