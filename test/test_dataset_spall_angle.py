"""Where a race spall sits, drawn per record (``defect_angle_deg`` in a spec): checked before any
work; a spec without the key makes the records it made before; a record's model puts its spall
there. (The physics of a spall off the load zone: ``test_integrator.py``.)"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from bearing_ros.dataset.plan import plan
from bearing_ros.dataset.shard import record_model
from bearing_ros.dataset.spec import SpecError, dump_spec, parse_spec
from bearing_ros.physics.bearing import get_bearing
from bearing_ros.physics.model import LOAD_ZONE_ANGLE
from conftest import spec_from

BASE = {"records": 12, "duration_s": 0.2, "fs_hz": 12000, "seed": 5, "bearing": "6205",
        "conditions": ["normal", "outer", "inner"], "indicators": False, "rpm": [900, 1800],
        "load_n": [200, 2000], "defect_width_mm": [0.3, 0.6], "noise_rms": 0.01,
        "defect_angle_deg": [-90, 90], "shard_records": 4}
"""12 records of 0.2 s at 12 kHz, the spall's position drawn in the loaded half."""


@pytest.mark.parametrize("value, words", [
    (-200, "defect_angle_deg: must lie in [-180, 180] deg, got -200"),
    ([0, 270], "defect_angle_deg: must lie in [-180, 180] deg, got 270"),
    ([90, -90], "defect_angle_deg: empty range [90, -90]"),
    ({"choice": [0, "left"]}, "defect_angle_deg: expected a number, got 'left'"),
])
def test_a_bad_angle_is_refused_in_one_line(value, words) -> None:
    with pytest.raises(SpecError) as err:
        spec_from(BASE, defect_angle_deg=value)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_negative_values_stay_refused_where_the_range_is_not_signed() -> None:
    with pytest.raises(SpecError, match="load_n: must be non-negative, got -5"):
        spec_from(BASE, load_n=-5)


def test_without_the_key_the_records_are_those_of_before() -> None:
    """The angle's variate comes after every other: leaving the key out changes nothing of the
    other draws, nor the fingerprint of a spec without it."""
    plain = spec_from(BASE, defect_angle_deg=None)
    drawn = spec_from(BASE)
    a, b = plan(plain), plan(drawn)
    assert np.all(a.values["defect_angle_deg"] == 0.0)
    assert "defect_angle_deg" not in plain.canonical()["draws"]
    assert np.array_equal(a.seed, b.seed)
    for q, v in a.values.items():
        if q != "defect_angle_deg":
            assert np.array_equal(v, b.values[q]), q
    angles = b.values["defect_angle_deg"]
    assert angles.min() >= -90 and angles.max() <= 90 and np.unique(angles).size == angles.size
    assert plain.fingerprint() != drawn.fingerprint()
    assert parse_spec(yaml.safe_load(dump_spec(drawn))).fingerprint() == drawn.fingerprint()


def test_a_records_model_puts_its_spall_at_its_angle() -> None:
    p = plan(spec_from(BASE))
    r = next(k for k in range(len(p)) if p.condition[k] == "outer")
    values = {q: float(v[r]) for q, v in p.values.items()}
    model = record_model(get_bearing("6205"), "outer", values)
    assert model.defect_angle == LOAD_ZONE_ANGLE + math.radians(values["defect_angle_deg"])
    assert model.operating.defect_angle_deg == values["defect_angle_deg"]
