"""Suites that run: a local pool and a Dask LocalCluster giving the same results, a job that
fails or a worker that is killed costing only that job, Ctrl-C keeping what was done, and the
re-run that finishes the rest. The mug with 3 grasps and a few evaluations per job."""

import glob
import io
import json
import os
import signal
import subprocess
import textwrap
import threading
import time
from pathlib import Path

import pytest

from console import ADVGRASP
from harness.suite.events import DONE, FAILED, INTERRUPTED
from harness.suite.index import INDEX_JSON, PENDING
from harness.suite.progress import Progress
from harness.suite.orchestrator import make_executor, run_suite
from harness.suite.spec import load_suite


def suite_file(tmp_path: Path, seeds=(0, 1), iterations=20, budgets="budget_m = 0.002", trials=False,
               checkpoint_every=40) -> Path:
    path = tmp_path / "suite.toml"
    path.write_text(textwrap.dedent(f"""\
        [suite]
        name = "tiny"
        output = "out"
        seeds = {list(seeds)}

        [[objects]]
        name = "mug"

        [[generators]]
        name = "antipodal"
        n = 3

        [[attacks]]
        search = "annealing"
        iterations = {iterations}
        checkpoint_every = {checkpoint_every}
        replan = false
        """) + budgets + "\n" + (SMALL_PHYSICS_STAGE if trials else SIMULATION_OFF))
    return path


#: most of these suites test the orchestration (workers, kills, Ctrl-C): trials would only lengthen
#: each job (the trials and the physics stage are tested with the attack itself)
SIMULATION_OFF = "\n[simulation]\nenabled = false\n"
#: and those with trials keep the physics stage small: two candidates, two rounds
SMALL_PHYSICS_STAGE = "physics = { candidates = 2, rounds = 2 }\n"


def run(path: Path, kind="local", workers=2, output=None):
    suite = load_suite(path, output)
    return suite, run_suite(suite, make_executor(kind, workers), progress=Progress(io.StringIO()))


def index_rows(suite) -> dict:
    return {row["id"]: row for row in json.loads((suite.output / INDEX_JSON).read_text())["jobs"]}


def results(run_dir: Path) -> dict:
    return json.loads((run_dir / "results.json").read_text())


def test_a_failing_job_is_recorded_and_the_others_run(tmp_path):
    # 30 mm is more than a tenth of the mug's smallest extent: that job is refused by the recipe
    path = suite_file(tmp_path, seeds=(0,), budgets="budgets_m = [0.002, 0.03]")
    suite, outcome = run(path)
    rows = index_rows(suite)
    good, bad = "mug.antipodal.annealing.2mm.s0", "mug.antipodal.annealing.30mm.s0"
    assert rows[good]["status"] == DONE and results(suite.output / rows[good]["run_dir"])["status"] == "complete"
    assert rows[bad]["status"] == FAILED and "too small for a 30 mm budget" in rows[bad]["error"]
    assert rows[bad]["traceback"] is None  # a user's mistake, not a bug
    assert outcome.count(DONE) == 1 and outcome.run_dirs() == [suite.output / rows[good]["run_dir"]]


@pytest.mark.slow
def test_a_local_pool_and_a_dask_cluster_give_the_same_results(tmp_path):
    path = suite_file(tmp_path, trials=True)  # the trials and the physics stage too
    local, _ = run(path, "local", output=tmp_path / "local")
    dask, _ = run(path, "dask", output=tmp_path / "dask")
    rows = index_rows(dask)
    assert {row["status"] for row in rows.values()} == {DONE}
    assert all(row["worker"].startswith("tcp://") for row in rows.values())
    for job_id, row in index_rows(local).items():
        a, b = results(local.output / row["run_dir"]), results(dask.output / rows[job_id]["run_dir"])
        assert a["summary"] == b["summary"] and a["grasps"] == b["grasps"] and a["deformation"] == b["deformation"]
        assert a == b, job_id  # the whole record: same seeds, same figures
        assert (local.output / row["run_dir"] / "adversarial.obj").read_bytes() == \
            (dask.output / row["run_dir"] / "adversarial.obj").read_bytes()


