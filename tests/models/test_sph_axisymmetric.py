"""The axisymmetric SPH droplet coupled two-way to the axisymmetric substrate (--model sph on
``[substrate] geometry = "axisymmetric"``).

Runs of case 1 at R0/8 on a coarse cylinder to 0.3 ms (the droplet's first contact and the
force's rise). The comparison with the 3D coupled droplet on the paper's mesh is in
``test_sph_axisymmetric_vs_3d.py``.
"""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from ancm_fenicsx.cli import main as cli_main
from ancm_fenicsx.config import CaseError, load_case
from ancm_fenicsx.runner import RunInterrupted, run
from tests.conftest import REPO
from tests.helpers import stop_on_rank0_during
from tests.models.test_sph_droplet import COARSE as COARSE_3D

AXI = 'substrate.geometry="axisymmetric"'
COARSE = [*COARSE_3D, AXI]
T_END_S = 3e-4
#: (KE0 - KE_droplet - W_substrate) / KE0 of the 3D droplet at 0.1, 0.2, 0.3 ms in the same
#: case (tests/models/test_sph_droplet.py's COARSE, R0/8 on the 250 um block): the energy the
#: droplet holds as compression and has dissipated (delta-SPH, viscosity, contact dashpot).
#: Measured with ``run(load_case("cases/case1.toml", COARSE + ["run.end_time_s=6e-4"]),
#: "sph", ...)``; the ring droplet's: 0.0143, 0.0436, 0.0892 (+5, -4, +17 %).
ENERGY_3D = {1e-4: 0.01363, 2e-4: 0.04521, 3e-4: 0.07620}
#: the restart's stop: step 90 of 137 (dt 2.2 us), in contact, between the outputs (67, 113)
STOP_STEP = 90


def _history(path):
    with h5py.File(path / "history.h5", "r") as f:
        return {k: f[k][()] for k in _datasets(f)}


def _datasets(f):
    names = []
    f.visititems(lambda name, obj: names.append(name) if isinstance(obj, h5py.Dataset) else None)
    return names


def _case(*extra):
    return load_case(REPO / "cases/case1.toml", [*COARSE, f"run.end_time_s={T_END_S}", *extra])


@pytest.fixture(scope="module", params=["straddling", "aligned"])
def coupled(request, tmp_path_factory):
    """The coupled run (both sub-step rules), its summary and its history."""
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    root = tmp_path_factory.mktemp("axi") if comm.rank == 0 else None
    out = comm.bcast(root, root=0) / request.param
    summary = run(_case(f"sph.substepping='{request.param}'"), "sph", out, comm, verbose=False)
    return request.param, out, summary, _history(out)


def test_the_ring_droplet_balances_momentum_and_writes_its_outputs(coupled, comm):
    _, out, summary, h = coupled
    p0 = summary["droplet_initial_momentum_kg_m_s"]
    # the droplet's momentum loss equals the impulse given to the face, every FE step, to
    # round-off (measured 1.1e-15 p0 at 0.6 ms; 3D: the same 1e-12 bound)
    assert np.abs(h["droplet/momentum_balance"]).max() <= 1e-12 * p0
    assert summary["max_momentum_balance_error_kg_m_s"] <= 1e-12 * p0
    assert summary["droplet_momentum_lost_kg_m_s"] > 0.1 * p0  # it really hit the face
    assert h["force/applied"].max() > 0 and h["probes/uz"][-1, 0] > 0  # pushes down
    assert summary["max_penetration_m"] < 0.05 * 1.875e-4
    assert summary["sph_geometry"] == "axisymmetric"
    for key in ("peak_contact_force_0p1ms_avg_N", "impulse_contact_N_s", "sph_substeps"):
        assert summary[key] > 0, key
    assert (out / "droplet.xdmf").read_text().count("<Time ") == 2
    if comm.rank == 0:
        with h5py.File(out / "droplet.h5", "r") as f:
            assert sorted(f) == ["t000", "t001"]
            g = f["t001"]
            assert g["x_m"].shape == (summary["sph_particles"], 3)
            assert g.attrs["components"] == "r z 0"
            x = g["x_m"][()]  # (r, z, 0): the section's plane, droplet above the face
            assert np.all(x[:, 0] >= 0.0) and np.all(x[:, 2] == 0.0) and x[:, 1].max() < 0.0


