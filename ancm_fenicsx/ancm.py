"""The ANCM run: the analytical (or tabulated) droplet pressure on the explicit FE substrate.

Reads top to bottom as the physics: case -> load -> mesh -> solver -> time loop -> outputs.
Every rank calls :func:`run_ancm`; rank 0 alone prints and writes ``history.h5`` and
``summary.json``; ``fields.xdmf`` is written collectively.
"""

from __future__ import annotations

import math
import signal
import time
from pathlib import Path
from typing import Any

import dolfinx
import dolfinx.fem
import dolfinx.io
import numpy as np
import ufl
from mpi4py import MPI

from . import __version__, compat
from .config import Case, CaseError
from .load import AnalyticalLoad, PressureLoad, TabulatedLoad
from .outputs import HistoryWriter, summarize, write_summary
from .section import SectionSampler, default_section_grid
from .solver import ExplicitSolver
from .substrate import ElasticMaterial

__all__ = ["RunInterrupted", "build_load", "build_solver", "run_ancm"]


class RunInterrupted(RuntimeError):
    """The run stopped early (signal, NaN, blow-up, an unstable coupling); outputs are marked
    incomplete."""


def build_load(case: Case, t_end_s: float | None = None) -> PressureLoad:
    """The case's pressure load, checked to stay inside the impact face until ``t_end_s``."""
    d, ld = case.droplet, case.load
    if ld["model"] == "analytical":
        end = ld["end_time_nondim"]
        if not math.isnan(ld["end_time_s"]):
            end = ld["end_time_s"] * d["speed_m_s"] / d["radius_m"]
        load: PressureLoad = AnalyticalLoad(
            d["radius_m"], d["speed_m_s"], d["density_kg_m3"], end_time_nondim=end
        )
    else:
        path = Path(ld["table_path"])
        if not path.is_absolute():
            path = Path(case.source).parent / path
        try:
            load = TabulatedLoad.from_file(path)
        except (OSError, ValueError) as err:
            raise CaseError(f"{case.source}: [load] table_path: {err}") from None
    s = case.substrate
    half = 0.5 * min(s["length_m"], s["width_m"])
    t_end = case.run["end_time_s"] if t_end_s is None else t_end_s
    reach = load.max_support_radius_m(t_end)
    if reach >= half:
        raise CaseError(
            f"{case.source}: the load reaches r = {reach:.4g} m by t = {t_end:.4g} s, beyond "
            f"the substrate's half-width {half:.4g} m: enlarge the substrate or end the load"
        )
    start = s["grading_start_m"]
    if reach > start:
        raise CaseError(
            f"{case.source}: [substrate] grading_start_m = {start!r}: the load reaches "
            f"r = {reach:.4g} m by t = {t_end:.4g} s, where the in-plane elements would already "
            "be coarser than h_top_m: start the grading beyond the wetted radius"
        )
    probes = max(case.run["probe_radii_m"], default=0.0)
    if probes > start:
        raise CaseError(
            f"{case.source}: [substrate] grading_start_m = {start!r}: a probe sits at "
            f"r = {probes:.4g} m, in the graded region"
        )
    return load


def build_solver(
    case: Case, comm: MPI.Comm, quarter: bool, load: PressureLoad | None, mesh_data=None
):
    """Mesh and solver for a case (collective).

    Args:
        mesh_data: ``(mesh, facet_tags, info)`` of this case's substrate to reuse (e.g. to time
            two operators on one mesh); built with gmsh when None.
    """
    from meshes.substrate import build_substrate_mesh

    s = case.substrate
    if mesh_data is None:
        mesh_data = build_substrate_mesh(
            comm,
            s["length_m"],
            s["width_m"],
            s["height_m"],
            s["h_top_m"],
            s["h_bottom_m"],
            quarter,
            grading_start_m=s["grading_start_m"],
            grading_ratio=s["grading_ratio"],
            h_side_m=s["h_side_m"],
        )
    mesh, facet_tags, info = mesh_data
    material = ElasticMaterial(s["youngs_modulus_Pa"], s["poisson_ratio"], s["density_kg_m3"])
    radii = np.asarray(case.run["probe_radii_m"], dtype=float)
    probes = np.column_stack([radii, np.zeros_like(radii), np.zeros_like(radii)])
    solver = ExplicitSolver(
        mesh,
        facet_tags,
        material,
        load,
        boundary_sides=s["boundary"],
        boundary_bottom=s["boundary_bottom"] or s["boundary"],
        quarter=quarter,
        load_quadrature_degree=case.load["quadrature_degree"],
        probe_points_m=probes,
        bulk_viscosity=case.run["bulk_viscosity"],
        operator=case.run["operator"],
    )
    return solver, info


