"""The contact and the sub-cycled coupling fill buffers instead of allocating arrays.

The house rule is that a time loop allocates nothing: a contact evaluation fills the
:class:`sph.contact.ContactResult` it is given (``out``), and a coupling step returns the
same impulse and force arrays every call. Measured with :mod:`tracemalloc`, which sees every
array numpy allocates (not numba's own, which the compiled kernels no longer make either):
the largest memory in use during a call, above what was in use before it, against one
array of the droplet's size. Without the buffers a contact made four per-particle arrays and
the nodal forces (a ring droplet's step: about 7 x 24 N bytes) and the 3D coupling re-binned
its face into new arrays every step (354 KB for the 48 x 48 face below); with them the peak
is a few hundred bytes of Python objects (432 B measured for a ring contact, 2.9 KB for a 3D
one, whose argument structs are rebuilt per call), a whole coupling step 2.6-5.5 KB (ring) and
4.4-5.4 KB (3D). The bounds are below the arrays the old code made and above what the
Python objects take: for a contact one float per particle (7.2 KB for the R0/24 ring droplet,
17 KB for the 3D R0/8 one), for a coupling step two (14.5 KB for the rings: any (N, 2) or
(N, 3) array, or two (N,) arrays, would exceed it; 2.6 times the largest step measured).
"""

import tracemalloc

import numpy as np
import pytest

from sph import DropletSolver, SPHParameters, SurfaceCoupling
from sph.axisymmetric.contact import compute_segment_contact, flat_wall_line
from sph.axisymmetric.coupling import SegmentCoupling
from sph.axisymmetric.solver import AxisymmetricDropletSolver
from sph.contact import (
    ContactResult,
    QuadBinner,
    build_quad_bins,
    compute_contact,
    flat_quad_grid,
)

pytestmark = pytest.mark.serial  # no MPI in it

R0_M = 1.5e-3
FLUID = (2.0, 815.546, 1e-6)  # U0 [m/s], rho [kg/m^3], nu [m^2/s] of case 1


def _peak_bytes(call, repeats=3):
    """The largest peak of traced memory above the start over ``repeats`` calls (the first
    ones after a warm-up call, which compiles and sizes the buffers)."""
    call()
    tracemalloc.start()
    try:
        peaks = []
        for _ in range(repeats):
            tracemalloc.reset_peak()
            start = tracemalloc.get_traced_memory()[0]
            call()
            peaks.append(tracemalloc.get_traced_memory()[1] - start)
        return max(peaks)
    finally:
        tracemalloc.stop()


def _ring_on_wall():
    s = AxisymmetricDropletSolver.from_droplet(R0_M, *FLUID, SPHParameters(dx_m=R0_M / 24))
    line = flat_wall_line(6 * R0_M, s.dx_m)
    s.x_m[:, 2] += s.dx_m  # the lowest rings (at z = -dx) moved onto the wall z = 0
    return s, line


def _droplet_on_face():
    s = DropletSolver.from_droplet(R0_M, *FLUID, SPHParameters(dx_m=R0_M / 8))
    X, quads = flat_quad_grid(3 * R0_M, s.dx_m)
    s.x_m[:, 2] += s.dx_m  # the lowest particles (at z = -dx) moved onto the face
    return s, X, quads