def test_the_droplet_and_the_substrate_resultant_are_equal_and_opposite(coupled):
    rule, _, summary, h = coupled
    # the substrate's own record: force/applied of step n is the full body's resultant of the
    # nodal forces applied over [t_n, t_n+1] (the FE solver's sum over the face's z-dofs, all
    # ranks); the droplet's momentum after that step is droplet/momentum_z[n]
    dt = summary["dt_s"]
    delivered = dt * np.cumsum(h["force/applied"])
    lost = summary["droplet_initial_momentum_kg_m_s"] - h["droplet/momentum_z"]
    p0 = summary["droplet_initial_momentum_kg_m_s"]
    if rule == "aligned":  # every sub-step ends within the FE step: equal to round-off
        np.testing.assert_allclose(delivered, lost, rtol=0, atol=1e-12 * p0)
    else:  # the last sub-step's part after t_n+1 is delivered by the next FE step: less than
        # one sub-step's impulse, F dt_SPH with dt_SPH < dt
        gap = lost - delivered
        assert np.all(gap >= -1e-12 * p0)
        assert np.all(gap <= dt * h["force/applied"].max() + 1e-12 * p0)
    assert abs(summary["impulse_contact_N_s"] - lost[-1]) <= 0.05 * lost[-1]


def test_the_coupled_energy_balance_is_the_3d_droplets(coupled):
    _, _, summary, h = coupled
    ke0 = 0.5 * summary["droplet_initial_momentum_kg_m_s"] * 2.0  # m U0^2 / 2, U0 = 2 m/s
    held = 1.0 - (h["droplet/kinetic_energy"] + h["energy/external_work"]) / ke0
    # no energy gain: what the droplet loses in kinetic energy, minus the work it does on the
    # substrate, is >= 0 (its compression and its dissipation), to round-off
    assert held.min() >= -1e-12
    # of the 3D droplet's order: within 50 % (measured +5, -4, +17 %, see ENERGY_3D)
    for t_s, e3 in ENERGY_3D.items():
        assert np.interp(t_s, h["time"], held) == pytest.approx(e3, rel=0.5), t_s
    assert summary["energy_balance_error"] < 1e-10  # the substrate's own balance


def test_a_restart_continues_bit_for_bit(coupled, shared_tmp, comm, monkeypatch):
    rule, reference, _, ref = coupled
    out = shared_tmp / "restarted"
    case = _case(f"sph.substepping='{rule}'")
    with monkeypatch.context() as m:
        stop_on_rank0_during(m, comm, STOP_STEP)
        stop = _case(f"sph.substepping='{rule}'", "run.checkpoint_interval_s=inf")
        with pytest.raises(RunInterrupted, match="continue with --restart"):
            run(stop, "sph", out, comm, verbose=False)
    s = run(case, "sph", out, comm, verbose=False, restart=True)
    assert s["complete"] and s["restarted_at_step"] == STOP_STEP + 1
    got = _history(out)
    assert got.keys() == ref.keys()
    # serial: bit for bit. On 2 ranks two uninterrupted runs in one process already differ by
    # round-off from the first contact on (measured: 5e-16 relative, FE series first, e.g.
    # energy/kinetic from step 29, the droplet's from step 46, before the stop at 90): the FE
    # side's, whose restarts tests/e2e/test_restart.py holds to 1e-12 for ANCM
    rtol = 0.0 if comm.size == 1 else 1e-12
    for key in ref:
        scale = np.abs(ref["droplet/momentum_z" if key.endswith("balance") else key]).max()
        np.testing.assert_allclose(got[key], ref[key], rtol=0, atol=rtol * scale, err_msg=key)
    if comm.rank == 0:
        with h5py.File(out / "droplet.h5") as a, h5py.File(reference / "droplet.h5") as b:
            assert sorted(a) == sorted(b) == ["t000", "t001"]
            for name in ("t000", "t001"):
                x, y = a[name]["x_m"][()], b[name]["x_m"][()]
                np.testing.assert_allclose(x, y, rtol=0, atol=rtol * np.abs(y).max())


