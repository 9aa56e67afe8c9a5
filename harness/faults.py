"""Fault injection: kill -9 a command at a seeded random moment, run it again, and compare what
it leaves with an uninterrupted run (issue 27; tests/test_fault_injection.py and
benchmarks/fault_injection.py use it).

A kill point is a delay after the start, drawn uniformly over most of the uninterrupted run's
length, so that over many points every phase is hit — loading and planning, the search, the trials, the
writing of the run directory. After the kill, every file the command left is read back (files
lost: one that does not parse); then the same command runs again (it must exit 0, print no
traceback, and leave the same files, bit for bit, as the uninterrupted run). A results.json
records the commit of the checkout it ran from, so a campaign runs from a checkout no one edits
or commits to meanwhile.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: the files of a run directory that must come out identical, bit for bit
COMPARED = ("results.json", "adversarial.obj", "original.obj", "grasps.json", "history.csv", "deformation.npz")

#: the suite the campaigns kill: the mug, 3 grasps, two seeds (two jobs for two workers), no trials
SUITE = """\
[suite]
name = "faults"
output = "out"
seeds = [0, 1]
[[objects]]
name = "mug"
[[generators]]
name = "antipodal"
n = 3
[[attacks]]
budget_m = 0.002
iterations = 30
checkpoint_every = 10
replan = false
physics = { candidates = 2, rounds = 2 }
[simulation.bullet]
iterations = 50
"""


def attack_command(advgrasp: str, out: Path, trials: bool = True) -> list[str]:
    """A short attack on the mug that checkpoints often (trials at 50 solver iterations)."""
    sim = ["--solver-iterations", "50"] if trials else ["--no-sim"]
    return [advgrasp, "attack", "mug", "--generator", "antipodal", "-n", "2", "--iterations", "30", "--no-replan",
            "--checkpoint-every", "10", *sim, "-o", str(out)]


def reference(command: list[str], folder: Path, env: dict | None = None) -> tuple[dict[str, bytes], float]:
    """The compared files of an uninterrupted run and its length, s. The command runs once
    before, so that the caches are warm for it as for every resumed run (a decomposition's
    record says whether it came from the cache)."""
    for _ in range(2):
        if folder.exists():
            shutil.rmtree(folder)
        start = time.perf_counter()
        done = subprocess.run(command, capture_output=True, text=True, env=env)
        if done.returncode:
            raise RuntimeError(f"the uninterrupted run failed: {done.stderr.strip()}")
    return run_files(folder), time.perf_counter() - start


def suite_command(advgrasp: str, folder: Path) -> tuple[list[str], Path]:
    """:data:`SUITE` written into ``folder``, the command that runs it on two workers, and its output."""
    (folder / "suite.toml").write_text(SUITE)
    return [advgrasp, "run", str(folder / "suite.toml"), "--workers", "2"], folder / "out"


@dataclass(frozen=True)
class KillPoint:
    """One kill and resume.

    delay_s : when the kill came, after the start; killed : the command was still running then
    phase : where it was, as its files tell (``start``, ``search``, ``finish``, ``done``)
    resumed_status : the exit status of the same command run again
    identical : every compared file equals the uninterrupted run's
    tracebacks : tracebacks printed by the killed and the resumed command
    lost : files left unreadable by the kill
    """

    delay_s: float
    killed: bool
    phase: str
    resumed_status: int
    identical: bool
    tracebacks: int
    lost: tuple[str, ...] = field(default_factory=tuple)


def run_files(folder: Path) -> dict[str, bytes]:
    """The compared files of every run directory under ``folder`` (itself one, or a suite's)."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.name in COMPARED and p.is_file()}


def unreadable(folder: Path) -> list[str]:
    """The files under ``folder`` that do not read back whole (temporary files of a cut write,
    ``.NAME.*.tmp``, are no files of the run and are left out)."""
    import trimesh

    bad = []
    for path in sorted(folder.rglob("*")):
        if not path.is_file() or (path.name.startswith(".") and path.name.endswith(".tmp")):
            continue
        try:
            if path.suffix == ".json":
                json.loads(path.read_bytes())
            elif path.suffix == ".obj":
                if len(trimesh.load(path, process=False, force="mesh").faces) == 0:
                    raise ValueError("no faces")
            elif path.suffix == ".npz":
                with np.load(path) as data:
                    [data[k] for k in data.files]
            elif path.suffix == ".csv":
                path.read_text().splitlines()
        except Exception:  # any failure to read back is a lost file
            bad.append(str(path.relative_to(folder)))
    return bad


def phase_of(folder: Path) -> str:
    """Where a killed attack (or suite) was, from the run directories it left."""
    results = list(folder.rglob("results.json"))
    if not results:
        return "start"
    statuses = []
    for path in results:
        try:
            statuses.append(json.loads(path.read_bytes()).get("status"))
        except ValueError:
            statuses.append(None)
    if all(s == "complete" for s in statuses):
        return "done"
    if any((p.parent / "checkpoint.json").is_file() or (p.parent / "history.csv").is_file() for p in results):
        return "search or finish"
    return "setup"


def kill_and_resume(command: list[str], folder: Path, delay_s: float, reference: dict[str, bytes],
                    env: dict | None = None) -> KillPoint:
    """Start ``command`` (which writes under ``folder``), kill -9 its process group after
    ``delay_s``, read back what it left, run it again and compare with ``reference``."""
    first = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                             start_new_session=True, env=env)
    try:
        first.wait(timeout=delay_s)
        killed = False
    except subprocess.TimeoutExpired:
        os.killpg(first.pid, signal.SIGKILL)
        killed = True
    _, first_err = first.communicate()
    time.sleep(0.2)  # the pool's workers, in the same group, are gone too
    lost = tuple(unreadable(folder)) if folder.exists() else ()
    phase = phase_of(folder) if folder.exists() else "start"
    again = subprocess.run(command, capture_output=True, text=True, env=env)
    tracebacks = first_err.count("Traceback") + again.stderr.count("Traceback")
    return KillPoint(delay_s, killed, phase, again.returncode, run_files(folder) == reference, tracebacks, lost)


#: kill points fall in the first this much of the uninterrupted run's length (runs vary in
#: length with the machine's load; a point past the end kills nothing)
KILL_SPAN = 0.8


def kill_points(seed: int, n: int, length_s: float) -> list[float]:
    """``n`` seeded delays, uniform over the first :data:`KILL_SPAN` of a run of ``length_s``."""
    return sorted(float(d) for d in np.random.default_rng(seed).uniform(0.0, KILL_SPAN * length_s, n))
