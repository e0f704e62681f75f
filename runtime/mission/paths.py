"""Where `auv run` finds its files: given paths from here, else from the project's own tree,
and the scenario and launch file it flies without being told."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_SCENARIO = Path("scenarios") / "paper-wreck.yaml"
DEFAULT_LAUNCH = Path("launch") / "default.yaml"


def find(path: Path) -> Path:
    """A relative path from here, else from the project's own tree."""
    return path if path.is_absolute() or path.exists() else ROOT / path
