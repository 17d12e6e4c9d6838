"""The models the package runs, in one registry that the CLI, the sweep and the figures read.

A model is a name, the :class:`~ancm_fenicsx.loading.Loading` that loads the substrate, and
what the rest of the package needs to know about it: the case sections only it reads (a
change there reruns only its runs in a sweep), whether it needs the full model, whether its
quoted peak force is the 0.1 ms average (the SPH contact force) or the surface force, its
relative cost (for scheduling a sweep) and its line style in the figures.

Adding a model is one :class:`~ancm_fenicsx.loading.Loading` class and one :func:`register`
call (``docs/models.md``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from .geometry_aware import GeometryAwareLoad
from .loading import FaceLoad, Loading, LoadingContext
from .sph_coupled import SPHCoupler, check_contact_resolution

__all__ = ["MODELS", "Model", "register"]


@dataclass(frozen=True)
class Model:
    """One model of the registry.

    Attributes:
        name: its name on the command line, in sweeps and in output folders.
        loading: builds the model's loading from a :class:`LoadingContext`.
        description: one line for ``--help`` and the history's attributes.
        sections: the case sections only this model reads.
        full_model_only: refuse ``[run] quarter = true``.
        smoothed_force: the quoted peak force is that of the 0.1 ms moving average of the
            applied force (a particle contact force), not the surface force.
        relative_cost: a rough cost for scheduling sweeps, per quarter-model run of plain
            ANCM's size (a full-model run costs 4 times its relative cost).
        line_style: its matplotlib line style in the multi-model figures.
        case_overrides: ``(("section.key", value), ...)`` the model applies to every case it
            runs (e.g. its load).
        check: refuses a case the model cannot run (raises
            :class:`~ancm_fenicsx.config.CaseError`), called before any collective.
        geometries: the ``[substrate] geometry`` values the model runs on.
    """

    name: str
    loading: Callable[[LoadingContext], Loading]
    description: str
    sections: tuple[str, ...] = ()
    full_model_only: bool = False
    smoothed_force: bool = False
    relative_cost: float = 1.0
    line_style: str = "--"
    case_overrides: tuple[tuple[str, object], ...] = ()
    check: Callable[[object], None] = lambda case: None
    geometries: tuple[str, ...] = ("3d",)

    def case_for(self, case):
        """The case as this model runs it (its ``case_overrides`` applied)."""
        return case.with_overrides(dict(self.case_overrides)) if self.case_overrides else case


#: name -> model, in the order the tables and legends list them
MODELS: dict[str, Model] = {}


def register(model: Model) -> Model:
    """Add a model to :data:`MODELS` (a name already there is an error)."""
    if model.name in MODELS:
        raise ValueError(f"a model named {model.name!r} is registered already")
    MODELS[model.name] = model
    return model


#: a load p(r, t) on the undeformed face runs on the axisymmetric substrate too
_ANY_GEOMETRY = ("3d", "axisymmetric")

register(
    Model(
        "ancm",
        FaceLoad,
        "ANCM: eqs. (2)-(3) on the undeformed face (the paper's)",
        geometries=_ANY_GEOMETRY,
    )
)
register(
    Model(
        "ancm-rw",
        FaceLoad,
        "ANCM with the rigid-wall SPH droplet's pressure ([load] rigid_wall_table)",
        case_overrides=(("load.model", "rigid-wall-table"),),
        smoothed_force=True,  # the table carries the droplet's lattice-layer spikes, as SPH does
        line_style="-.",
        geometries=_ANY_GEOMETRY,
    )
)
register(
    Model(
        "ancm-ga",
        GeometryAwareLoad,
        "geometry-aware ANCM: the load on the deformed face",
        sections=("geometry_aware",),
        line_style=":",
    )
)
register(
    Model(
        "sph",
        SPHCoupler,
        "SPH droplet coupled two-way to the substrate by penalty contact",
        sections=("sph",),
        full_model_only=True,
        smoothed_force=True,
        relative_cost=2.5,
        line_style="-",
        check=check_contact_resolution,
    )
)
