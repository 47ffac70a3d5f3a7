# Copyright 2026 shaftbeam_ros contributors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""Command sequences: values against hand-computed closed forms, rates by differences."""

import math

from hypothesis import given, settings, strategies as st
import pytest

from shaftbeam_ros.control.trajectory import Trajectory

YAML = """
initial: 0.1
segments:
  - {type: step, at: 0.5, to: 1.5}
  - {type: ramp, at: 1.0, duration: 2.0, to: 0.5}
  - {type: smooth, at: 4.0, duration: 1.0, to: 1.5}
  - {type: points, at: 6.0, times: [0.0, 0.5, 1.5], values: [1.0, 2.0, 0.0]}
  - {type: sine, at: 8.0, duration: 1.0, amplitude: 0.2, frequency: 2.0}
"""


def test_values_match_closed_forms():
    tr = Trajectory.from_yaml(YAML)
    assert tr(0.0) == 0.1 and tr(0.49) == 0.1
    assert tr(0.5) == 1.5 and tr(0.9) == 1.5
    assert tr(2.0) == pytest.approx(1.5 + (0.5 - 1.5) * 0.5)
    assert tr(3.5) == 0.5
    x = 0.3
    assert tr(4.3) == pytest.approx(0.5 + 1.0 * (10 * x ** 3 - 15 * x ** 4 + 6 * x ** 5))
    assert tr(6.25) == pytest.approx(1.5)       # halfway 1.0 -> 2.0
    assert tr(7.0) == pytest.approx(1.0)        # 2.0 -> 0.0 over 1 s, at 0.5 s
    assert tr(7.6) == 0.0
    assert tr(8.1) == pytest.approx(0.2 * math.sin(2 * math.pi * 2 * 0.1))
    assert tr(9.5) == 0.0
    assert tr.end_time == 9.0


def test_round_trip_and_step_helper():
    tr = Trajectory.from_yaml(YAML)
    again = Trajectory.from_mapping(tr.as_mapping())
    for t in (0.0, 0.7, 2.2, 4.5, 6.7, 8.3, 10.0):
        assert again.evaluate(t) == tr.evaluate(t)
    st_ = Trajectory.step(math.pi / 2)
    assert st_(0.0) == math.pi / 2 and st_.end_time == 0.0


@settings(max_examples=40, deadline=None)
@given(t=st.floats(0.0, 9.9))
def test_rates_are_derivatives(t):
    tr = Trajectory.from_yaml(YAML)
    h = 1e-6
    knots = (0.5, 1.0, 3.0, 4.0, 5.0, 6.0, 6.5, 7.5, 8.0, 9.0)
    if any(abs(t - k) < 2 * h for k in knots):
        return
    num = (tr(t + h) - tr(t - h)) / (2 * h)
    assert tr.evaluate(t)[1] == pytest.approx(num, rel=1e-5, abs=1e-5)


@pytest.mark.parametrize('bad', [
    '{segments: [{type: jump, at: 0, to: 1}]}',
    '{segments: [{type: ramp, at: 0, to: 1}]}',
    '{segments: [{type: ramp, at: 0, duration: -1, to: 1}]}',
    '{segments: [{type: ramp, at: 0, duration: 2, to: 1}, {type: step, at: 1, to: 0}]}',
    '{segments: [{type: points, at: 0, times: [0, 0], values: [1, 2]}]}',
    '{segments: [{type: step, at: 0, to: .nan}]}',
    '{segments: [{type: step, at: 0, to: 1, speed: 3}]}',
    '!!python/object/apply:os.system ["true"]',
])
def test_invalid_sequences_are_rejected(bad):
    with pytest.raises(Exception) as info:
        Trajectory.from_yaml(bad)
    assert info.type.__name__ in ('ValueError', 'ConstructorError')


def test_any_time_gives_a_finite_value_or_value_error():
    tr = Trajectory.from_yaml(YAML)
    for t in (math.inf, 1e308, 8.98846567431158e305):
        assert tr.evaluate(t) == (0.0, 0.0)              # after the last segment (sine)
    for t in (-math.inf, -1e308, -5e-324, 5e-324, 2.2250738585072e-309, 0.0):
        assert tr.evaluate(t) == (0.1, 0.0)              # before the step at 0.5 s
    for bad in (math.nan, 'abc', None):
        with pytest.raises(ValueError):
            tr.evaluate(bad)
    assert tr.evaluate(2.0) == pytest.approx((1.0, -0.5))  # no state: unaffected
