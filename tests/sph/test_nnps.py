"""Verlet lists kept between steps (sph.nnps.VerletLists): builds, order, exact staleness."""

from __future__ import annotations

import numpy as np
import pytest

from sph.nnps import VerletLists, brute_force_neighbours

# serial: no MPI in it; on 2 ranks every rank would run the same thing
pytestmark = pytest.mark.serial

R_INT, SKIN = 1.0, 0.3  # interaction radius (2h) and skin, in units of the spacing


def _points(seed: int, n: int = 1500) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0.0, 9.0, size=(n, 3))


def _built(x: np.ndarray) -> tuple[VerletLists, np.ndarray]:
    lists = VerletLists(x.shape[0], R_INT + SKIN, SKIN, capacity=8)
    order = lists.rebuild(x)
    return lists, np.ascontiguousarray(x[order])


def _missing(lists: VerletLists, x: np.ndarray) -> int:
    """Pairs closer than R_INT now that are not in the lists (brute force)."""
    true = brute_force_neighbours(x, R_INT)
    return sum(
        np.setdiff1d(true[k], lists.nbr[k, : lists.count[k]]).size for k in range(x.shape[0])
    )


@pytest.mark.parametrize("seed", [0, 1])
def test_rebuild_orders_points_by_cell_and_lists_every_pair(seed):
    x = _points(seed)
    lists, xs = _built(x)
    assert lists.nbr.shape[1] >= lists.count.max()  # the capacity grew from 8
    ref = brute_force_neighbours(xs, R_INT + SKIN)
    for k in range(xs.shape[0]):
        assert np.array_equal(np.sort(lists.nbr[k, : lists.count[k]]), ref[k])
    assert not lists.stale(xs)


@pytest.mark.parametrize("spare", [-1, 0, 1])
def test_a_list_as_long_as_the_capacity_is_rebuilt_complete(spare):
    """The build parks rejected candidates in the slot after a list's last entry, so a list
    that exactly fills its capacity must not be accepted (its last entry would be a
    candidate's): capacities one below, equal to and one above the longest list."""
    x = _points(2)
    longest = int(_built(x)[0].count.max())
    lists = VerletLists(x.shape[0], R_INT + SKIN, SKIN, capacity=longest + spare)
    xs = np.ascontiguousarray(x[lists.rebuild(x)])
    assert lists.count.max() < lists.nbr.shape[1]
    ref = brute_force_neighbours(xs, R_INT + SKIN)
    for k in range(xs.shape[0]):
        assert np.array_equal(np.sort(lists.nbr[k, : lists.count[k]]), ref[k])


@pytest.mark.parametrize("seed", range(6))
def test_lists_are_never_stale_while_a_pair_is_missing(seed):
    """The exact criterion: whenever stale() says the lists are good, brute force finds no
    missing pair. The scenarios move every point a little (below skin/2: no check needed),
    a few points far (the fast-point check decides) or a coherent block of points far (fast
    points whose neighbourhood barely changed, which the check keeps)."""
    rng = np.random.default_rng(100 + seed)
    lists, x0 = _built(_points(seed))
    outcomes = []
    for scenario in ("small", "few-far", "block"):
        x = x0 + rng.uniform(-0.08, 0.08, size=x0.shape)  # |d| < 0.14 < skin / 2
        if scenario == "few-far":
            idx = rng.choice(x.shape[0], 5, replace=False)
            x[idx] += rng.uniform(-1.5, 1.5, size=(5, 3))
        elif scenario == "block":
            block = np.flatnonzero(x0[:, 0] < 2.0)
            x[block, 1] += 0.8  # slides along y: new pairs across x = 2 appear
        stale = lists.stale(x)
        if not stale:
            assert _missing(lists, x) == 0, scenario
        outcomes.append(stale)
    assert outcomes[0] is False  # small motions never need a rebuild


def test_a_coherently_moving_block_keeps_its_lists():
    """Points far from the others that all move together by more than the skin: every point
    is fast, their relative positions are unchanged, so no pair is missing and stale() must
    not force a rebuild (the case of the spreading lamella)."""
    x = _points(3, 1200)
    x[:100] += 20.0  # a separate cluster
    lists, xs = _built(x)
    moved = xs.copy()
    cluster = np.flatnonzero(xs[:, 0] > 15.0)
    assert 0 < cluster.size <= 0.1 * xs.shape[0]  # within MAX_FAST_FRACTION
    moved[cluster] += np.array([0.0, 0.0, 3.0 * SKIN])
    assert not lists.stale(moved)
    assert _missing(lists, moved) == 0


def test_a_point_crossing_into_a_neighbourhood_is_caught():
    x = _points(4, 1200)
    lists, xs = _built(x)
    moved = xs.copy()
    # put point 0 right next to a point it was far from
    far = int(np.argmax(np.linalg.norm(xs - xs[0], axis=1)))
    moved[0] = xs[far] + np.array([0.1, 0.0, 0.0])
    assert _missing(lists, moved) > 0
    assert lists.stale(moved)