@pytest.mark.parametrize("geometry", ["axisymmetric", "3d"])
def test_contact_fills_the_result_it_is_given(geometry):
    if geometry == "axisymmetric":
        s, line = _ring_on_wall()
        v_line = np.zeros_like(line)

        def contact(out=None):
            return compute_segment_contact(
                s.x_m, s.v_m_s, s.mass_kg, line, v_line, s.contact_law, s.reference_mass_kg, out
            )

        n_nodes = line.shape[0]
    else:
        s, X, quads = _droplet_on_face()
        V = np.zeros_like(X)

        def contact(out=None):
            return compute_contact(s.x_m, s.v_m_s, X, V, quads, s.contact_law, None, out)

        n_nodes = X.shape[0]
    fresh = contact()
    assert fresh.n_active >= 4  # a real contact (the bottom of the droplet: 5 rings, 24 particles)
    out = ContactResult.empty(s.n_particles, n_nodes)
    out.particle_force_N[:] = np.nan  # stale values must all be overwritten
    out.nodal_force_N[:] = np.nan
    assert contact(out) is out
    for name in ("particle_force_N", "nodal_force_N", "total_force_N", "quad_index", "gap_m"):
        assert np.array_equal(getattr(out, name), getattr(fresh, name), equal_nan=True), name
    assert np.array_equal(out.xi_eta, fresh.xi_eta, equal_nan=True)
    assert (out.n_active, out.max_penetration_m, out.max_overlap_m) == (
        fresh.n_active,
        fresh.max_penetration_m,
        fresh.max_overlap_m,
    )
    # the 3D contact builds its quad bins when none are given: pass them for the measurement
    if geometry == "3d":
        law = s.contact_law
        bins = build_quad_bins(X, quads, max(law.distance_m, law.search_depth_m))

        def contact(out=None):  # noqa: F811  (the same contact with its bins)
            return compute_contact(s.x_m, s.v_m_s, X, V, quads, s.contact_law, bins, out)

    assert _peak_bytes(lambda: contact(out)) < 8 * s.n_particles  # one float per particle
    with pytest.raises(ValueError, match="sizes"):
        contact(ContactResult.empty(s.n_particles + 1, n_nodes))


def _coupling(geometry, substepping):
    """A coupling of the droplet resting on a flat face and the face's nodes (n, 3)."""
    if geometry == "axisymmetric":
        s, line = _ring_on_wall()
        X = np.column_stack([line[:, 0], np.zeros(line.shape[0]), line[:, 1]])
        return SegmentCoupling(s, substepping=substepping), X
    s, X, quads = _droplet_on_face()
    return SurfaceCoupling(s, quads, substepping=substepping), X


@pytest.mark.parametrize("substepping", ["aligned", "straddling"])
@pytest.mark.parametrize("geometry", ["axisymmetric", "3d"])
def test_a_coupling_step_allocates_no_arrays(geometry, substepping):
    coupling, X = _coupling(geometry, substepping)
    s = coupling.solver
    dt_s = 1e-6  # about two droplet steps
    first = coupling.advance(dt_s, X, X)
    second = coupling.advance(dt_s, X, X)
    for name in ("nodal_impulse_N_s", "mean_nodal_force_N", "pending_impulse_N_s"):
        assert getattr(second, name) is getattr(first, name), name
    assert second.nodal_impulse_N_s[:, 2].sum() > 0.0  # the droplet presses on the face
    # per call, those without a Verlet rebuild (a rebuild sorts the particles into cells:
    # it allocates, as a build does, every few calls here)
    tracemalloc.start()
    try:
        peaks = []
        for _ in range(12):
            builds = s.n_neighbour_builds
            tracemalloc.reset_peak()
            start = tracemalloc.get_traced_memory()[0]
            coupling.advance(dt_s, X, X)
            if s.n_neighbour_builds == builds:
                peaks.append(tracemalloc.get_traced_memory()[1] - start)
    finally:
        tracemalloc.stop()
    assert len(peaks) >= 6
    assert max(peaks) < 16 * s.n_particles


def test_the_binner_refills_the_bins_of_a_fresh_build():
    """A face re-binned into the same buffers at three positions gives the bins a fresh
    :func:`build_quad_bins` gives, array for array; the last one (a rough face, small bins:
    576 -> 3,055 entries, 100 -> 576 bins) makes both buffers grow."""
    rng = np.random.default_rng(7)
    X, quads = flat_quad_grid(1e-3, 1e-3 / 6)
    binner = QuadBinner(quads)
    for amplitude_m, cell_m in ((0.0, None), (5e-5, None), (3e-4, 6e-5)):
        Xa = X.copy()
        Xa[:, 2] += amplitude_m * rng.uniform(-1.0, 1.0, X.shape[0])
        got = binner.bins(Xa, 2e-5, cell_m)
        fresh = build_quad_bins(Xa, quads, 2e-5, cell_m)
        assert got.cell_size_m == fresh.cell_size_m
        for name in ("origin_m", "dims", "bin_start", "bin_quads", "quad_lo_m", "quad_hi_m"):
            assert np.array_equal(getattr(got, name), getattr(fresh, name)), name
    assert got.bin_quads.size == 3055  # (the grown case)
