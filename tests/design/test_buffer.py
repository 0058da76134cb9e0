"""Filter semantics of the online dataset (Algorithm 1)."""

import numpy as np

from diffusebot_cli.design.buffer import Buffer


def make(scores):
    pts = np.arange(len(scores), dtype=np.float32)[:, None, None] * np.ones((1, 4, 3), np.float32)
    return Buffer.empty(4).add(pts, np.asarray(scores, np.float32))


def test_filter_keeps_newest_plus_top_k():
    buf = make([9.0, 1.0, 8.0, 2.0, 3.0, 4.0])  # arrival order 0..5
    out = buf.filter(capacity=3, top_k=2)
    # newest three are arrivals 3, 4, 5; the two best are arrivals 0 (9.0) and 2 (8.0)
    assert out.order.tolist() == [0, 2, 3, 4, 5]
    assert out.scores.tolist() == [9.0, 8.0, 2.0, 3.0, 4.0]
    np.testing.assert_array_equal(out.points[:, 0, 0], [0, 2, 3, 4, 5])


def test_filter_respects_capacity_when_best_are_newest():
    buf = make([1.0, 2.0, 3.0, 4.0, 5.0])
    out = buf.filter(capacity=3, top_k=2)
    assert out.order.tolist() == [2, 3, 4] and len(out) == 3


def test_add_continues_the_order_after_filter():
    buf = make([5.0, 1.0, 1.0]).filter(capacity=1, top_k=1)
    assert buf.order.tolist() == [0, 2]
    buf = buf.add(np.zeros((2, 4, 3), np.float32), np.array([0.5, 0.7], np.float32))
    assert buf.order.tolist() == [0, 2, 3, 4]
    assert len(buf.filter(capacity=2, top_k=1)) == 3
