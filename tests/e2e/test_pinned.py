"""Every model's history equals the one recorded before the one-runner refactor.

``data/pinned_histories.h5`` holds short runs of ANCM, ANCM-GA and the coupled SPH droplet made
with the code of commit 64addc3 (``data/make_pinned.py``), in serial and on 2 ranks. The
refactor moved code, it did not change arithmetic, so the histories agree to round-off: the
serial and 2-rank records of the same run differ by at most 3e-14 of their largest value
(a different summation order in K u and in the reductions), so 1e-12 of the largest value
(1e-10 for the SPH droplet, whose contact search is ordered by particle position) is a
bound that only a change of the numerics can break.
"""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from ancm_fenicsx.config import load_case
from ancm_fenicsx.runner import run
from tests.conftest import REPO
from tests.data.make_pinned import EXTRA, PINNED, SERIES

DATA = REPO / "tests/data/pinned_histories.h5"
TOLERANCE = {"ancm": 1e-12, "ancm-ga": 1e-12, "sph": 1e-10}


@pytest.mark.parametrize("model", list(PINNED))
def test_history_equals_the_pre_refactor_one(shared_tmp, comm, model):
    case = load_case(REPO / "cases/case1.toml", PINNED[model])
    run(case, model, shared_tmp / model, comm, verbose=False)
    if comm.rank != 0:
        return
    with h5py.File(DATA, "r") as ref, h5py.File(shared_tmp / model / "history.h5") as new:
        group = ref[f"{model}/np{comm.size}"] if f"np{comm.size}" in ref[model] else None
        group = group if group is not None else ref[f"{model}/np1"]
        for name in SERIES + EXTRA[model]:
            a, b = new[name][()], group[name][()]
            assert a.shape == b.shape, name
            scale = np.abs(b).max()
            assert np.abs(a - b).max() <= TOLERANCE[model] * scale, name
