"""The planners, by the names ``planner.planner`` and ``arena plan --planner`` use.

Each entry is a :class:`stack.planning.search.TreeSearch`; one with settings of its own names
their model in its line (:class:`stack.registry.Entry`), and they are its table in the
config (``[planner.rrtstar]``), which it reads with ``params.settings(Model, params.planner)``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from stack.config.schema import PlannerConfig
from stack.registry import Entry, Registry

if TYPE_CHECKING:
    from stack.planning.search import TreeSearch

PLANNERS: Registry[TreeSearch] = Registry(
    "planner",
    {
        "rrtstar": Entry(
            "stack.planning.rrtstar:rrtstar", settings="stack.planning.rewiring:RewiringSettings"
        ),
        "informed": Entry(
            "stack.planning.rrtstar:informed_rrtstar", settings="stack.planning.rewiring:RewiringSettings"
        ),
    },
)


def own_settings(params: PlannerConfig) -> dict[str, Any]:
    """The chosen planner's own settings (its table over its model's defaults) as plain values,
    ``{}`` for a planner without settings: what a page shows beside ``[planner]``'s."""
    model = PLANNERS.settings_model(params.planner)
    return {} if model is None else params.settings(model, params.planner).model_dump(mode="json")


def planner_params(base: PlannerConfig, **values: Any) -> PlannerConfig:
    """``base`` with ``values`` set, each a key of ``[planner]`` or of the chosen planner's own
    table (``radius_m``, RRT*'s), validated as a config's would be: a
    :class:`pydantic.ValidationError` whose first location is the key given."""
    tree = base.model_dump()
    name = values.get("planner", base.planner)
    model = PLANNERS.settings_model(name) if name in PLANNERS else None
    own = dict(tree.get(name, {}))
    for key, value in values.items():
        if model is not None and key in model.model_fields and key not in PlannerConfig.model_fields:
            own[key] = value
        else:
            tree[key] = value
    if own:
        tree[name] = own
    params = PlannerConfig.model_validate(tree)
    if model is not None:
        params.settings(model, name)
    return params
