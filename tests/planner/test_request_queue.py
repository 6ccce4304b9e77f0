"""The queue between executor callbacks and the planning thread: order, gaps, bursts (no ROS)."""

import threading
import time

import pytest
from fivebfive_planner.node.request_queue import RequestQueue


def test_requests_are_numbered_in_order_of_receipt_with_their_gaps():
    queue = RequestQueue()
    assert queue.put('a', 10, 1.0) == 1
    assert queue.put('b', 20, 1.5, publication=7) == 2
    first, second = queue.take_all()
    assert (first.sequence, first.msg, first.received, first.gap) == (1, 'a', 10, float('inf'))
    assert (second.sequence, second.publication, second.gap) == (2, 7, 0.5)
    assert queue.take_all() == [] and queue.received == 2


@pytest.mark.parametrize('delay, expected', [(0.0, True), (0.2, False)])
def test_followed_within_tells_a_burst_s_next_request_from_a_later_one(delay, expected):
    queue = RequestQueue()
    queue.put('first', 0, time.perf_counter())
    (first,) = queue.take_all()
    time.sleep(delay)
    queue.put('next', 0, time.perf_counter())
    assert queue.followed_within(first.perf, 0.1) is expected


def test_followed_within_waits_for_the_gap_to_pass():
    queue = RequestQueue()
    received = time.perf_counter()
    sender = threading.Timer(0.05, lambda: queue.put('next', 0, time.perf_counter()))
    sender.start()
    try:
        assert queue.followed_within(received, 0.5)  # woken by the put, well before 0.5 s
        assert time.perf_counter() - received < 0.5
    finally:
        sender.join()
    started = time.perf_counter()
    assert not RequestQueue().followed_within(started, 0.05)  # nothing came: waited the gap
    assert time.perf_counter() - started >= 0.04


def test_a_closed_queue_wakes_its_consumer():
    queue = RequestQueue()
    closer = threading.Timer(0.05, queue.close)
    closer.start()
    try:
        assert queue.wait_for_requests() is False
        assert queue.closed and not queue.followed_within(time.perf_counter(), 1.0)
    finally:
        closer.join()
