"""What a campaign flies: the scenario files and directories it is given, and seeded random
worlds in the real ocean, each a named mission. A file that does not validate is still a
mission, one that is never flown: its row says why."""

from __future__ import annotations

import re
from pathlib import Path

from schemas.campaign import CampaignMission
from schemas.files import FileError, load_yaml
from schemas.scenario import Scenario
from sim_frontseat.random_worlds import ocean_world

SCENARIO_SUFFIXES = (".yaml", ".yml")
LAUNCH_SUFFIX = ".launch.yaml"  # NAME.launch.yaml beside NAME.yaml: that mission's launch file


class CampaignInputError(Exception):
    """An input that names nothing to fly: one line, fit for the terminal."""


def collect(inputs: list[str], random_n: int = 0, seed: int = 0) -> list[CampaignMission]:
    """The missions, in order: each file as given, each directory's scenario files by name,
    then `random_n` worlds of seeds `seed`, `seed` + 1, ... Names are unique: a second
    scenario of the same name gets its file's stem, then a number."""
    missions: list[CampaignMission] = []
    for text in inputs:
        path = Path(text)
        if path.is_dir():
            files = sorted(p for p in path.iterdir() if p.suffix in SCENARIO_SUFFIXES
                           and not p.name.endswith(LAUNCH_SUFFIX))
            if not files:
                raise CampaignInputError(f"{path}: no scenario files (*.yaml) in it")
            missions += [from_file(p) for p in files]
        elif path.is_file():
            missions.append(from_file(path))
        else:
            raise CampaignInputError(f"{path}: no such file or directory")
    for k in range(random_n):
        world = ocean_world(seed + k)
        missions.append(CampaignMission(name=world.name, source=f"random:{seed + k}",
                                        seed=seed + k, scenario=world))
    return unique_names(missions)


def from_file(path: Path) -> CampaignMission:
    """The scenario, with the launch file beside it (NAME.launch.yaml) if there is one: a
    mission flown with a stack of its own."""
    beside = path.with_name(path.stem + LAUNCH_SUFFIX)
    launch = str(beside.resolve()) if beside.is_file() else None
    try:
        scenario = load_yaml(Scenario, path)
    except FileError as exc:
        return CampaignMission(name=safe_name(path.stem), source=str(path), scenario=None,
                               error=str(exc))
    return CampaignMission(name=safe_name(scenario.name), source=str(path), seed=None,
                           scenario=scenario, launch=launch)


def safe_name(text: str) -> str:
    """A folder name: what is not a letter, digit, dot, dash or underscore becomes a dash."""
    name = re.sub(r"[^A-Za-z0-9._-]+", "-", text).strip("-.")[:100]
    return name or "mission"


def unique_names(missions: list[CampaignMission]) -> list[CampaignMission]:
    seen: set[str] = set()
    out = []
    for m in missions:
        name = m.name
        if name in seen and m.source and not m.source.startswith("random:"):
            name = safe_name(f"{name}-{Path(m.source).stem}")
        k = 2
        base = name
        while name in seen:
            name, k = f"{base}-{k}", k + 1
        seen.add(name)
        out.append(m if name == m.name else m.model_copy(update={"name": name}))
    return out
