"""numba's disk cache of the droplet's kernels (``sph._cache``): on for every kernel, loaded by
a new process, keyed on the whole package, and giving the bits a fresh compilation gives."""

from __future__ import annotations

import gc
import importlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numba.core.caching import FunctionCache
from numba.core.registry import CPUDispatcher

from tests.conftest import REPO

SPH = REPO / "sph"


def _sph_dispatchers() -> list[CPUDispatcher]:
    for path in sorted(SPH.rglob("*.py")):
        parts = path.relative_to(REPO).with_suffix("").parts
        importlib.import_module(".".join(p for p in parts if p != "__init__"))
    return [
        o
        for o in gc.get_objects()
        if isinstance(o, CPUDispatcher) and (o.py_func.__module__ or "").startswith("sph")
    ]


def test_every_kernel_is_cached_on_disk_with_the_package_stamp():
    from sph._cache import PACKAGE_LOCATORS, package_stamp

    dispatchers = _sph_dispatchers()
    # the modules that define a compiled function, read from the sources (not from numba)
    defining = {
        ".".join(p.relative_to(REPO).with_suffix("").parts)
        for p in SPH.rglob("*.py")
        if re.search(r"^\s*@njit", p.read_text(), re.MULTILINE)
    }
    assert {d.py_func.__module__ for d in dispatchers} == defining
    stamp = package_stamp()
    assert {"kernel.py", "eos.py", "axisymmetric/kernel.py"} <= {name for name, *_ in stamp}
    for d in dispatchers:
        name = f"{d.py_func.__module__}.{d.py_func.__qualname__}"
        assert isinstance(d._cache, FunctionCache), name
        locator = d._cache._impl.locator
        assert type(locator) in PACKAGE_LOCATORS, name
        assert locator.get_source_stamp() == stamp, name


def test_an_unwritable_cache_directory_falls_through_to_the_next(tmp_path, monkeypatch):
    import numba

    from sph import eos
    from sph._cache import PACKAGE_LOCATORS

    user, in_tree, _, temporary = PACKAGE_LOCATORS
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(blocker / "cache"))  # not a directory
    func = eos.tait_pressure.py_func
    assert user.from_function(func, eos.__file__) is None
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path / "cache"))
    assert user.from_function(func, eos.__file__).get_cache_path().startswith(str(tmp_path))
    assert in_tree.from_function(func, eos.__file__).get_cache_path() == str(SPH / "__pycache__")
    last = temporary.from_function(func, eos.__file__).get_cache_path()
    assert os.access(last, os.W_OK) and not last.startswith(str(SPH))
    outside = test_an_unwritable_cache_directory_falls_through_to_the_next
    assert all(cls.from_function(outside, __file__) is None for cls in PACKAGE_LOCATORS)


_CHILD = """
import gc, json, sys
import numpy as np
from numba.core.registry import CPUDispatcher
from sph import run_rigid_wall
from sph.axisymmetric import run_rigid_wall_axisymmetric

R0, U0, RHO, NU, C0 = 1.5e-3, 2.0, 815.546, 1e-6, 40.0
axi = run_rigid_wall_axisymmetric(
    R0, U0, RHO, NU, dx_m=R0 / 8, end_time_s=1.5e-4, wall_spacing_m=R0 / 8, sound_speed_m_s=C0
)
d3 = run_rigid_wall(
    R0, U0, RHO, NU, dx_m=R0 / 6, end_time_s=3e-3, wall_spacing_m=R0 / 6, sound_speed_m_s=C0,
    distribution="lattice", max_steps=30,
)
hits = misses = 0
for o in gc.get_objects():
    if isinstance(o, CPUDispatcher) and (o.py_func.__module__ or "").startswith("sph"):
        hits += sum(o.stats.cache_hits.values())
        misses += sum(o.stats.cache_misses.values())
np.savez(sys.argv[1], axi=axi.force_vector_N, d3=d3.force_vector_N)
print(json.dumps({"hits": hits, "compiled": misses}))
"""


@pytest.mark.serial
@pytest.mark.slow
def test_a_new_process_loads_every_kernel_from_the_cache_and_gets_the_same_bits(tmp_path):
    # Two fresh processes on an empty cache: the first compiles every kernel it calls and
    # writes it; the second compiles none and loads them. The axisymmetric and 3D rigid-wall
    # force histories of the two are bitwise equal (the loaded code is the compiled code).
    script = tmp_path / "child.py"
    script.write_text(_CHILD)
    cache = tmp_path / "numba-cache"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), NUMBA_NUM_THREADS="1")
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    runs = []
    for k in range(2):
        out = tmp_path / f"run{k}.npz"
        done = subprocess.run(
            [sys.executable, str(script), str(out)], env=env, capture_output=True, text=True
        )
        assert done.returncode == 0, done.stderr[-3000:]
        runs.append((json.loads(done.stdout.strip().splitlines()[-1]), np.load(out)))
    (cold, first), (warm, second) = runs
    assert cold["hits"] == 0 and cold["compiled"] > 0
    assert warm["compiled"] == 0 and warm["hits"] > 0
    assert len(list(Path(cache).rglob("*.nbc"))) >= warm["hits"]
    for key in ("axi", "d3"):
        assert first[key].shape[0] > 10
        np.testing.assert_array_equal(first[key], second[key])
