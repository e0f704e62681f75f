"""`auv campaign` as a user runs it (issue 26): real missions on a real Dask cluster, local or
started separately; Ctrl-C, a rerun, a lost worker, a file that does not validate and a
mission that hangs. Every process a test starts carries a tag of its own in its environment,
so "nothing of it is left" is checked exactly, whatever else runs on the machine."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml

from campaign.fly import marked
from campaign.table import ROW_FILE
from tests.conftest import REPO, auv_command, child_env, free_port

pytestmark = pytest.mark.campaign

SMALL = REPO / "scenarios" / "small-box.yaml"
PAPER = REPO / "scenarios" / "paper-wreck.yaml"
TAG = "AUV_TEST_TAG"


class Tagged:
    """Processes started with this test's tag, and a check for any left."""

    def __init__(self, tmp: Path) -> None:
        self.tag = uuid.uuid4().hex
        self.tmp = tmp / "tmp"  # TMPDIR of everything started: missions' folders go here
        self.tmp.mkdir()
        self.started: list[subprocess.Popen] = []
        self.logs = tmp

    def env(self) -> dict[str, str]:
        return {**child_env(), TAG: self.tag, "TMPDIR": str(self.tmp)}

    def start(self, cmd: list[str], name: str) -> subprocess.Popen:
        log = (self.logs / f"{name}.log").open("w")
        p = subprocess.Popen(cmd, cwd=REPO, env=self.env(), stdin=subprocess.DEVNULL,
                             stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        self.started.append(p)
        return p

    def run(self, *args: str, timeout_s: float) -> subprocess.CompletedProcess:
        return subprocess.run(auv_command("campaign", *args), cwd=REPO, env=self.env(),
                              capture_output=True, text=True, timeout=timeout_s)

    def alive(self, exclude: set[int] = frozenset()) -> list[int]:
        return [p for p in marked(self.tag, TAG) if p not in exclude]

    def none_left(self, exclude: set[int] = frozenset(), within_s: float = 30.0) -> None:
        end = time.monotonic() + within_s
        while (left := self.alive(exclude)) and time.monotonic() < end:
            time.sleep(0.5)
        assert not left, [Path(f"/proc/{p}/cmdline").read_bytes()[:200] for p in left
                          if Path(f"/proc/{p}").exists()]
        assert not list(self.tmp.glob("auv-campaign-*")), list(self.tmp.iterdir())

    def stop_all(self) -> None:
        for p in self.started:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
        for pid in self.alive():
            os.kill(pid, signal.SIGKILL)


@pytest.fixture
def tagged(tmp_path: Path) -> Iterator[Tagged]:
    t = Tagged(tmp_path)
    try:
        yield t
    finally:
        t.stop_all()
        for log in sorted(tmp_path.glob("*.log")):
            print(f"----- {log.name} -----\n{log.read_text(errors='replace')[-3000:]}")


def rows(out: Path) -> list[dict]:
    with (out / "campaign.csv").open() as f:
        return list(csv.DictReader(f))


def renamed(src: Path, name: str, folder: Path) -> Path:
    data = yaml.safe_load(src.read_text())
    data["name"] = name
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def cluster(tagged: Tagged, names: tuple[str, ...], nanny: bool = True) -> tuple[str, dict]:
    """A Dask scheduler and workers started separately, as a user would, on loopback."""
    from distributed import Client

    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    py = [sys.executable, "-m", "dask"]
    tagged.start([*py, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                  "--no-dashboard"], "scheduler")
    workers = {n: tagged.start([*py, "worker", address, "--nworkers", "1", "--nthreads", "1",
                                "--name", n, "--no-dashboard",
                                *(() if nanny else ("--no-nanny",))], f"worker-{n}")
               for n in names}
    deadline = time.monotonic() + 60
    while True:
        try:
            with Client(address, timeout="5s") as c:
                c.wait_for_workers(len(names), timeout=60)
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.5)
    return address, workers


@pytest.mark.timeout(600)
def test_a_local_campaign_flies_and_scores_each_mission_into_one_table(tagged, tmp_path: Path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"name": "bad", "vehicle": {"speed": -1.0}}))
    out = tmp_path / "c"
    res = tagged.run(str(SMALL), str(bad), "--random", "1", "--seed", "1019", "--workers", "2",
                     "--out", str(out), timeout_s=540)
    print(res.stdout, res.stderr[-3000:])
    assert res.returncode == 1  # not every mission completed clean: the bad file
    got = rows(out)
    assert [r["name"] for r in got] == ["small-box", "bad", "world-1019"]
    small, invalid, world = got
    assert invalid["result"] == "invalid" and "vehicle.speed" in invalid["reason"]
    assert invalid["passed"] == "False" and invalid["worker"] == ""
    for r in (small, world):
        assert r["result"] == "completed" and r["passed"] == "True", r
        assert int(r["targets_true"]) == int(r["targets_inspected"]) >= 1
        assert float(r["real_time_factor"]) > 1.0 and r["worker"] != ""
        folder = out / r["name"]
        for f in ("report.json", "map.png", "score.json", ROW_FILE, "auv-run.txt"):
            assert (folder / f).stat().st_size > 0, f
        assert list((folder / "logs").glob("*.log"))
    assert world["seed"] == "1019" and float(world["drift_max_m"]) > 0.5  # the real ocean
    text = (out / "summary.md").read_text()
    assert text.startswith("# Campaign: 2 of 3 missions passed") and "| bad |" in text
    assert all((out / "plots" / f"{p}.png").exists()
               for p in ("recall", "inspection", "coverage", "speed"))
    assert "[2/2]" in res.stderr  # the progress, a line a mission off a terminal
    tagged.none_left()


