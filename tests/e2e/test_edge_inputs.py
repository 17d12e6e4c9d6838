"""Inputs at the edge of what a run accepts: each refused cleanly, warned about, or done.

* ``--out`` naming a file: exit 2, the path named, nothing meshed;
* a droplet sound speed at a Mach number the weakly-compressible droplet cannot represent,
  and a load table with a negative radius: exit 2, the file and the key named;
* field output times beyond the run's end: one warning line naming them, the run complete;
* ``--restart`` of a complete run: exit 0, "complete", its outputs untouched;
* a complete run leaves no empty ``checkpoints/`` folder.
"""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from ancm_fenicsx.cli import main as cli_main
from tests.conftest import REPO
from tests.e2e.test_run import COARSE

CASE1 = str(REPO / "cases/case1.toml")
#: the coarse block to 0.1 ms (35 steps of ~2.9 us, a few seconds)
SHORT = [a for item in [*COARSE, "run.end_time_s=1e-4"] for a in ("--set", item)]


def _run(*argv: str) -> int:
    return cli_main(["run", CASE1, "--quiet", *SHORT, *argv])


def test_out_naming_a_file_exits_2_with_the_path(shared_tmp, comm, capsys):
    path = shared_tmp / "a-file"
    if comm.rank == 0:
        path.write_text("not a folder\n")
    comm.Barrier()
    for out in (path, path / "below"):
        assert _run("--out", str(out)) == 2
        err = capsys.readouterr().err
        if comm.rank == 0:
            assert err.startswith("error: ") and str(path) in err and "not a folder" in err
        assert "Traceback" not in err
    assert path.read_text() == "not a folder\n"


def test_a_sound_speed_below_the_lamellas_speed_is_refused(shared_tmp, comm, capsys):
    out = shared_tmp / "mach"
    assert _run("--out", str(out), "--set", "sph.sound_speed_m_s=1.0") == 2
    err = capsys.readouterr().err
    if comm.rank == 0:
        assert CASE1 in err and "[sph] sound_speed_m_s = 1.0" in err and "Mach" in err
    assert "Traceback" not in err and not out.exists()


def test_a_load_table_with_a_negative_radius_is_refused(shared_tmp, comm, capsys):
    table = shared_tmp / "negative-r.h5"
    if comm.rank == 0:
        with h5py.File(table, "w") as f:
            f["t_s"] = np.array([0.0, 1e-4, 2e-4])
            f["r_m"] = np.array([-1e-3, 0.0, 1e-3])
            f["p_Pa"] = np.full((3, 3), 1e3)
    comm.Barrier()
    out = shared_tmp / "negative-r"
    argv = ["--set", "load.model=table", "--set", f"load.table_path={str(table)!r}"]
    assert _run("--out", str(out), *argv) == 2
    err = capsys.readouterr().err
    if comm.rank == 0:
        assert CASE1 in err and "[load] table_path" in err and str(table) in err
        assert "r_m" in err and "-0.001" in err
    assert "Traceback" not in err and not out.exists()


def test_output_times_beyond_the_end_are_named_in_a_warning(shared_tmp, comm, capsys):
    out = shared_tmp / "late-outputs"
    argv = ["--out", str(out), "--set", "run.output_times_s=[2e-5, 5e-3, 7e-3]"]
    assert _run(*argv) == 0
    err = capsys.readouterr().err
    if comm.rank == 0:
        warnings = [line for line in err.splitlines() if line.startswith("warning: ")]
        assert len(warnings) == 1, err
        assert "[run] output_times_s" in warnings[0]
        assert "0.005" in warnings[0] and "0.007" in warnings[0] and "2e-05" not in warnings[0]
    else:
        assert "warning" not in err


def test_restart_of_a_complete_run_exits_0_and_leaves_it_untouched(shared_tmp, comm, capsys):
    out = shared_tmp / "complete"
    assert _run("--out", str(out)) == 0
    comm.Barrier()
    before = {p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.is_file()}
    capsys.readouterr()
    assert _run("--out", str(out), "--restart") == 0
    said = capsys.readouterr().out
    if comm.rank == 0:
        assert "complete" in said and str(out) in said
    after = {p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.is_file()}
    assert after == before
    # another run's complete outputs are not this one's: a restart is refused as before
    assert _run("--out", str(out), "--restart", "--set", "substrate.youngs_modulus_Pa=2e4") == 2


def test_a_complete_run_leaves_no_empty_checkpoint_folder(shared_tmp, comm):
    out = shared_tmp / "no-checkpoints"
    assert _run("--out", str(out)) == 0  # (the default interval, 300 s: none written)
    comm.Barrier()
    assert (out / "summary.json").is_file() and not (out / "checkpoints").exists()


@pytest.mark.parametrize(
    "c0, refused, warned",
    [
        (0.0, False, False),  # the default, 20 U0 = 40 m/s: Ma = 2 U0 / c0 = 0.1
        (40.0, False, False),
        (20.0, False, True),  # Ma 0.2
        (4.0 / 0.3 * 1.001, False, True),  # just below the limit 0.3
        (4.0 / 0.3 * 0.999, True, False),  # just above it
        (1.0, True, False),  # Mach 4 (the input)
    ],
)
def test_the_mach_rule_refuses_above_0_3_and_warns_above_0_1(c0, refused, warned):
    from ancm_fenicsx.config import CaseError, load_case

    overrides = [f"sph.sound_speed_m_s={c0!r}"]  # case 1: U0 = 2 m/s, the lamella at 4 m/s
    if refused:
        with pytest.raises(CaseError, match=r"\[sph\] sound_speed_m_s = .*Mach number 2 U0 / c0"):
            load_case(CASE1, overrides)
        return
    case = load_case(CASE1, overrides)
    assert bool(case.warnings) == warned
    assert all("[sph] sound_speed_m_s" in w and CASE1 in w for w in case.warnings)
