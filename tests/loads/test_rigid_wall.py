"""The rigid-wall pressure table: its ring projection, its file, its scaling, its run."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from ancm_fenicsx.io.results import trapezoid
from ancm_fenicsx.loads.rigid_wall import RingProjection, write_rigid_wall_table
from ancm_fenicsx.loads.table import rigid_wall_load
from sph import flat_quad_grid

DROPLET = SimpleNamespace(
    radius_m=1.5e-3, speed_m_s=2.0, density_kg_m3=815.546, kinematic_viscosity_m2_s=1e-6
)


def _wall(spacing_m=62.5e-6, half_m=3e-3):
    X, _ = flat_quad_grid(half_m, spacing_m, 0.0)
    return X[:, :2]


@pytest.mark.serial
@pytest.mark.parametrize("ring_width_m", [31.25e-6, 62.5e-6, 100e-6])
def test_the_rings_carry_exactly_the_wall_force(ring_width_m):
    xy = _wall()
    rng = np.random.default_rng(1)
    f = rng.random(xy.shape[0]) * (np.hypot(*xy.T) < 2.5e-3)
    rings = RingProjection(xy, ring_width_m)
    # the hat functions sum to one: the ring forces add up to the nodal forces, and the
    # piecewise-linear profile p(r) = sum P_k phi_k has 2 pi int p r dr = sum_k P_k A_k
    per_ring = rings.ring_forces(f)
    assert per_ring.sum() == pytest.approx(f.sum(), rel=1e-13)
    p = per_ring / rings.area_m2
    r = np.linspace(0.0, rings.r_m[-1], 200_001)
    profile = np.interp(r, rings.r_m, p)
    assert 2 * math.pi * trapezoid(profile * r, r) == pytest.approx(f.sum(), rel=1e-6)


@pytest.mark.serial
def test_a_uniform_pressure_is_read_back_away_from_the_axis():
    s, p0 = 62.5e-6, 1.0e3
    xy = _wall(s)
    r = np.hypot(*xy.T)
    inside = r < 2.0e-3
    f = p0 * s * s * inside  # the nodal forces of a uniform pressure on the lattice
    rings = RingProjection(xy, s)
    p = rings.ring_forces(f) / rings.area_m2
    # a ring k samples the lattice's nodes in an annulus of width 2 s: its node count per
    # area converges like 1 / sqrt(k) (Gauss's circle problem); beyond k = 8 it is within 5 %
    k = np.arange(p.size)
    mid = (k >= 8) & (rings.r_m < 2.0e-3 - 2 * s)
    np.testing.assert_allclose(p[mid], p0, rtol=0.05)
    assert np.sum(p * rings.area_m2) == pytest.approx(f.sum(), rel=1e-12)


@pytest.mark.serial
def test_the_window_average_keeps_each_ring_impulse():
    xy = _wall(125e-6, 1e-3)
    rings = RingProjection(xy, 125e-6)
    rng = np.random.default_rng(2)
    f0 = rng.random(xy.shape[0])
    times = np.cumsum(rng.uniform(0.3e-6, 0.5e-6, 400))
    times -= times[0]
    for t in times:
        rings.record(t, f0 * math.sin(2e4 * t) ** 2)
    window = 5e-6
    samples = np.arange(0.5 * window, times[-1] - 0.5 * window, window)
    p = rings.pressure_Pa(samples, window)
    impulse_table = (p * rings.area_m2).sum() * window  # the samples tile the record
    exact = np.asarray(rings.impulse_N_s)
    span = np.interp(samples[-1] + window / 2, times, exact.sum(1)) - np.interp(
        samples[0] - window / 2, times, exact.sum(1)
    )
    assert impulse_table == pytest.approx(span, rel=1e-12)


def _table(tmp_path, droplet=DROPLET):
    t = np.linspace(0.0, 2e-3, 41)
    r = np.linspace(0.0, 3e-3, 31)
    p = 1e3 * np.outer(np.sqrt(t / t[-1]), np.maximum(0.0, 1 - r / 2e-3))
    return write_rigid_wall_table(tmp_path / "rw.h5", t, r, p, droplet, {"dx_m": 62.5e-6}), t, r, p


@pytest.mark.serial
def test_the_table_reads_back_for_its_own_droplet(tmp_path):
    path, t, r, p = _table(tmp_path)
    load = rigid_wall_load(path, DROPLET)
    np.testing.assert_allclose(load.t_s, t, rtol=1e-14)
    np.testing.assert_allclose(load.r_m, r, rtol=1e-14, atol=1e-18)
    np.testing.assert_allclose(load.p_Pa, p, rtol=1e-14, atol=1e-12)


@pytest.mark.serial
def test_the_table_scales_to_a_droplet_of_the_same_reynolds_number(tmp_path):
    path, t, r, p = _table(tmp_path)
    # twice the radius at half the speed: same Re, time scale R0/U0 4x, pressure scale 1/4,
    # force scale rho U0^2 R0^2 unchanged
    other = SimpleNamespace(**{**vars(DROPLET), "radius_m": 3e-3, "speed_m_s": 1.0})
    a, b = rigid_wall_load(path, DROPLET), rigid_wall_load(path, other)
    np.testing.assert_allclose(b.t_s, 4.0 * a.t_s, rtol=1e-14)
    np.testing.assert_allclose(b.r_m, 2.0 * a.r_m, rtol=1e-14)
    np.testing.assert_allclose(b.p_Pa, 0.25 * a.p_Pa, rtol=1e-14)
    ra, rb = np.linspace(0, 3e-3, 7), np.linspace(0, 6e-3, 7)
    np.testing.assert_allclose(b.pressure_Pa(rb, 4.0 * 1e-3), 0.25 * a.pressure_Pa(ra, 1e-3))


@pytest.mark.serial
def test_a_droplet_of_another_reynolds_number_is_refused(tmp_path):
    path, *_ = _table(tmp_path)
    other = SimpleNamespace(**{**vars(DROPLET), "speed_m_s": 3.0})
    with pytest.raises(ValueError, match="Re = "):
        rigid_wall_load(path, other)


class _Stop(Exception):
    pass


@pytest.mark.serial
@pytest.mark.parametrize(
    "overrides",
    [
        {},  # the defaults: the SPH solver's own but for the case files' packed droplet
        {"sph.contact_damping_ratio": 0.0, "sph.distribution": "lattice"},
        {"sph.sound_speed_m_s": 55.0, "sph.dx_m": 1e-4, "sph.contact_damping_ratio": 1.0},
    ],
)
def test_the_table_and_the_coupled_droplet_take_the_same_sph_keys(overrides, monkeypatch, tmp_path):
    import sph
    from ancm_fenicsx.config import load_case
    from ancm_fenicsx.loads.rigid_wall import make_rigid_wall_table
    from tests.conftest import REPO

    case = load_case(REPO / "cases/case1.toml", overrides)
    p = case.sph_parameters  # what the coupled droplet is built with
    s = case.sph
    assert (p.dx_m, p.sound_speed_m_s, p.distribution, p.contact_damping_ratio) == (
        s.dx_m, s.sound_speed_m_s, s.distribution, s.contact_damping_ratio,
    )  # fmt: skip
    if not overrides:
        d = case.droplet
        default = sph.SPHParameters(distribution="packed")  # dx R0/24 and c0 20 U0 derived
        assert p == default.resolve(d.radius_m, d.speed_m_s, d.density_kg_m3)
    seen = {}

    def run_rigid_wall(*args, params=None, **kwargs):
        seen["params"] = params
        raise _Stop

    monkeypatch.setattr(sph, "run_rigid_wall", run_rigid_wall)
    with pytest.raises(_Stop):
        make_rigid_wall_table(case, tmp_path / "t.h5", say=lambda *a, **k: None)
    assert seen["params"] == p


@pytest.fixture(scope="module", params=["3d", "axisymmetric"])
def coarse_table(request, tmp_path_factory):
    """The rigid-wall table of case 1's droplet at R0/8 over its first 0.6 ms, of the 3D
    droplet and of the ring droplet (``[sph] geometry``; rank 0 makes it, the SPH droplet is
    serial)."""
    import h5py
    from mpi4py import MPI

    from ancm_fenicsx.config import load_case
    from ancm_fenicsx.loads.rigid_wall import make_rigid_wall_table
    from tests.conftest import REPO, all_ranks_agree

    comm = MPI.COMM_WORLD
    folder = tmp_path_factory.mktemp("rw") if comm.rank == 0 else None
    path = comm.bcast(str(folder / "rw8.h5") if folder else None, root=0)
    overrides = ["sph.dx_m=1.875e-4", "run.end_time_s=6e-4", f"sph.geometry='{request.param}'"]
    case = load_case(REPO / "cases/case1.toml", overrides)
    with all_ranks_agree(comm):  # a failure on rank 0 fails every rank, not a hang
        if comm.rank == 0:
            make_rigid_wall_table(case, path, say=lambda *a, **k: None)
    with h5py.File(path, "r") as f:
        data = {k: f[k][()] for k in ("t_s", "r_m", "p_Pa", "wall/time_s", "wall/force_N")}
        data["attrs"] = dict(f.attrs)
    data["path"] = path
    data["geometry"] = request.param
    return data


def test_the_table_is_of_the_droplet_asked_for(coarse_table):
    a = coarse_table["attrs"]
    assert a["droplet_geometry"] == coarse_table["geometry"]
    # the ring droplet at R0/8: 8 semicircular arcs of round(pi (k - 1/2)) points, 101 rings
    n_rings = sum(round(math.pi * (k - 0.5)) for k in range(1, 9))
    if coarse_table["geometry"] == "axisymmetric":
        assert a["n_particles"] == n_rings
        assert a["hoop_term"] == "analytic"  # (the case's, the default: which ring droplet)
    else:
        assert a["n_particles"] > 10 * n_rings and "hoop_term" not in a
    # the wall impulse is the droplet's momentum lost, within the 0.6 ms: a good part of m U0
    assert 0.2 < a["wall_impulse_N_s"] / a["droplet_momentum_N_s"] < 1.0


def _table_force(d):
    """2 pi int p r dr of the piecewise-linear rings: sum_k P_k A_k."""
    r = d["r_m"]
    dr = r[1] - r[0]
    area = 2 * math.pi * r * dr
    area[0] = math.pi * dr * dr / 3
    return d["p_Pa"] @ area


@pytest.mark.serial
def test_the_table_carries_the_wall_force_history(coarse_table):
    from ancm_fenicsx.io.results import moving_average, trapezoid

    d = coarse_table
    t, f_table = d["t_s"], _table_force(d)
    tw, fw = d["wall/time_s"], d["wall/force_N"]
    # each sample is the wall force's average over the sample interval, exactly
    tau = d["attrs"]["window_s"]
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (fw[1:] + fw[:-1]) * np.diff(tw))])
    box = (np.interp(t + tau / 2, tw, cum) - np.interp(t - tau / 2, tw, cum)) / tau
    np.testing.assert_allclose(f_table, box, rtol=0, atol=1e-12 * fw.max())
    # impulse within 1 %: the linear interpolation between samples (what the FE load sees)
    # loses half a box at each end, tau/2 (F_0 + F_N); the first contact falls in box 0
    keep = tw <= t[-1]
    assert trapezoid(f_table, t) == pytest.approx(trapezoid(fw[keep], tw[keep]), rel=0.01)
    # the 0.1 ms-averaged peak within 3 %
    peak = moving_average(tw, fw, 1e-4)[keep].max()
    assert moving_average(t, f_table, 1e-4).max() == pytest.approx(peak, rel=0.03)


@pytest.mark.serial
def test_rings_beyond_the_wetted_radius_are_zero(coarse_table):
    d = coarse_table
    R0, U0 = d["attrs"]["radius_m"], d["attrs"]["speed_m_s"]
    dx, dr = d["attrs"]["dx_m"], d["attrs"]["ring_width_m"]
    # early on the footprint lies inside Wagner's wetted radius sqrt(3 R0 U0 t), with the
    # penetration advanced by one lattice layer (the cut lattice's flat bottom layer touches at
    # once) and widened by the hat functions' reach (one ring each side)
    early = d["t_s"] <= 0.3 * R0 / U0
    for t, p in zip(d["t_s"][early], d["p_Pa"][early], strict=True):
        outside = d["r_m"] > math.sqrt(3 * R0 * (U0 * t + dx)) + 2 * dr
        assert np.all(p[outside] == 0.0), t
    assert np.all(d["p_Pa"][:, -1] == 0.0)  # the table does not cut the load at its edge


def test_ancm_rw_applies_the_table_to_the_substrate(coarse_table, shared_tmp, comm):
    import h5py

    from ancm_fenicsx.config import load_case
    from ancm_fenicsx.io.results import trapezoid
    from ancm_fenicsx.runner import run
    from tests.conftest import REPO

    overrides = [
        "substrate.length_m=6e-3",
        "substrate.width_m=6e-3",
        "substrate.height_m=1.5e-3",
        "substrate.h_top_m=125e-6",
        "substrate.h_bottom_m=250e-6",
        "run.output_times_s=[1e-4]",
        "run.end_time_s=5e-4",
        "run.quarter=true",
        f"load.rigid_wall_table='{coarse_table['path']}'",
    ]
    case = load_case(REPO / "cases/case1.toml", overrides)
    summary = run(case, "ancm-rw", shared_tmp / "rw", comm, verbose=False)
    with h5py.File(shared_tmp / "rw" / "history.h5", "r") as f:
        t, force = f["time"][()], f["force/applied"][()]
        assert f.attrs["load.model"] == "rigid-wall-table" and f.attrs["model"] == "ancm-rw"
    f_table = np.interp(t, coarse_table["t_s"], _table_force(coarse_table))
    # the face quadrature (3 x 3 Gauss points on 125 um quads) of the rings' piecewise-linear
    # profile (187.5 um rings): its impulse within 1 % of the table's
    assert trapezoid(force, t) == pytest.approx(trapezoid(f_table, t), rel=0.01)
    assert summary["energy_balance_error"] < 1e-10


@pytest.mark.serial
@pytest.mark.parametrize(
    "overrides, match",
    [
        (
            ["load.model='rigid-wall-table'", "load.rigid_wall_table=''"],
            "rigid_wall_table = '': is required",
        ),
        (["load.model='rigid-wall-table'", "load.rigid_wall_table='nowhere.h5'"], "nowhere.h5"),
    ],
)
def test_a_missing_rigid_wall_table_is_refused_with_the_key(overrides, match):
    from ancm_fenicsx.config import CaseError, load_case
    from ancm_fenicsx.loads.case_load import case_pressure_load
    from tests.conftest import REPO

    with pytest.raises(CaseError, match=match):
        case_pressure_load(load_case(REPO / "cases/case1.toml", overrides))


#: the shipped tables: (file, R0 / dx, droplet, the case file of its droplet); cases 1-5 name
#: the packed R0/24 one, the transfer check's U0 = 3 m/s droplet its own
SHIPPED = [
    ("cases/loads/rigid-wall-packed-R0_24.h5", 24, "packed", "case1.toml"),
    ("cases/loads/rigid-wall-packed-R0_16.h5", 16, "packed", "case1.toml"),
    ("cases/loads/rigid-wall-R0_24.h5", 24, "lattice", "case1.toml"),
    ("cases/loads/rigid-wall-packed-U3-R0_24.h5", 24, "packed", "transfer-U3.toml"),
]


@pytest.mark.serial
def test_the_case_files_name_the_packed_r0_24_table():
    from ancm_fenicsx.config import load_case
    from tests.conftest import REPO

    for n in range(1, 6):
        case = load_case(REPO / f"cases/case{n}.toml")
        assert case.load.rigid_wall_table == str(REPO / SHIPPED[0][0])
        assert case.sph.distribution == "packed" and case.sph.dx_m == pytest.approx(62.5e-6)
    transfer = load_case(REPO / "cases/transfer-U3.toml")
    assert transfer.load.rigid_wall_table == str(REPO / SHIPPED[3][0])


@pytest.mark.serial
@pytest.mark.parametrize("path, r0_over_dx, distribution, case_file", SHIPPED)
def test_a_shipped_table_is_its_cases_droplet_and_carries_its_wall_force(
    path, r0_over_dx, distribution, case_file
):
    import h5py

    from ancm_fenicsx.config import load_case
    from ancm_fenicsx.io.results import moving_average, trapezoid
    from tests.conftest import REPO

    drop = load_case(REPO / "cases" / case_file).droplet
    with h5py.File(REPO / path, "r") as f:
        d = {k: f[k][()] for k in ("t_s", "r_m", "p_Pa", "wall/time_s", "wall/force_N")}
        d["attrs"] = dict(f.attrs)
    a = d["attrs"]
    for key in ("radius_m", "speed_m_s", "density_kg_m3"):
        assert a[key] == pytest.approx(drop[key], rel=1e-12)
    assert a["dx_m"] == pytest.approx(drop.radius_m / r0_over_dx, rel=1e-12)
    assert a.get("distribution", "lattice") == distribution  # tables before the key: lattice
    assert a["reynolds_number"] == pytest.approx(2 * drop.radius_m * drop.speed_m_s / 1e-6)
    t, f_table = d["t_s"], _table_force(d)
    tw, fw = d["wall/time_s"], d["wall/force_N"]
    keep = tw <= t[-1]
    assert trapezoid(f_table, t) == pytest.approx(trapezoid(fw[keep], tw[keep]), rel=0.01)
    peak = moving_average(tw, fw, 1e-4)[keep].max()
    assert moving_average(t, f_table, 1e-4).max() == pytest.approx(peak, rel=0.03)
    assert np.all(d["p_Pa"][:, -1] == 0.0)
