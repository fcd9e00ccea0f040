"""The sums that reach the run tables add in order on every Python version (3.12's sum() is
compensated; 3.11's, which made the committed tables, is not)."""

from __future__ import annotations

import random

from bullet_scene.plain_sum import plain_sum


def test_plain_sum_adds_in_order_without_compensation() -> None:
    assert plain_sum([1e16, 1.0, -1e16]) == 0.0  # compensated: 1.0
    assert plain_sum([0.1] * 10) == 0.9999999999999999
    assert plain_sum([], 0.0) == 0.0 and isinstance(plain_sum([], 0.0), float)
    assert plain_sum([]) == 0  # as sum(): the start, here the int 0


def test_plain_sum_is_a_left_fold() -> None:
    rng = random.Random(3)
    for _ in range(200):
        xs = [rng.uniform(-1, 1) * 10 ** rng.randint(-8, 8) for _ in range(rng.randint(1, 9))]
        acc = 0.0
        for x in xs:
            acc += x
        assert plain_sum(xs, 0.0) == acc
