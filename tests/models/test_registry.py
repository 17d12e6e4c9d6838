"""The model registry, and docs/models.md's example model run as written there."""

from __future__ import annotations

import math
import re

import h5py
import numpy as np
import pytest

from ancm_fenicsx.config import CaseError, load_case
from ancm_fenicsx.models.base import BaseLoading, Loading
from ancm_fenicsx.models.face_load import FaceLoad
from ancm_fenicsx.models.registry import MODELS, Model, register
from ancm_fenicsx.runner import run
from tests.conftest import REPO

SMALL = [
    "substrate.length_m=6e-3",
    "substrate.width_m=6e-3",
    "substrate.height_m=1.5e-3",
    "substrate.h_top_m=250e-6",
    "substrate.h_bottom_m=250e-6",
    "run.output_times_s=[1e-4]",
    "run.end_time_s=2e-4",
    "run.quarter=true",
]


def _example_code() -> str:
    text = (REPO / "docs/models.md").read_text()
    (code,) = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    return code


@pytest.fixture
def disk_model():
    namespace: dict = {}
    exec(compile(_example_code(), "docs/models.md", "exec"), namespace)
    yield MODELS["disk"]
    del MODELS["disk"]


@pytest.mark.serial
@pytest.mark.parametrize("name", list(MODELS))
def test_every_registered_loading_is_a_loading(name):
    factory = MODELS[name].loading_factory  # a "module:name" path, imported on first use
    assert issubclass(factory, BaseLoading)
    assert isinstance(object.__new__(factory), Loading)


@pytest.mark.serial
def test_a_name_is_registered_once():
    with pytest.raises(ValueError, match="registered already"):
        register(Model("ancm", FaceLoad, "again"))


def test_a_full_model_only_model_refuses_the_quarter(shared_tmp):
    with pytest.raises(CaseError, match="full substrate only"):
        run(load_case(REPO / "cases/case1.toml", SMALL), "sph", shared_tmp / "x")


def test_the_documented_disk_model_runs_and_loads_its_disk(shared_tmp, comm, disk_model):
    case = load_case(REPO / "cases/case1.toml", SMALL)
    summary = run(case, "disk", shared_tmp / "disk", comm, verbose=False)
    assert summary["complete"] and summary["model"] == "disk"
    with h5py.File(shared_tmp / "disk" / "history.h5", "r") as f:
        t, force = f["time"][()], f["force/applied"][()]
        assert f.attrs["model"] == "disk"
    # after the ramp the resultant is 100 Pa times the disk's area as the face quadrature sees
    # it: exact but for the quadrilaterals the circle r = R0 cuts, which lie in the annulus
    # R0 -+ sqrt(2) h, so |F - p pi R0^2| <= p 2 pi R0 2 sqrt(2) h
    R0, h, p = case.droplet.radius_m, case.substrate.h_top_m, 100.0
    after = t >= 1e-4
    exact = p * math.pi * R0**2
    assert np.abs(force[after] - exact).max() <= p * 4.0 * math.sqrt(2.0) * math.pi * R0 * h
    np.testing.assert_allclose(force[after], force[after][0], rtol=1e-12)  # constant load
    assert summary["energy_balance_error"] < 1e-10
