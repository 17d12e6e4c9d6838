"""Every model's history equals a recorded one.

``data/pinned_histories.h5`` holds short runs of ANCM, ANCM-GA and the coupled SPH droplet
(``data/make_pinned.py``, whose docstring has the command), in serial and on 2 ranks: the
first three made with the code of commit 64addc3, before the one-runner refactor (the SPH
droplet then was the lattice with aligned sub-steps), and ``sph-packed``, the production
droplet (packed, straddling sub-steps), with the code of the layout refactor. Refactors move
code, they do not change arithmetic, so the histories agree to round-off: the serial and
2-rank records of the same run differ by at most 3e-14 of their largest value (1.6e-14 for
``sph-packed``; a different summation order in K u and in the reductions), so 1e-12 of the
largest value (1e-10 for the SPH droplet, whose contact search is ordered by particle
position) is a bound that only a change of the numerics can break.
"""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from ancm_fenicsx.config import load_case
from ancm_fenicsx.runner import run
from tests.conftest import REPO
from tests.data.make_pinned import EXTRA, PINNED, SERIES, model_of

DATA = REPO / "tests/data/pinned_histories.h5"
TOLERANCE = {"ancm": 1e-12, "ancm-ga": 1e-12, "sph": 1e-10, "sph-packed": 1e-10}


@pytest.mark.parametrize("label", list(PINNED))
def test_history_equals_the_recorded_one(shared_tmp, comm, label):
    case = load_case(REPO / "cases/case1.toml", PINNED[label])
    assert case.sph.distribution == ("lattice" if label == "sph" else "packed")
    assert case.sph.substepping == ("aligned" if label == "sph" else "straddling")
    run(case, model_of(label), shared_tmp / label, comm, verbose=False)
    if comm.rank != 0:
        return
    with h5py.File(DATA, "r") as ref, h5py.File(shared_tmp / label / "history.h5") as new:
        group = ref[f"{label}/np{comm.size}"]
        for name in SERIES + EXTRA[label]:
            a, b = new[name][()], group[name][()]
            assert a.shape == b.shape, name
            scale = np.abs(b).max()
            assert np.abs(a - b).max() <= TOLERANCE[label] * scale, name
