"""A sweep spec (TOML): the kind of cell, the grid of parameters, what the report shows.

```toml
[sweep]
name = "rrt_nodes"
cell = "plan"                      # a kind from arena.sweep.cells.registry
feedback = "truth"                 # or "camera"; a grid key "feedback" may vary it
seeds = 10                         # seeds 0..9 (or a list)

[grid]                             # "scenario", "profile", "faults", "feedback", or a config key
scenario = ["maze"]
"planner.nodes" = [500, 1000, 1500]
"control.controller" = ["pid", "ik"]
"control.ik.gain" = [3.0, 5.0]
# zip = [["control.controller", "control.ik.gain"]] in [sweep] pairs lists instead of
# combining them; everything else is combined as a product.

[report]
figures = ["time_s", "goal_distance_m"]

[[reference]]                      # the reference's figures for the matching rows
where = { "planner.nodes" = 500 }
figures = { time_s = 8.4 }

[[plot]]
x = "planner.nodes"
y = "time_s"

[[finding]]                        # a trend the report checks: increases_with / decreases_with
text = "more nodes take longer"    # or lower / higher ... than, between two groups of rows
y = "time_s"
increases_with = "planner.nodes"
```

A spec may start with ``include = "other.toml"``, as a config does: its tables
then override the other's key by key.

Every mistake is one line naming the file and the key, like a config's: an
unknown key, a config key the scenario does not have, a value the config
refuses, a figure the cell kind does not compute.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError, model_validator

from arena.sweep.cells.registry import CELL_KINDS
from stack.config.loader import ConfigError, config_from_dict, first_error, load_config, load_tree
from stack.config.paths import SWEEP_DIR, named_toml

Scalar = bool | int | float | str
RESERVED = ("scenario", "profile", "faults", "feedback", "seed")
"""Parameters that are not config keys: the scenario to load, the profile laid over it
(``configs/profiles/``; "none" for none), the fault profile laid over that
(``configs/faults/``), how the stack sees, the seed."""
FEEDBACKS = ("truth", "camera")


SPEC_COPY = "spec.json"
"""A sweep folder's record of the spec that ran (with any changes a command made to it)."""


class SpecError(ValueError):
    """A mistake in a sweep spec; one line naming the file and the key."""