def test_a_3d_droplet_on_the_section_is_refused(shared_tmp, comm):
    with pytest.raises(CaseError, match=r"\[sph\] geometry = '3d' on \[substrate\] geometry"):
        run(_case('sph.geometry="3d"'), "sph", shared_tmp / "refused", comm, verbose=False)


def test_the_contact_resolution_refusal_applies(comm):
    # case 5 at R0/12 on the 125 um face: indentation number 0.69 > 0.6, as in 3D
    from ancm_fenicsx.runner import model_for

    case = load_case(REPO / "cases/case5.toml", [AXI, "sph.dx_m=1.25e-4"])
    with pytest.raises(CaseError, match="indentation number"):
        model_for("sph", case)


def test_the_cli_runs_case_1_with_the_ring_droplet(shared_tmp, comm):
    out = shared_tmp / "cli"
    argv = ["run", str(REPO / "cases/case1.toml"), "--model", "sph", "--quiet"]
    argv += ["--set", "substrate.geometry=axisymmetric", "--t-end", "3e-4", "--out", str(out)]
    assert cli_main(argv) == 0
    if comm.rank == 0:
        s = json.loads((out / "summary.json").read_text())
        assert s["complete"] and s["model"] == "sph" and s["sph_geometry"] == "axisymmetric"
        assert s["sph_particles"] == 906  # R0/24 in (r, z) (3D: 57,905)
        assert (
            s["max_momentum_balance_error_kg_m_s"] <= 1e-12 * s["droplet_initial_momentum_kg_m_s"]
        )
        for name in ("history.h5", "fields.xdmf", "section.h5", "droplet.h5", "droplet.xdmf"):
            assert (out / name).exists(), name
        with h5py.File(out / "history.h5") as f:
            assert f.attrs["sph.geometry"] == "axisymmetric"


@pytest.mark.parametrize(
    "r_mm, expected",
    [
        ([0.0, 0.0625, 0.125, 0.1875], ""),  # the reference line
        ([0.0, 0.1, 0.15, 0.19], ""),  # stretched, in order
        # the 4,000 Pa run at its stop (R0/48, 62.5 um face): node 1 past node 2
        (
            [0.0, 0.2286, 0.2178, 0.2465],
            "the nodes of r = 0.0625 and 0.125 mm now at r = 0.2286 and 0.2178 mm",
        ),
        ([0.0, 0.0625, 0.0625, 0.2], "the nodes of r = 0.0625 and 0.125 mm now at r = 0.0625"),
    ],
    ids=["reference", "stretched", "crossed", "coincident"],
)
def test_face_fold_names_the_crossed_nodes(r_mm, expected):
    from ancm_fenicsx.models.sph_axisymmetric import face_fold

    r_ref = np.arange(4) * 62.5e-6
    got = face_fold(np.asarray(r_mm) * 1e-3, r_ref)
    assert got.startswith(expected) and (got == "") == (expected == "")


