"""The composed process's deliveries between its nodes (uwv_ros.node._Direct): in the order
published, each callback run to its end before the next (a callback that publishes only adds
to the queue), and nothing left to run after a callback fails."""

from __future__ import annotations

import pytest

from uwv_ros.node import _Direct


def test_deliveries_come_in_the_order_published_and_never_inside_another_callback():
    direct = _Direct()
    seen: list[tuple[str, str]] = []
    depth = [0]

    def reader(name, then=None):
        def cb(msg):
            depth[0] += 1
            assert depth[0] == 1, 'a callback ran inside another'
            seen.append((name, msg))
            if then is not None:
                then(f'{msg}>{name}')  # publishes from inside its callback
            depth[0] -= 1
        return cb

    to_c = direct.tap([reader('c')])
    to_ab = direct.tap([reader('a', then=to_c), reader('b')])
    to_ab('m1')
    to_ab('m2')
    assert seen == [] and len(direct.queue) == 4  # nothing runs before the drain
    direct.drain()
    # FIFO: m1 to a and b, m2 to a and b, then what a published for each, in that order
    assert seen == [('a', 'm1'), ('b', 'm1'), ('a', 'm2'), ('b', 'm2'), ('c', 'm1>a'), ('c', 'm2>a')]
    assert not direct.queue and not direct.busy


def test_a_drain_called_from_inside_a_callback_returns_at_once():
    direct = _Direct()
    order = []
    to_b = direct.tap([lambda m: order.append(('b', m))])

    def a(msg):
        to_b(msg)
        direct.drain()  # as pulsing does after the callback of a delivered input
        order.append(('a done', msg))

    direct.tap([a])('x')
    direct.drain()
    assert order == [('a done', 'x'), ('b', 'x')]


def test_a_callback_that_fails_leaves_nothing_queued():
    direct = _Direct()
    ran = []

    def bad(_msg):
        raise RuntimeError('a node crashed')

    direct.tap([bad, ran.append])('m')
    with pytest.raises(RuntimeError, match='a node crashed'):
        direct.drain()
    assert ran == [] and not direct.queue and not direct.busy