@pytest.mark.timeout(600)
def test_a_campaign_on_a_cluster_started_separately_names_the_worker_of_each_mission(
        tagged, tmp_path: Path):
    address, workers = cluster(tagged, ("north", "south"))
    second = renamed(SMALL, "small-box-again", tmp_path)
    out = tmp_path / "c"
    res = tagged.run(str(SMALL), str(second), "--scheduler", address, "--out", str(out),
                     timeout_s=400)
    print(res.stdout, res.stderr[-3000:])
    assert res.returncode == 0
    got = rows(out)
    assert [r["name"] for r in got] == ["small-box", "small-box-again"]
    assert all(r["passed"] == "True" and r["worker"] in workers for r in got), got
    tagged.none_left(exclude={p.pid for p in tagged.started} | {
        c for p in tagged.started for c in children(p.pid)})


def children(pid: int) -> set[int]:
    """Every process under `pid` (a nanny's worker, say)."""
    found = set()
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                stat = (proc / "stat").read_text()
                ppid = int(stat[stat.rindex(")") + 2:].split()[1])
            except (OSError, ValueError):
                continue
            if ppid == pid:
                found |= {int(proc.name)} | children(int(proc.name))
    return found


def missions_running(tagged: Tagged) -> list[int]:
    """The `auv run` processes of this test's missions."""
    out = []
    for pid in tagged.alive():
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"runtime" in cmd and b"run" in cmd and b"--scenario" in cmd:
            out.append(pid)
    return out


def wait_for(what, within_s: float, every_s: float = 0.5):
    end = time.monotonic() + within_s
    while not (got := what()):
        assert time.monotonic() < end, "waited in vain"
        time.sleep(every_s)
    return got


@pytest.mark.timeout(600)
def test_ctrl_c_stops_every_mission_and_a_rerun_flies_only_what_is_missing(
        tagged, tmp_path: Path):
    out = tmp_path / "c"
    args = [str(SMALL), str(PAPER), str(renamed(PAPER, "paper-again", tmp_path)),
            "--workers", "2", "--out", str(out)]
    proc = tagged.start(auv_command("campaign", *args), "campaign")
    wait_for(lambda: (out / "small-box" / ROW_FILE).exists(), 300)
    wait_for(lambda: len(missions_running(tagged)) >= 2, 120)  # both papers in flight
    first = (out / "small-box" / ROW_FILE).read_bytes()
    os.killpg(proc.pid, signal.SIGINT)  # as Ctrl-C at a terminal: the whole group
    assert proc.wait(120) == 130
    tagged.none_left()
    assert [r["name"] for r in rows(out)] == ["small-box"]
    res = tagged.run(*args, timeout_s=400)
    print(res.stdout, res.stderr[-3000:])
    assert "1 already reported" in res.stderr and "2 to fly" in res.stderr
    assert (out / "small-box" / ROW_FILE).read_bytes() == first  # not flown again
    assert [r["name"] for r in rows(out)] == ["small-box", "paper-wreck", "paper-again"]
    assert res.returncode == 0
    tagged.none_left()


@pytest.mark.timeout(600)
def test_a_worker_lost_mid_mission_has_it_flown_again_elsewhere(tagged, tmp_path: Path):
    address, workers = cluster(tagged, ("east", "west"), nanny=False)
    out = tmp_path / "c"
    proc = tagged.start(auv_command("campaign", str(SMALL), "--scheduler", address, "--out",
                                    str(out)), "campaign")
    (run,) = wait_for(lambda: missions_running(tagged), 120)
    wait_for(lambda: len(children(run)) >= 4, 60)  # its router and services are up
    lost = next(n for n, w in workers.items() if run in children(w.pid))
    os.kill(workers[lost].pid, signal.SIGKILL)
    assert proc.wait(400) == 0
    (r,) = rows(out)
    assert r["attempts"] == "2" and r["passed"] == "True"
    assert r["worker"] == next(n for n in workers if n != lost)
    kept = {p.pid for p in tagged.started if p.poll() is None}
    tagged.none_left(exclude=kept | {c for pid in kept for c in children(pid)})


@pytest.mark.timeout(600)
def test_a_bad_file_and_a_hung_mission_are_rows_with_their_reasons_and_the_rest_complete(
        tagged, tmp_path: Path):
    missions = tmp_path / "missions"
    missions.mkdir()
    renamed(SMALL, "fine", missions)
    (missions / "broken.yaml").write_text("name: broken\nsurvey: [unclosed\n")
    renamed(SMALL, "hangs", missions)
    # its frontseat, the service whose end ends the mission, blocks in a call for ever
    launch = yaml.safe_load((REPO / "launch" / "default.yaml").read_text())
    for s in launch["services"]:
        if s["name"] == "frontseat":
            s["service"] = "tests.helpers.services:Stuck"
            s.pop("params", None)
    (missions / "hangs.launch.yaml").write_text(yaml.safe_dump(launch))
    out = tmp_path / "c"
    res = tagged.run(str(missions), "--workers", "2", "--limit", "60", "--out", str(out),
                     timeout_s=400)
    print(res.stdout, res.stderr[-3000:])
    assert res.returncode == 1
    got = {r["name"]: r for r in rows(out)}
    assert set(got) == {"fine", "broken", "hangs"}
    assert got["fine"]["result"] == "completed" and got["fine"]["passed"] == "True"
    assert got["broken"]["result"] == "invalid" and "YAML" in got["broken"]["reason"]
    assert got["hangs"]["result"] == "timeout" and "60 s" in got["hangs"]["reason"]
    assert list((out / "hangs" / "logs").glob("*.log"))  # its logs are kept
    tagged.none_left()