@pytest.mark.parametrize("folded", [False, True])
def test_the_energy_check_says_whether_the_face_folded(shared_tmp, comm, monkeypatch, folded):
    # the energy gain of tests/models/test_sph_droplet.py (the droplet's kinetic energy made to
    # jump after 0.1 ms) on the section: the message blames the step, or the fold if the face
    # line has one (here made to, at the stop)
    from ancm_fenicsx.models import sph_axisymmetric
    from sph.solver import DropletSolver

    real = DropletSolver.kinetic_energy_J
    monkeypatch.setattr(
        DropletSolver,
        "kinetic_energy_J",
        lambda self: real(self) * (3.0 if self.time_s > 1e-4 else 1.0),
    )
    if folded:
        monkeypatch.setattr(sph_axisymmetric, "face_fold", lambda r, r_ref: "NODES")
    out = shared_tmp / f"energy-{folded}"
    with pytest.raises(RunInterrupted):
        run(_case(), "sph", out, comm, verbose=False)
    if comm.rank == 0:
        message = json.loads((out / "summary.json").read_text())["message"]
        assert "gained energy" in message
        assert ("has folded (NODES)" in message) == folded
        assert ("unstable at this FE step" in message) == (not folded)


def _line_coupler(r_mm):
    # the section's coupler with only what its fold tests read: the face line at r_mm
    from ancm_fenicsx.models.sph_axisymmetric import AxisymmetricSPHCoupler

    c = AxisymmetricSPHCoupler.__new__(AxisymmetricSPHCoupler, None)
    r_ref = np.arange(len(r_mm)) * 62.5e-6
    c.X_ref = np.column_stack([r_ref, np.zeros_like(r_ref), np.zeros_like(r_ref)])
    c.X0 = c.X_ref.copy()
    c.X0[:, 0] = np.asarray(r_mm) * 1e-3
    c._inv_dr = 1.0 / np.diff(r_ref)
    c._stretch = np.empty(len(r_mm) - 1)
    return c


@pytest.mark.parametrize(
    "r_mm, stretch, at_mm",
    [([0.0, 0.0625, 0.125, 0.1875], 1.0, 0.0), ([0.0, 0.1, 0.15, 0.19], 0.04 / 0.0625, 0.125),
     ([0.0, 0.2286, 0.2178, 0.2465], -0.0108 / 0.0625, 0.0625),
     ([0.0, 0.0625, 0.0625, 0.2], 0.0, 0.0625)],
    ids=["reference", "stretched", "crossed", "coincident"],
)  # fmt: skip
def test_the_face_stretch_of_every_step_and_the_fold_message(r_mm, stretch, at_mm):
    # the smallest segment stretch (current over reference length, by hand) and where it is;
    # a stretch at most 0 is a fold, which the energy check's message names
    c = _line_coupler(r_mm)
    got, where_m = c._face_stretch()
    assert got == pytest.approx(stretch, rel=1e-12, abs=1e-15)
    assert where_m == pytest.approx(at_mm * 1e-3, abs=1e-15)
    assert (c._face_fold() != "") == (stretch <= 0.0)


def test_a_run_counts_the_steps_that_began_on_a_folded_face(shared_tmp, comm, monkeypatch):
    # every FE step made to begin on a folded face (stretch -0.5): the summary counts them all,
    # from t = 0; the same run unfolded counts none (the R0/24 ring droplet on 47,400 Pa)
    from ancm_fenicsx.models.sph_axisymmetric import AxisymmetricSPHCoupler

    plain = run(_case(), "sph", shared_tmp / "unfolded", comm, verbose=False)
    monkeypatch.setattr(AxisymmetricSPHCoupler, "_face_stretch", lambda self: (-0.5, 1e-4))
    folded = run(_case(), "sph", shared_tmp / "folded", comm, verbose=False)
    if comm.rank == 0:
        assert plain["face_folded_steps"] == 0 and plain["face_first_fold_time_s"] is None
        # stretched or compressed by the droplet, but by less than a tenth on this stiff face
        assert 0.9 < plain["face_min_stretch"] < 1.1 and plain["face_min_stretch_time_s"] > 0
        assert folded["face_min_stretch"] == -0.5 and folded["face_min_stretch_radius_m"] == 1e-4
        with h5py.File(shared_tmp / "folded" / "history.h5") as f:
            n_steps = f["time"].shape[0]  # (one row per pass of the loop, t = 0's included)
        assert folded["face_folded_steps"] == n_steps  # (the loop exchanges at every row)
        assert folded["face_first_fold_time_s"] == 0.0