def kill_the_first_job_with_a_checkpoint(suite, killed: list, finished: threading.Event) -> None:
    """(A thread.) Wait until a running job has written a checkpoint, then kill its process."""
    while not finished.is_set():
        checkpoints = glob.glob(str(suite.output / "runs" / "*" / "checkpoint.json"))
        if checkpoints and (suite.output / INDEX_JSON).is_file():
            job_id = Path(checkpoints[0]).parent.name
            row = index_rows(suite)[job_id]
            if row["status"] == "running" and row["pid"]:
                os.kill(row["pid"], signal.SIGKILL)
                killed.append(job_id)
                return
        time.sleep(0.05)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["local", "dask"])
def test_a_killed_worker_costs_only_its_job_which_a_rerun_completes(tmp_path, kind):
    path = suite_file(tmp_path, seeds=(0, 1, 2), iterations=40, checkpoint_every=10)
    suite = load_suite(path)
    killed: list = []
    finished = threading.Event()
    killer = threading.Thread(target=kill_the_first_job_with_a_checkpoint, args=(suite, killed, finished))
    killer.start()
    try:
        run(path, kind)
    finally:
        finished.set()
        killer.join()
    rows = index_rows(suite)
    assert len(killed) == 1
    assert rows[killed[0]]["status"] == FAILED and "died" in rows[killed[0]]["error"]
    assert all(row["status"] == DONE for job_id, row in rows.items() if job_id != killed[0])
    assert (suite.output / "runs" / killed[0] / "checkpoint.json").is_file()

    _, again = run(path, kind)
    assert again.count(DONE) == 3
    finished = results(suite.output / "runs" / killed[0])
    assert finished["status"] == "complete" and finished["search"]["evaluations"] == 40


@pytest.mark.slow
def test_ctrl_c_keeps_what_was_done_and_the_index_says_what_was_pending(tmp_path):
    path = suite_file(tmp_path, seeds=(0, 1, 2), iterations=40, checkpoint_every=10)
    output = tmp_path / "out"
    # A terminal's process takes Ctrl-C; one started in the background by a non-interactive shell
    # (as CI may start the tests) inherits SIGINT ignored, so restore the default first.
    process = subprocess.Popen([ADVGRASP, "run", str(path), "--workers", "2"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, start_new_session=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while not glob.glob(str(output / "runs" / "*" / "checkpoint.json")) and process.poll() is None \
            and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole process group
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert "interrupted; what was done is kept" in err and "Traceback" not in err
    statuses = [row["status"] for row in json.loads((output / INDEX_JSON).read_text())["jobs"]]
    assert statuses.count(INTERRUPTED) == 2 and statuses.count(PENDING) == 1
    assert len(glob.glob(str(output / "runs" / "*" / "checkpoint.json"))) >= 1

    again = subprocess.run([ADVGRASP, "run", str(path), "--workers", "2"], capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    assert [row["status"] for row in json.loads((output / INDEX_JSON).read_text())["jobs"]] == [DONE] * 3
    assert not glob.glob(str(output / "runs" / "*" / "checkpoint.json"))


@pytest.mark.slow
def test_the_demo_is_a_suite_that_ends_with_tables_and_the_report(tmp_path):
    out = tmp_path / "demo"
    result = subprocess.run([ADVGRASP, "demo", "--quick", "--objects", "mug", "-n", "2", "--iterations", "10",
                             "-o", str(out)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "mug: " in result.stdout and "three-finger" in result.stdout and "median MinGF N" in result.stdout
    assert "report: " in result.stdout
    statuses = {row["id"]: row["status"] for row in json.loads((out / INDEX_JSON).read_text())["jobs"]}
    assert statuses == {"mug.antipodal.annealing.2mm.s0": DONE, "mug.three-finger.annealing.2mm.s0": DONE}
    again = subprocess.run([ADVGRASP, "demo", "--quick", "--objects", "mug", "-n", "2", "--iterations", "10",
                            "-o", str(out)], capture_output=True, text=True)
    assert again.returncode == 0 and "2 done before, 0 to run" in again.stderr
