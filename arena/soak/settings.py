"""What a soak asks for (scenario, episodes, faults, profile, safety filter, pace, episode
length), as the sweep spec its folder keeps (``spec.json``) and back: a resumed soak reads its
settings from its folder, so a session that carries it on cannot ask for another soak by
mistake."""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from pathlib import Path

from arena.sweep.spec import SPEC_COPY, SpecError, SweepSettings, SweepSpec, spec_of_folder

SPEED_KEY = "control.pid.linear_speed_m_s"
SAFETY_KEY = "safety.filter"


@dataclass(frozen=True)
class SoakSettings:
    scenario: str
    episodes: int
    first_seed: int = 0
    faults: str = "default"
    profile: str | None = None
    safety: str | None = None
    """The safety filter by its registry name (None: the scenario's own)."""
    speed_m_s: float = 0.04
    duration_s: float = 300.0

    @property
    def seeds(self) -> list[int]:
        """Each episode's seed, which is its key: a soak runs and counts each seed once."""
        return list(range(self.first_seed, self.first_seed + self.episodes))

    def describe(self) -> str:
        return (
            f"{self.episodes} episodes of {self.scenario} with the {self.faults!r} faults"
            + (f" and the {self.profile!r} profile" if self.profile else "")
            + (f", safety {self.safety}" if self.safety else "")
        )

    def spec(self) -> SweepSpec:
        """The sweep spec of cell kind "soak" that runs these episodes, camera-fed."""
        return SweepSpec(
            sweep=SweepSettings(
                name="soak",
                description=self.describe(),
                cell="soak",
                feedback="camera",
                seeds=self.seeds,
                duration_s=self.duration_s,
            ),
            grid={
                "scenario": [self.scenario],
                "faults": [self.faults],
                "profile": [self.profile or "none"],
                SPEED_KEY: [self.speed_m_s],
                **({SAFETY_KEY: [self.safety]} if self.safety else {}),
            },
        )


def settings_of_spec(spec: SweepSpec, where: Path) -> SoakSettings:
    """The settings a soak's spec was made from; ``where`` names the folder in errors."""

    def one(key: str, default: object = None) -> object:
        values = spec.grid.get(key)
        if values is None:
            return default
        if len(values) != 1:
            raise SpecError(f"{where}: grid.{key}: a soak has one value, this folder {values}")
        return values[0]

    if spec.sweep.cell != "soak":
        raise SpecError(f"{where}: not a soak's folder (its cells are {spec.sweep.cell!r})")
    seeds = spec.sweep.seeds if isinstance(spec.sweep.seeds, list) else list(range(spec.sweep.seeds))
    if not seeds or seeds != list(range(seeds[0], seeds[0] + len(seeds))):
        raise SpecError(f"{where}: sweep.seeds: a soak's seeds run on one by one, this folder's do not")
    profile = one("profile", "none")
    return SoakSettings(
        scenario=str(one("scenario")),
        episodes=len(seeds),
        first_seed=seeds[0],
        faults=str(one("faults", "default")),
        profile=None if profile == "none" else str(profile),
        safety=None if one(SAFETY_KEY) is None else str(one(SAFETY_KEY)),
        speed_m_s=float(one(SPEED_KEY, SoakSettings.speed_m_s)),  # type: ignore[arg-type]
        duration_s=spec.sweep.duration_s,
    )


def settings_of_folder(folder: Path) -> SoakSettings:
    """The settings of the soak in ``folder`` (its ``spec.json``)."""
    if not (folder / SPEC_COPY).is_file():
        raise SpecError(f"--resume {folder}: not a soak's folder (no {SPEC_COPY} in it)")
    return settings_of_spec(spec_of_folder(folder), folder)


OPTIONS = {
    "scenario": "SCENARIO",
    "episodes": "--episodes",
    "first_seed": "--seed",
    "faults": "--faults",
    "profile": "--profile",
    "safety": "--safety",
    "speed_m_s": "--speed",
    "duration_s": "--duration",
}
"""Each setting's name on the command line."""


def resumed(recorded: SoakSettings, asked: dict[str, object]) -> SoakSettings:
    """The recorded soak, carried on with what the command line ``asked`` (the options given,
    by setting name): more episodes, nothing else. A setting that differs from the folder's is
    refused by name, and so are fewer episodes (the rows of the others would be lost from the
    summary)."""
    clashes = [
        f"{OPTIONS[f.name]} {asked[f.name]} (the soak's: {getattr(recorded, f.name)})"
        for f in fields(recorded)
        if f.name != "episodes"
        and asked.get(f.name) is not None
        and asked[f.name] != getattr(recorded, f.name)
    ]
    if clashes:
        raise SpecError("--resume carries on the soak as its folder records it; drop " + ", ".join(clashes))
    episodes = asked.get("episodes")
    if episodes is None:
        return recorded
    if not isinstance(episodes, int) or episodes < recorded.episodes:
        raise SpecError(
            f"--episodes {episodes}: the soak has {recorded.episodes} (seeds {recorded.seeds[0]}-"
            f"{recorded.seeds[-1]}); a resumed soak may ask more, not fewer"
        )
    return replace(recorded, episodes=episodes)
