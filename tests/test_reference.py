"""The design-key reference is what the validators check, and the committed one is up to date."""

from __future__ import annotations

import copy
import json
import math

import jsonschema
import pytest
import yaml

from conftest import CAMPAIGNS, ROOT
from ricecal.calibrate.spec import parse_campaign
from ricecal.diagnose.spec import parse_diagnose
from ricecal.diagnose.synth import parse_synth
from ricecal.errors import ConfigError
from ricecal.model.design import design_from_mapping
from ricecal.reference import (MEANING, _example_design, design_keys, design_schema, reference_markdown,
                               trace_design_keys)

TRACE = trace_design_keys()
KEYS = design_keys(TRACE)
DOCS = ROOT / "docs"


def test_committed_reference_is_generated_from_the_validators():
    assert (DOCS / "reference.md").read_text(encoding="utf-8") == reference_markdown(KEYS) + "\n", \
        "docs/reference.md is stale: run `ricecal reference`"
    assert json.loads((DOCS / "design.schema.json").read_text(encoding="utf-8")) == \
        json.loads(json.dumps(design_schema(TRACE))), "docs/design.schema.json is stale: run `ricecal reference`"


def test_every_key_has_a_meaning_and_every_meaning_a_key():
    assert sorted(set(KEYS) - set(MEANING)) == [], "keys the validators check with no meaning in MEANING"
    assert sorted(set(MEANING) - set(KEYS)) == [], "MEANING names keys no validator checks"


def test_every_allowed_key_is_documented():
    factor_maps = [k for k, v in TRACE.keys.items() if v.kind == "factors"]
    for section, allowed in TRACE.sections.items():
        if section.startswith("runs[") or any(section == m or section.startswith(m + ".") for m in factor_maps):
            continue
        for a in allowed:
            key = f"{section}.{a}" if section else a
            assert key in KEYS, f"{key} is accepted by its validator but not in the reference"


def _load(data):
    """Every validator the reference traces, on one design mapping."""
    d = design_from_mapping(data, "t.yaml", base_dir=CAMPAIGNS)
    parse_campaign(d.extra["campaign"], d.source, len(d.seeds))
    parse_synth(d.extra["synth"], d.source)
    parse_diagnose(d.extra["diagnose"], d.source, 2)


def _set(data, key, value):
    node = data
    *path, leaf = key.split(".")
    for p in path:
        if not isinstance(node.get(p), dict):
            node[p] = {}
        node = node[p]
    node[leaf] = value


def _outside(info):
    """Values just outside the documented range (none on an unbounded side)."""
    step = (lambda x: 1) if info.kind == "integer" else (lambda x: max(1e-6, abs(x) * 1e-6))
    out = []
    if math.isfinite(info.lo):
        out.append(info.lo if info.open_lo else info.lo - step(info.lo))
    if math.isfinite(info.hi):
        out.append(info.hi if info.open_hi else info.hi + step(info.hi))
    return [int(v) if info.kind == "integer" else v for v in out]


BOUNDED = sorted(k for k, v in KEYS.items() if v.kind in ("number", "integer") and not v.note.startswith("from ")
                 and (math.isfinite(v.lo) or math.isfinite(v.hi)))


@pytest.mark.parametrize("key", BOUNDED)
def test_a_value_just_outside_the_documented_range_is_refused_naming_the_key(key):
    base, _ = _example_design()
    for bad in _outside(KEYS[key]):
        data = copy.deepcopy(base)
        _set(data, key, bad)
        with pytest.raises(ConfigError) as err:
            _load(data)
        assert key in str(err.value), (key, bad, str(err.value))


def test_schema_accepts_every_shipped_design_and_refuses_a_bad_one():
    schema = design_schema(TRACE)
    validator = jsonschema.Draft202012Validator(schema)
    for path in sorted(CAMPAIGNS.rglob("*.yaml")):
        errors = [e.message for e in validator.iter_errors(yaml.safe_load(path.read_text()))]
        assert not errors, (path.name, errors[:3])
    bad = yaml.safe_load((CAMPAIGNS / "single-hwr.yaml").read_text())
    bad["rig"]["outlet_diameter_mm"] = -1
    bad["contact"]["rolling_friction"] = "viscous"
    bad["simulaton"] = {}
    assert len(list(validator.iter_errors(bad))) == 3
