"""The models the package runs, in one registry that the CLI, the sweep and the figures read.

A model is a name, the :class:`~ancm_fenicsx.models.base.Loading` that loads the substrate, and
what the rest of the package needs to know about it: the case sections only it reads (a
change there reruns only its runs in a sweep), whether it needs the full model, whether its
quoted peak force is the 0.1 ms average (the SPH contact force) or the surface force, its
relative cost (for scheduling a sweep) and its line style in the figures.

Adding a model is one :class:`~ancm_fenicsx.models.base.Loading` class and one :func:`register`
call (``docs/models.md``).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:
    from ancm_fenicsx.models.base import Loading, LoadingContext

__all__ = ["MODELS", "Model", "register"]


@dataclass(frozen=True)
class Model:
    """One model of the registry.

    Attributes:
        name: its name on the command line, in sweeps and in output folders.
        loading: builds the model's loading from a :class:`LoadingContext`: a callable, or
            its ``"module:name"`` path, imported on first use (so that listing the models,
            ``ancm --help``, loads no dolfinx).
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
            :class:`~ancm_fenicsx.config.CaseError`), called before any collective; a
            callable or its ``"module:name"`` path.
        geometries: the ``[substrate] geometry`` values the model runs on.
    """

    name: str
    loading: str | Callable[[LoadingContext], Loading]
    description: str
    sections: tuple[str, ...] = ()
    full_model_only: bool = False
    smoothed_force: bool = False
    relative_cost: float = 1.0
    line_style: str = "--"
    case_overrides: tuple[tuple[str, object], ...] = ()
    check: str | Callable[[object], None] = lambda case: None
    geometries: tuple[str, ...] = ("3d",)

    @property
    def loading_factory(self) -> Callable[[LoadingContext], Loading]:
        """What builds the model's loading (its module imported on first use)."""
        return _resolved(self.loading)

    def make_loading(self, ctx: LoadingContext) -> Loading:
        """The model's loading of a run."""
        return self.loading_factory(ctx)

    def check_case(self, case) -> None:
        """Refuse a case this model cannot run (:attr:`check`)."""
        _resolved(self.check)(case)

    def case_for(self, case):
        """The case as this model runs it (its ``case_overrides`` applied); a case that has
        them already is returned as it is, so the overrides are applied once per run."""
        flat = case.flat()
        todo = {k: v for k, v in self.case_overrides if flat.get(k) != v}
        return case.with_overrides(todo) if todo else case


def _resolved(target):
    """A callable, or the object a ``"module:name"`` path names."""
    if not isinstance(target, str):
        return target
    module, _, name = target.partition(":")
    return getattr(importlib.import_module(module), name)


#: name -> model, in the order the tables and legends list them
MODELS: dict[str, Model] = {}


def register(model: Model) -> Model:
    """Add a model to :data:`MODELS` (a name already there is an error)."""
    if model.name in MODELS:
        raise ValueError(f"a model named {model.name!r} is registered already")
    MODELS[model.name] = model
    return model


#: a load p(r, t) on the undeformed face, and the SPH droplet (rings on the (r, z) section),
#: run on the axisymmetric substrate too
_ANY_GEOMETRY = ("3d", "axisymmetric")

register(
    Model(
        "ancm",
        "ancm_fenicsx.models.face_load:FaceLoad",
        "ANCM: eqs. (2)-(3) on the undeformed face (the paper's)",
        geometries=_ANY_GEOMETRY,
    )
)
register(
    Model(
        "ancm-rw",
        "ancm_fenicsx.models.face_load:FaceLoad",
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
        "ancm_fenicsx.models.geometry_aware:GeometryAwareLoad",
        "geometry-aware ANCM: the load on the deformed face",
        sections=("geometry_aware",),
        line_style=":",
    )
)
register(
    Model(
        "sph",
        "ancm_fenicsx.models.sph_droplet:DropletCoupler",  # of the substrate's geometry
        "SPH droplet coupled two-way to the substrate by penalty contact",
        sections=("sph",),
        full_model_only=True,
        smoothed_force=True,
        relative_cost=2.5,
        line_style="-",
        check="ancm_fenicsx.config:check_coupled_droplet",
        geometries=_ANY_GEOMETRY,
    )
)
