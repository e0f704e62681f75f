"""summary.md: what a campaign says at a glance. The pass rate, the results, where the
failures are and why, and four plots from the scores in truth: recall by target height, the
inspection passes' error, coverage and the real-time factor."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: a campaign runs on machines without a screen

import matplotlib.pyplot as plt

from schemas.campaign import CampaignRow
from scoring.inspection import INSPECTED_WITHIN_M
from scoring.targets import recall_by_height


def write(out: Path, rows: list[CampaignRow], scores: dict[str, dict], wall_s: float) -> Path:
    plots = out / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    passed = sum(r.passed for r in rows)
    lines = [f"# Campaign: {passed} of {len(rows)} missions passed"
             + (f" ({100 * passed / len(rows):.1f} %)" if rows else ""), ""]
    lines += [f"Wall time {wall_s:.0f} s for the missions flown now; "
              f"{len({r.worker for r in rows if r.worker})} worker(s). Scored in truth "
              "(`scoring/`): every target found and inspected within "
              f"{INSPECTED_WITHIN_M:.0f} m, the area covered, the limits kept, no LOITER.", ""]
    lines += ["| result | missions |", "| --- | --- |"]
    lines += [f"| {k} | {v} |" for k, v in sorted(Counter(r.result for r in rows).items())]
    again = [r.name for r in rows if r.attempts > 1]
    if again:
        lines += ["", f"Flown again after a lost worker: {', '.join(again)}."]
    worst = [r for r in rows if r.plan_worst_s is not None]
    if worst:
        w = max(worst, key=lambda r: r.plan_worst_s or 0.0)
        lines += ["", f"Slowest plan reply: {w.plan_worst_s:.3f} s, in {w.name}."]
    failed = [r for r in rows if not r.passed]
    lines += ["", "## Where the failures are", ""]
    if failed:
        lines += ["| mission | seed | result | worker | why |", "| --- | --- | --- | --- | --- |"]
        lines += [f"| {r.name} | {'' if r.seed is None else r.seed} | {r.result} | {r.worker} "
                  f"| {_cell(r.reason)} |" for r in failed]
    else:
        lines += ["None."]
    lines += ["", "## Plots", ""]
    for name, title, draw in PLOTS:
        draw(plots / f"{name}.png", rows, scores)
        lines += [f"### {title}", "", f"![{title}](plots/{name}.png)", ""]
    path = out / "summary.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _cell(text: str) -> str:
    return text.replace("|", "/").replace("\n", " ")[:300]


def _targets(scores: dict[str, dict]) -> list[dict]:
    return [t for s in scores.values() for t in s.get("targets", [])]


def _recall(path: Path, rows: list[CampaignRow], scores: dict[str, dict]) -> None:
    targets = _targets(scores)
    bands = recall_by_height([t["height_m"] for t in targets], [t["found"] for t in targets])
    labels = [f"{b.min_height_m:g}-{b.max_height_m:g} m" if b.max_height_m is not None
              else f"{b.min_height_m:g} m +" for b in bands]
    recall = [b.recall or 0.0 for b in bands]
    counts = [b.targets for b in bands]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    bars = ax.bar(labels, recall, color="#3b7dd8")
    for b, n in zip(bars, counts, strict=True):
        ax.annotate(f"n={n}", (b.get_x() + b.get_width() / 2, b.get_height()), ha="center",
                    va="bottom", fontsize=8)
    ax.set_ylim(0, 1.1)
    ax.set_xlabel("true target height above the seabed")
    ax.set_ylabel("found / true")
    _save(fig, path)


def _inspection(path: Path, rows: list[CampaignRow], scores: dict[str, dict]) -> None:
    d = [t["pass_distance_m"] for t in _targets(scores) if t.get("pass_distance_m") is not None]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    if d:
        ax.hist(d, bins=min(30, max(5, len(d))), color="#d8823b")
    ax.axvline(INSPECTED_WITHIN_M, color="k", ls="--", lw=1)
    ax.set_xlabel("closest pass at clearance depth to the true centre, m")
    ax.set_ylabel("targets")
    _save(fig, path)


def _coverage(path: Path, rows: list[CampaignRow], scores: dict[str, dict]) -> None:
    c = [r.coverage_pct for r in rows if r.coverage_pct is not None]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    if c:
        ax.hist(c, bins=min(30, max(5, len(c))), color="#3bd87d")
    ax.set_xlabel("coverage of the survey area in truth, %")
    ax.set_ylabel("missions")
    _save(fig, path)


def _speed(path: Path, rows: list[CampaignRow], scores: dict[str, dict]) -> None:
    flown = [r for r in rows if r.real_time_factor is not None]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    if flown:
        ax.scatter([r.wall_s for r in flown], [r.real_time_factor for r in flown],
                   c=["#3b7dd8" if r.passed else "#d83b3b" for r in flown], s=14)
    ax.set_xlabel("wall time of the mission, s")
    ax.set_ylabel("mission s per wall s")
    _save(fig, path)


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


PLOTS = (("recall", "Recall by target height", _recall),
         ("inspection", "Inspection passes' error in truth", _inspection),
         ("coverage", "Coverage in truth", _coverage),
         ("speed", "Real-time factor", _speed))