class _StopFlag:
    """SIGINT/SIGTERM set a flag; the flag is reduced over ranks inside the step."""

    def __init__(self):
        self.raised = False
        self.signal_name = ""

    def __enter__(self):
        self._old = {}
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self._old[sig] = signal.signal(sig, self._handler)
            except ValueError:  # not the main thread
                pass
        return self

    def _handler(self, signum, _frame):
        self.raised = True
        self.signal_name = signal.Signals(signum).name

    def __exit__(self, *exc):
        for sig, old in self._old.items():
            signal.signal(sig, old)
        return False


def _von_mises(u, material: ElasticMaterial):
    e = ufl.sym(ufl.grad(u))
    dev = e - ufl.tr(e) / 3.0 * ufl.Identity(3)
    s = 2.0 * material.shear_modulus_Pa * dev  # deviatoric stress
    return ufl.sqrt(1.5 * ufl.inner(s, s))


def run_ancm(
    case: Case,
    out_dir: str | Path,
    comm: MPI.Comm = MPI.COMM_WORLD,
    *,
    quarter: bool | None = None,
    t_end_s: float | None = None,
    max_steps: int | None = None,
    verbose: bool = True,
    model_name: str = "ancm",
    coupler_factory=None,
) -> dict[str, Any]:
    """Run a case with the ANCM load; write history.h5, summary.json and fields.xdmf.

    With ``coupler_factory`` (the SPH benchmark, :mod:`ancm_fenicsx.sph_coupled`) the load is
    switched off and the coupler supplies the contact forces every step instead; it may add
    history series and outputs of its own. It is called as ``coupler_factory(case, solver, out,
    say, load)``, with ``load`` the case's pressure load, checked to stay on the face until
    ``t_end_s``.

    Args:
        case: a validated case.
        out_dir: output folder (created).
        comm: the communicator of this run.
        quarter: quarter model (default: the case's ``[run] quarter``).
        t_end_s: simulated time (default: the case's ``[run] end_time_s``).
        max_steps: stop after this many steps (short runs).
        verbose: rank 0 prints set-up and progress.

    Returns:
        The summary (on every rank).

    Raises:
        RunInterrupted: after writing the partial outputs, if the run stopped early.
    """
    rank0 = comm.rank == 0
    say = print if (verbose and rank0) else (lambda *a, **k: None)
    quarter = case.run["quarter"] if quarter is None else quarter
    t_end = case.run["end_time_s"] if t_end_s is None else float(t_end_s)
    if not t_end > 0:
        raise CaseError(f"end time must be positive, got {t_end}")

    # ---- load (validated on every rank before the first collective)
    load = build_load(case, t_end)
    wall0 = time.perf_counter()

    # ---- mesh, spaces, forms
    solver, info = build_solver(case, comm, quarter, None if coupler_factory else load)
    material = solver.material
    say(
        f"[{model_name}] {case['case']['name']}: {'quarter' if quarter else 'full'} model, "
        f"{info.n_cells_global:,} hexahedra ({info.nx} x {info.ny} x {info.nz}), "
        f"{solver.n_dofs_global:,} dofs on {comm.size} rank(s)"
    )
    st = solver.stable
    dt = case.run["dt_s"] or solver.default_time_step(case.run["dt_safety"])
    solver.set_time_step(dt)  # refuses a step above the limit, on every rank alike
    n_steps = int(math.ceil(t_end / dt - 1e-9))
    if max_steps is not None:
        n_steps = min(n_steps, int(max_steps))
    say(
        f"  c_p = {material.p_wave_speed_m_s:.4g} m/s, c_s = {material.s_wave_speed_m_s:.4g} m/s,"
        f" h_min = {st.h_min_m * 1e6:.1f} um; stable step 2/omega_max = {st.power_s:.4g} s "
        f"(h/c_p = {st.courant_s:.4g} s, Gershgorin {st.gershgorin_s:.4g} s); dt = {dt:.4g} s, "
        f"{n_steps} steps to {n_steps * dt:.4g} s"
    )

    # ---- outputs
    out = Path(out_dir)
    if rank0:
        out.mkdir(parents=True, exist_ok=True)
    comm.Barrier()
    attrs = dict(case.flat())
    attrs.update(
        model=model_name,
        ranks=comm.size,
        package_version=__version__,
        dolfinx_version=dolfinx.__version__,
        quarter=quarter,
        dt_s=dt,
        n_steps=n_steps,
        n_cells=info.n_cells_global,
        n_dofs=solver.n_dofs_global,
        sign_convention="z points into the substrate; positive u_z is a depression",
        case_file=str(case.source),
    )
    coupler = coupler_factory(case, solver, out, say, load) if coupler_factory else None
    if coupler is not None:
        attrs.update(coupler.attributes())
    history = (
        HistoryWriter(
            out / "history.h5",
            n_steps + 1,
            np.asarray(case.run["probe_radii_m"]),
            attrs,
            extra_series=coupler.series_units() if coupler else None,
        )
        if rank0
        else None
    )
    V0 = compat.scalar_space(solver.mesh, "DG", 0)
    vm = dolfinx.fem.Function(V0, name="von_mises")
    vm_expr = dolfinx.fem.Expression(
        _von_mises(solver.u_fn, material), compat.interpolation_points(V0)
    )
    fields = dolfinx.io.XDMFFile(comm, str(out / "fields.xdmf"), "w")
    fields.write_mesh(solver.mesh)
    sub, r0 = case.substrate, case.droplet["radius_m"]
    section = SectionSampler(
        solver.mesh,
        comm,
        *default_section_grid(
            min(3.0 * r0, 0.49 * sub["width_m"]),
            min(2.0 * r0, 0.99 * sub["height_m"]),
            0.5 * sub["h_top_m"],
            quarter,
        ),
        out / "section.h5",
    )
    # SPH runs start one dx above the face: their output times count from first contact
    t_origin = getattr(coupler, "time_origin_s", 0.0)
    output_times = sorted(
        t + t_origin for t in case.run["output_times_s"] if t + t_origin <= n_steps * dt + 1e-15
    )
    written_times: list[float] = []
    if isinstance(load, AnalyticalLoad):
        analytical = load.force_N
    else:  # eq. (4) for the case's droplet stays the reference whatever the load
        d = case.droplet
        analytical = AnalyticalLoad(
            d["radius_m"], d["speed_m_s"], d["density_kg_m3"], case.load["end_time_nondim"]
        ).force_N

    # ---- time loop
    solver.set_initial_state()
    status, message = "complete", ""
    flush_every = max(1, n_steps // 10)
    last_print = time.perf_counter()
    loop0 = time.perf_counter()
    energy_ref = 0.0
    with _StopFlag() as flag:
        for n in range(n_steps + 1):
            while output_times and solver.t_s >= output_times[0] - 1e-12:
                output_times.pop(0)
                vm.interpolate(vm_expr)
                fields.write_function(solver.u_fn, solver.t_s)
                fields.write_function(vm, solver.t_s)
                section.write(solver.t_s, solver.u_fn, vm)
                written_times.append(solver.t_s)
                if coupler is not None:
                    coupler.write_output(solver.t_s)
            extra = coupler.contact_force(solver) if coupler is not None else None
            # a coupler's failure may be known to one rank only: it stops every rank through
            # the step's own reduction, and that rank (rank 0 for SPH) reports why
            failure = coupler.failure() if hasattr(coupler, "failure") else None
            diag = solver.step(extra_force=extra, stop=flag.raised or failure is not None)
            if rank0:
                history.append(
                    time=diag.time_s,
                    force__applied=diag.force_applied_N,
                    force__surface=diag.force_surface_N,
                    force__analytical=float(analytical(diag.time_s)),
                    energy__kinetic=diag.kinetic_J,
                    energy__strain=diag.strain_J,
                    energy__external_work=diag.external_work_J,
                    energy__boundary_absorbed=diag.absorbed_J,
                    energy__viscous=diag.viscous_J,
                    probes__uz=solver.probe_uz,
                )
                if coupler is not None:
                    history.append_extra(coupler.record())
            energy_ref = max(energy_ref, abs(diag.external_work_J))
            total = diag.kinetic_J + diag.strain_J
            if not math.isfinite(total):
                status = "nan"
                message = (
                    f"non-finite energy at step {n} (t = {diag.time_s:.4g} s): likely a time step "
                    "above the stable limit or a non-finite load value"
                )
                break
            if diag.strain_J > 10.0 * energy_ref + 1e-30 and n > 10:
                status = "blow-up"
                message = (
                    f"energy blow-up at step {n} (t = {diag.time_s:.4g} s): strain energy "
                    f"{diag.strain_J:.3g} J exceeds 10 x the external work {energy_ref:.3g} J; "
                    "likely cause: an unstable time step"
                )
                break
            uz = solver.probe_uz  # reduced in the step: the same on every rank
            u_peak = max(float(uz.max()), -float(uz.min())) if uz.size else 0.0
            if u_peak > case.substrate["height_m"]:
                status = "blow-up"
                message = (
                    f"displacement blow-up at step {n} (t = {diag.time_s:.4g} s): |u_z| = "
                    f"{u_peak:.3g} m at a probe exceeds the substrate thickness "
                    f"{case.substrate['height_m']:.3g} m"
                )
                break
            if diag.stop_requested:
                if failure is not None:
                    status = "unstable"
                    message = f"at step {n} (t = {diag.time_s:.4g} s): {failure}"
                else:
                    status = "interrupted"
                    message = (
                        f"stopped by a signal at step {n} (t = {diag.time_s:.4g} s), or by "
                        "another rank's coupling failure (that rank reports it)"
                    )
                break
            if rank0 and n % flush_every == 0 and n > 0:
                history.flush()
            now = time.perf_counter()
            if verbose and rank0 and (now - last_print > case.run["progress_interval_s"]):
                last_print = now
                rate = (now - loop0) / (n + 1)
                say(
                    f"  step {n:>6d}/{n_steps}  t = {diag.time_s * 1e3:7.4f} ms  "
                    f"wall {now - wall0:7.1f} s  ETA {rate * (n_steps - n):7.1f} s  "
                    f"F_surface = {diag.force_surface_N:.4g} N",
                    flush=True,
                )
    fields.close()
    if coupler is not None:
        coupler.close()
    loop_wall = time.perf_counter() - loop0
    wall = time.perf_counter() - wall0
    complete = status == "complete"
    summary: dict[str, Any] = {}
    if rank0:
        history.flush(status=status, complete=complete)
        summary = summarize(
            history,
            {
                "model": model_name,
                "case": case["case"]["name"],
                "complete": complete,
                "status": status,
                "message": message,
                "n_cells": info.n_cells_global,
                "n_dofs": solver.n_dofs_global,
                "n_steps": history.n - 1,
                "dt_s": dt,
                "stable_step_s": st.power_s,
                "courant_step_s": st.courant_s,
                "end_time_s": float(history.series("time")[-1]),
                "wall_time_s": wall,
                "loop_wall_time_s": loop_wall,
                "seconds_per_step": loop_wall / max(history.n, 1),
                "ranks": comm.size,
                "quarter": quarter,
                "field_output_times_s": written_times,
                "time_origin_s": t_origin,
                "p_wave_speed_m_s": material.p_wave_speed_m_s,
                "s_wave_speed_m_s": material.s_wave_speed_m_s,
            },
        )
        if coupler is not None:
            summary.update(coupler.summary(history))
        if isinstance(load, AnalyticalLoad):
            summary["analytical_impulse_N_s"] = load.impulse_N_s(summary["end_time_s"])
        write_summary(out / "summary.json", summary)
        say(
            f"  {status}: {history.n - 1} steps in {wall:.1f} s "
            f"({summary['seconds_per_step'] * 1e3:.2f} ms/step); peak surface force "
            f"{summary['peak_surface_force_N']:.4g} N at "
            f"{summary['peak_surface_force_time_s'] * 1e3:.3f} ms; "
            f"energy balance error {summary['energy_balance_error']:.2e}; outputs in {out}"
        )
    summary = comm.bcast(summary, root=0)
    if not complete:
        if rank0:
            print(f"[{model_name}] INCOMPLETE: {message}; partial outputs in {out}", flush=True)
        raise RunInterrupted(message)
    return summary