def _cell_kind(name: str) -> str:
    CELL_KINDS.check(name)
    return name


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SweepSettings(_Spec):
    name: Annotated[str, Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")]
    """Names the output folder; letters, digits, ``_``, ``.`` and ``-``."""
    description: str = ""
    cell: Annotated[str, AfterValidator(_cell_kind)]
    feedback: Literal["truth", "camera"] = "truth"
    seeds: Annotated[int, Field(ge=1, le=100_000)] | list[int] = 1
    """How many seeds (0..n-1), or the seeds themselves."""
    duration_s: Annotated[float, Field(gt=0, le=86_400)] = 900.0
    """Mission cells: give up after this much simulated time [s]."""
    zip: list[list[str]] = []
    """Groups of grid keys whose lists are paired element by element, not combined."""
    reference: str = ""
    """Where the reference figures come from, for the report."""


class ReportSettings(_Spec):
    figures: list[str] = []
    """The figures the report's table shows (and compares with the reference's)."""


class ReferenceRow(_Spec):
    where: dict[str, Scalar]
    figures: dict[str, float]
    note: str = ""


class PlotSpec(_Spec):
    x: str
    y: str
    group: str | None = None
    log_y: bool = False


class FindingSpec(_Spec):
    text: str
    y: str
    where: dict[str, Scalar] = {}
    """Only rows with these parameters count."""
    increases_with: str | None = None
    decreases_with: str | None = None
    lower: dict[str, Scalar] | None = None
    higher: dict[str, Scalar] | None = None
    than: dict[str, Scalar] | None = None

    @model_validator(mode="after")
    def _one_kind(self) -> FindingSpec:
        kinds = [k for k in ("increases_with", "decreases_with", "lower", "higher") if getattr(self, k)]
        if len(kinds) != 1:
            raise ValueError("a finding needs exactly one of increases_with, decreases_with, lower, higher")
        if kinds[0] in ("lower", "higher") and self.than is None:
            raise ValueError(f"a '{kinds[0]}' finding needs 'than': the rows to compare with")
        return self


class SweepSpec(_Spec):
    sweep: SweepSettings
    grid: dict[str, Annotated[list[Scalar], Field(min_length=1)]]
    report: ReportSettings = ReportSettings()
    reference: list[ReferenceRow] = []
    plot: list[PlotSpec] = []
    finding: list[FindingSpec] = []

    def varied(self) -> list[str]:
        """The grid keys with more than one value: what tells the report's rows apart."""
        return [key for key, values in self.grid.items() if len(values) > 1]


@dataclass(frozen=True)
class Cell:
    params: dict[str, Scalar]
    """``scenario``, ``feedback``, the grid's config keys, ``seed``."""
    key: str
    """Hash of the cell kind, its parameters, its duration and the code's version."""


@dataclass(frozen=True)
class LoadedSpec:
    path: Path
    spec: SweepSpec
    cells: list[Cell]
    code_version: str


def resolve_spec(name_or_path: str) -> Path:
    """A shipped spec's name (``rrt_nodes``) or a path to a TOML file."""
    return named_toml(name_or_path, SWEEP_DIR, "sweep spec", SpecError)


def spec_of_folder(folder: Path) -> SweepSpec:
    """The spec a sweep folder was run with."""
    path = folder / SPEC_COPY
    try:
        spec = SweepSpec.model_validate_json(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise SpecError(f"{folder}: not a sweep folder ({exc.strerror}: {SPEC_COPY})") from None
    except ValidationError as exc:
        key, message = first_error(exc)
        raise SpecError(f"{path}: {key}: {message}") from None
    _check(path, spec)
    return spec


def read_spec(path: Path) -> SweepSpec:
    """Read and check a spec, without expanding the grid."""
    try:
        path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"{path}: cannot read the sweep spec: {exc}") from None
    try:
        raw = load_tree(path)
    except ConfigError as exc:
        raise SpecError(str(exc)) from None
    try:
        spec = SweepSpec.model_validate(raw)
    except ValidationError as exc:
        key, message = first_error(exc)
        raise SpecError(f"{path}: {key}: {message}") from None
    _check(path, spec)
    return spec


def load_spec(path: Path, code_version: str, spec: SweepSpec | None = None) -> LoadedSpec:
    """Read, check and expand a spec; every cell's config is validated here, before any runs.
    ``spec``: the spec read from ``path`` already, with changes a command made to it."""
    if spec is None:
        spec = read_spec(path)
    else:
        _check(path, spec)
    return LoadedSpec(path, spec, expand(path, spec, code_version), code_version)


def _check(path: Path, spec: SweepSpec) -> None:
    def fail(key: str, message: str) -> None:
        raise SpecError(f"{path}: {key}: {message}")

    grid = spec.grid
    if "scenario" not in grid:
        fail("grid", 'needs "scenario": the scenarios the cells run on')
    if "seed" in grid:
        fail("grid.seed", "seeds are set by sweep.seeds")
    for value in grid.get("feedback", []):
        if value not in FEEDBACKS:
            fail("grid.feedback", f"expected one of {', '.join(FEEDBACKS)}, got {value!r}")
    for key, values in grid.items():
        kinds = {type(v) for v in values}
        if len(kinds - {int, float}) > 0 and len(kinds) > 1:
            fail(f"grid.{key}", f"values of one type expected, got {sorted(k.__name__ for k in kinds)}")
    zipped: set[str] = set()
    for k, group in enumerate(spec.sweep.zip):
        for key in group:
            if key not in grid:
                fail(f"sweep.zip[{k}]", f"{key!r} is not a grid key")
            if key in zipped:
                fail(f"sweep.zip[{k}]", f"{key!r} is in two zip groups")
            zipped.add(key)
        lengths = {len(grid[key]) for key in group}
        if len(lengths) > 1:
            fail(f"sweep.zip[{k}]", f"zipped lists must have one length, got {sorted(lengths)}")
    figures = CELL_KINDS.load(spec.sweep.cell).figure_names()
    known = set(grid) | {"seed", "feedback"}

    def figure(key: str, name: str) -> None:
        if name not in figures:
            fail(
                key,
                f"{name!r} is not a figure of a {spec.sweep.cell} cell; its figures: " + ", ".join(figures),
            )

    def selection(key: str, where: dict[str, Scalar]) -> None:
        for param, value in where.items():
            if param not in known:
                fail(key, f"{param!r} is not a grid key")
            if param in grid and not any(same_value(value, v) for v in grid[param]):
                fail(key, f"{param} = {value!r} is not among the grid's values {grid[param]}")

    for k, name in enumerate(spec.report.figures):
        figure(f"report.figures[{k}]", name)
    for k, row in enumerate(spec.reference):
        selection(f"reference[{k}].where", row.where)
        for name in row.figures:
            figure(f"reference[{k}].figures", name)
    for k, plot in enumerate(spec.plot):
        figure(f"plot[{k}].y", plot.y)
        for axis in ("x", "group"):
            param = getattr(plot, axis)
            if param is not None and param not in known:
                fail(f"plot[{k}].{axis}", f"{param!r} is not a grid key")
    for k, finding in enumerate(spec.finding):
        figure(f"finding[{k}].y", finding.y)
        selection(f"finding[{k}].where", finding.where)
        for side in ("lower", "higher", "than"):
            if getattr(finding, side) is not None:
                selection(f"finding[{k}].{side}", getattr(finding, side))
        for trend in ("increases_with", "decreases_with"):
            param = getattr(finding, trend)
            if param is not None and param not in known:
                fail(f"finding[{k}].{trend}", f"{param!r} is not a grid key")


def same_value(a: Scalar, b: Scalar) -> bool:
    """Equal, with floats compared to rounding and no bool taken for a number."""
    if isinstance(a, bool) or isinstance(b, bool) or isinstance(a, str) or isinstance(b, str):
        return a == b and type(a) is type(b)
    return abs(float(a) - float(b)) <= 1e-12 * max(1.0, abs(float(a)))


def expand(path: Path, spec: SweepSpec, code_version: str) -> list[Cell]:
    """The cells, in order: the grid's axes as written (a zip group where its first key is),
    seeds innermost. Each cell's config is built and validated."""
    grid = spec.grid
    group_of = {key: tuple(group) for group in spec.sweep.zip for key in group}
    axes: list[tuple[str, ...]] = []
    for key in grid:
        axis = group_of.get(key, (key,))
        if axis not in axes:
            axes.append(axis)
    seeds = spec.sweep.seeds
    seed_list = list(range(seeds)) if isinstance(seeds, int) else list(seeds)
    choices = [list(zip(*(grid[key] for key in axis), strict=True)) for axis in axes]
    for key, values in grid.items():
        for value in values:
            _config_for(path, {"scenario": grid["scenario"][0], key: value}, blame=key)
    cells = []
    for combination in itertools.product(*choices):
        params: dict[str, Scalar] = {"feedback": spec.sweep.feedback}
        for axis, chosen in zip(axes, combination, strict=True):
            params.update(zip(axis, chosen, strict=True))
        _config_for(path, params, blame=None)
        for seed in seed_list:
            cell_params = {**params, "seed": seed}
            cells.append(Cell(cell_params, cell_key(spec, cell_params, code_version)))
    return cells


def cell_key(spec: SweepSpec, params: dict[str, Scalar], code_version: str) -> str:
    what = {
        "cell": spec.sweep.cell,
        "duration_s": spec.sweep.duration_s if spec.sweep.cell == "mission" else None,
        "params": params,
        "code": code_version,
    }
    return hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()[:16]


def _config_for(path: Path, params: dict[str, Scalar], blame: str | None) -> None:
    try:
        cell_config(params)
    except (ConfigError, SpecError) as exc:
        where = f"grid.{blame} = {params[blame]!r}" if blame else f"the cell {_describe(params)}"
        raise SpecError(f"{path}: {where}: {exc}") from None


def _describe(params: dict[str, Scalar]) -> str:
    return ", ".join(f"{k} = {v!r}" for k, v in params.items())


def cell_config(params: dict[str, Scalar]) -> Any:
    """The scenario's config with the cell's config keys set (an :class:`ArenaConfig`)."""
    profile = params.get("profile", "none")
    faults = params.get("faults")
    tree = copy.deepcopy(
        _scenario_tree(
            str(params["scenario"]),
            None if profile == "none" else str(profile),
            None if faults is None else str(faults),
        )
    )
    for key, value in params.items():
        if key in RESERVED:
            continue
        *sections, leaf = key.split(".")
        node = tree
        for k, section in enumerate(sections):
            child = node.get(section)
            if not isinstance(child, dict):
                what = ".".join(sections[: k + 1])
                raise SpecError(f"{what!r} is not a table of the config")
            node = child
        if leaf not in node:
            raise SpecError(f"{key!r} is not a config key (its table has: {', '.join(sorted(node))})")
        node[leaf] = value
    return config_from_dict(tree, source=f"<cell {_describe(params)}>")


@functools.lru_cache(maxsize=32)
def _scenario_tree(scenario: str, profile: str | None, faults: str | None) -> dict[str, Any]:
    return load_config(scenario, profile=profile, faults=faults).model_dump(mode="json")
