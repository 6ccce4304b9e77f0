"""The bridge's settings from its parameters, without ROS: the default time base."""

import pytest
from fivebfive_sim_bridge.bridge_settings import (
    BRIDGE_PARAMETERS,
    CLOCK_AUTO,
    settings_from_parameters,
)
from rclpy.exceptions import InvalidParameterValueException

DEFAULTS = {spec.name: spec.default for spec in BRIDGE_PARAMETERS}


def settings(**values):
    return settings_from_parameters({**DEFAULTS, **values})


@pytest.mark.parametrize('factor, clock', [(1.0, False), (0.0, True), (2.0, True), (0.5, True)])
def test_by_default_a_bridge_not_in_real_time_publishes_its_clock(factor, clock):
    assert DEFAULTS['publish_clock'] == CLOCK_AUTO
    assert settings(real_time_factor=factor).publish_clock is clock


@pytest.mark.parametrize('chosen', [True, False])
def test_an_explicit_choice_stands_whatever_the_speed(chosen):
    for factor in (0.0, 1.0, 3.0):
        assert settings(real_time_factor=factor, publish_clock=chosen).publish_clock is chosen


def test_the_start_up_choice_is_kept_when_the_speed_changes():
    started = settings(real_time_factor=1.0)
    later = settings_from_parameters(
        {**DEFAULTS, 'real_time_factor': 0.0},
        robot=started.robot,
        publish_clock=started.publish_clock,
    )
    assert later.publish_clock is False and later.real_time_factor == 0.0


@pytest.mark.parametrize('bad', ['yes', 1, 'Auto', ''])
def test_anything_else_is_refused_naming_the_value(bad):
    with pytest.raises(InvalidParameterValueException, match='publish_clock'):
        settings(publish_clock=bad)
