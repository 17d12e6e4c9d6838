"""The rate passes' lists filtered by each pair's support (sph.axisymmetric.support_lists).

The references are brute force: every pair (real and mirror) within ``2 h_ij`` found by
comparing all pairs, and the rate passes over the unfiltered Verlet lists, which must give the
same bits (the filtered lists keep the same pairs in the same order).
"""

import numpy as np
import pytest

from sph import SPHParameters
from sph.axisymmetric import AxisymmetricDropletSolver, compute_segment_contact, flat_wall_line
from sph.axisymmetric.equations import continuity_rates_into, momentum_rates_into
from sph.axisymmetric.support_lists import SupportLists
from sph.equations import pressures_into
from sph.nnps import VerletLists

from .conftest import C0_M_S, NU_M2_S, R0_M, RHO_KG_M3, U0_M_S

pytestmark = pytest.mark.serial  # the droplet is numba only: no MPI in it


def _pairs_within_support(x, h):
    """{(i, j)} with the real or the mirror pair within 2 h_ij, i != j (all pairs compared)."""
    r, z = x[:, 0], x[:, 2]
    hij = 0.5 * (h[:, None] + h[None, :])
    real = (r[:, None] - r[None, :]) ** 2 + (z[:, None] - z[None, :]) ** 2 < 4.0 * hij**2
    mirror = (r[:, None] + r[None, :]) ** 2 + (z[:, None] - z[None, :]) ** 2 < 4.0 * hij**2
    both = real | mirror
    np.fill_diagonal(both, False)
    return {(int(i), int(j)) for i, j in zip(*np.nonzero(both), strict=True)}


def _listed(nbr, count):
    return {(i, int(j)) for i in range(count.size) for j in nbr[i, : count[i]]}


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_filtered_lists_hold_every_pair_within_its_support_while_valid(seed):
    # Rings near the axis with smoothing lengths from 0.3 to 1 h_max, then moved and their h
    # grown by random amounts: at every step the lists hold every pair within 2 h_ij (real
    # or mirror, brute force), and the growth check refilters before one could be missed.
    rng = np.random.default_rng(seed)
    n, h_max = 300, 1.0e-4
    x = np.zeros((n, 3))
    x[:, 0] = rng.uniform(1e-6, 1.2e-3, n)
    x[:, 2] = rng.uniform(0.0, 1.2e-3, n)
    h = rng.uniform(0.3, 1.0, n) * h_max
    lists = VerletLists(n, 2.0 * h_max + 0.2 * h_max, 0.2 * h_max)
    order = lists.rebuild(x)
    x, h = x[order].copy(), h[order].copy()
    support = SupportLists(n, 0.25 * h_max)
    filterings = []
    for _ in range(40):
        nbr, count = support.lists_for(x, h, lists)
        assert _pairs_within_support(x, h) <= _listed(nbr, count)
        assert _listed(nbr, count) <= _listed(lists.nbr, lists.count)  # a subset, in order
        for i in range(n):
            full = list(lists.nbr[i, : lists.count[i]])
            kept = list(nbr[i, : count[i]])
            assert kept == [j for j in full if j in set(kept)]
        filterings.append(support.n_filterings)
        x[:, [0, 2]] += rng.normal(0.0, 0.004 * h_max, (n, 2))
        x[:, 0] = np.abs(x[:, 0])
        h = np.minimum(h * rng.uniform(0.99, 1.012, n), h_max)
        if lists.stale(x):
            break
    assert filterings[0] == 1 and 1 < filterings[-1] < len(filterings)  # refiltered, not always


def _impact_state(n_radius, steps):
    params = SPHParameters(dx_m=R0_M / n_radius, sound_speed_m_s=C0_M_S)
    s = AxisymmetricDropletSolver.from_droplet(R0_M, U0_M_S, RHO_KG_M3, NU_M2_S, params)
    wall = flat_wall_line(6.0 * R0_M, s.dx_m)

    def contact(x, v):
        res = compute_segment_contact(x, v, s.mass_kg, wall, None, s.contact_law,
                                      s.reference_mass_kg)  # fmt: skip
        return res.particle_force_N

    for _ in range(steps):
        s.step(s.compute_dt(), contact)
    return s


@pytest.mark.parametrize("steps", [0, 1500])
def test_the_rates_over_the_filtered_lists_are_those_over_the_verlet_lists(steps):
    # A droplet at rest on the wall's first contact (0 steps) and spread into a lamella (1500
    # steps at R0/12, 0.9 ms): both passes over the support lists and over the Verlet lists
    # give the same bits.
    s = _impact_state(12, steps)
    s._ensure_neighbours()
    s._update_smoothing_lengths()
    nbr, count = s._support.lists_for(s.x_m, s.h_i_m, s._lists)
    assert count.sum() < s._lists.count.sum() or steps == 0
    p = np.empty(s.n_particles)
    pressures_into(s.rho_kg_m3, s.rho0_kg_m3, s.c0_m_s, p)
    out = []
    for lists in ((nbr, count), (s._lists.nbr, s._lists.count)):
        drho, acc = np.empty(s.n_particles), np.empty((s.n_particles, 3))
        args = (s.x_m, s.v_m_s, s.rho_kg_m3)
        continuity_rates_into(*args, s.mass_kg, *lists, s.h_i_m, s._axi, drho)
        momentum_rates_into(*args, p, s.mass_kg, *lists, s.h_i_m, s._axi, acc)
        out.append((drho, acc))
    assert np.array_equal(out[0][0], out[1][0])
    assert np.array_equal(out[0][1], out[1][1])
    assert s.n_support_filterings >= (1 if steps == 0 else 10)


def test_a_restored_state_is_filtered_again():
    s = _impact_state(8, 50)
    saved = s.checkpoint_state()
    before = s.n_support_filterings
    s.restore_state(saved)
    s._update_smoothing_lengths()
    s._support.lists_for(s.x_m, s.h_i_m, s._lists)
    assert s.n_support_filterings == before + 1
    with pytest.raises(ValueError, match="skin"):
        SupportLists(10, 0.0)
