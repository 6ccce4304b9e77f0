"""How the entry points set their processes up: the Fast DDS profile, malloc's thresholds."""

import xml.etree.ElementTree as ElementTree

import pytest
from fivebfive_planner.ros import dds_profile, node_main
from fivebfive_planner.ros.allocator import keep_freed_memory
from fivebfive_planner.ros.dds_profile import (
    PROFILES_VARIABLE,
    dds_profile_path,
    select_dds_profile,
)

NAMESPACE = {'dds': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def test_reliable_writers_send_a_heartbeat_every_50_ms():
    root = ElementTree.parse(dds_profile_path()).getroot()
    (writer,) = root.findall('dds:profiles/dds:data_writer', NAMESPACE)
    assert writer.get('is_default_profile') == 'true'
    period = writer.find('dds:times/dds:heartbeatPeriod', NAMESPACE)
    seconds = int(period.find('dds:sec', NAMESPACE).text)
    nanoseconds = int(period.find('dds:nanosec', NAMESPACE).text)
    assert seconds + nanoseconds * 1e-9 == pytest.approx(0.05)


def test_the_profile_is_selected_unless_one_is_named():
    environ = {}
    assert select_dds_profile(environ) == str(dds_profile_path())
    assert environ == {PROFILES_VARIABLE: str(dds_profile_path())}
    mine = {PROFILES_VARIABLE: '/etc/my_profiles.xml'}
    assert select_dds_profile(mine) == '/etc/my_profiles.xml'
    assert mine == {PROFILES_VARIABLE: '/etc/my_profiles.xml'}


def test_the_entry_point_selects_it_before_rclpy_starts(monkeypatch):
    monkeypatch.delenv(PROFILES_VARIABLE, raising=False)
    seen = []

    class Stop(Exception):
        pass

    def init(**_):
        seen.append(dds_profile.os.environ.get(PROFILES_VARIABLE))
        raise Stop

    monkeypatch.setattr(node_main.rclpy, 'init', init)
    with pytest.raises(Stop):
        node_main.spin_node(lambda: None, 'test')
    assert seen == [str(dds_profile_path())]


def test_the_suite_runs_with_it():
    assert dds_profile.os.environ[PROFILES_VARIABLE] == str(dds_profile_path())


def test_the_entry_point_keeps_freed_memory(monkeypatch):
    calls = []

    monkeypatch.setattr(node_main, 'keep_freed_memory', lambda: calls.append('malloc'))
    monkeypatch.setattr(node_main.rclpy, 'init', lambda **_: (calls.append('init'), 1 / 0))
    with pytest.raises(ZeroDivisionError):
        node_main.spin_node(lambda: None, 'test')
    assert calls == ['malloc', 'init']


def test_glibc_takes_the_thresholds():
    assert keep_freed_memory()  # this project runs on glibc (Linux, python:3.11 images)


def test_prepare_process_selects_the_profile_and_keeps_freed_memory(monkeypatch):
    calls = []
    monkeypatch.setattr(node_main, 'select_dds_profile', lambda: calls.append('profile'))
    monkeypatch.setattr(node_main, 'keep_freed_memory', lambda: calls.append('malloc'))
    node_main.prepare_process()
    assert calls == ['profile', 'malloc']
