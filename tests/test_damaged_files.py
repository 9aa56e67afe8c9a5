"""Files read back are checked before they are trusted (issue 27, deliverable 1): a damaged
checkpoint resumes from the one before it or restarts the search, a damaged suite index is
rebuilt from the run directories, each with a one-line warning that says what was lost."""

import io
import json

import pytest

from attacks.recipe import AdvGrasp, AttackConfig, GeneratorSpec
from harness.cli.main import main
from harness.generation import make_generator
from harness.objects import load_object
from harness.suite.events import DONE
from harness.suite.index import INDEX_JSON
from harness.suite.progress import Progress
from harness.suite.orchestrator import make_executor, run_suite
from harness.suite.spec import load_suite
from test_suite_runs import suite_file

SPEC = GeneratorSpec("antipodal", {}, 3, 0)
ATTACK = ["attack", "mug", "--generator", "antipodal", "-n", "3", "--iterations", "40", "--no-sim", "--no-replan"]


@pytest.fixture(scope="module")
def mug():
    obj = load_object("mug")
    return obj, list(make_generator("antipodal").generate(obj, 3, 0).grasps)


def interrupted(mug, run_dir, at=30, every=10):
    """A run of 40 evaluations stopped at ``at``, before its checkpoint there (checkpoints every
    ``every``: the last at 20, the one before it at 10)."""
    def stop(done, total, best):
        if done == at:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        AdvGrasp(AttackConfig(iterations=40, checkpoint_every=every, replan=False)).run(*mug, 0, run_dir, SPEC,
                                                                                         progress=stop)


def resumed(mug, run_dir):
    return AdvGrasp(AttackConfig(iterations=40, checkpoint_every=10, replan=False)).run(*mug, 0, run_dir, SPEC)


@pytest.fixture(scope="module")
def whole(mug, tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("whole") / "run"
    resumed(mug, run_dir)
    return run_dir


def same_result(a, b):
    for name in ("results.json", "adversarial.obj", "history.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


@pytest.mark.parametrize("damage", ["truncated", "bit flip"])
def test_a_damaged_checkpoint_resumes_from_the_one_before_it(mug, whole, tmp_path, capsys, damage):
    run_dir = tmp_path / "run"
    interrupted(mug, run_dir)
    path = run_dir / "checkpoint.json"
    data = path.read_bytes()
    if damage == "truncated":
        path.write_bytes(data[:100])
    else:  # a digit of a number changed: still JSON, no longer what was written
        at = data.index(b'"evaluations": 20') + len(b'"evaluations": 2')
        path.write_bytes(data[:at] + b"5" + data[at + 1:])
    resumed(mug, run_dir)
    warnings = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert len(warnings) == 1 and "checkpoint.json is damaged" in warnings[0]
    assert "resuming from checkpoint.previous.json at 10 evaluations (10 evaluations lost)" in warnings[0]
    same_result(whole, run_dir)


def test_with_both_checkpoints_damaged_the_search_restarts(mug, whole, tmp_path, capsys):
    run_dir = tmp_path / "run"
    interrupted(mug, run_dir)
    for name in ("checkpoint.json", "checkpoint.previous.json"):
        (run_dir / name).write_text("{")
    resumed(mug, run_dir)
    warnings = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert len(warnings) == 1 and "restarting the search from the start (20 evaluations lost)" in warnings[0]
    same_result(whole, run_dir)


def test_a_cut_history_restarts_the_search(mug, whole, tmp_path, capsys):
    run_dir = tmp_path / "run"
    interrupted(mug, run_dir)
    history = (run_dir / "history.csv").read_bytes()
    (run_dir / "history.csv").write_bytes(history[: len(history) // 2])
    resumed(mug, run_dir)
    assert "history.csv holds" in capsys.readouterr().err
    same_result(whole, run_dir)


def test_a_truncated_checkpoint_is_no_traceback_from_the_command_line(tmp_path, capsys):
    """First-use mistake: ``head -c 100`` of checkpoint.json, then the same attack command: on
    main a JSONDecodeError traceback and exit 1."""
    run_dir = tmp_path / "run"
    assert main([*ATTACK, "-o", str(run_dir)]) == 0
    record = json.loads((run_dir / "results.json").read_text())
    record["status"] = "running"  # as a kill -9 during the search leaves it
    (run_dir / "results.json").write_text(json.dumps(record))
    (run_dir / "checkpoint.json").write_text('{"fingerprint": "' + record["fingerprint"] + '", "state": {"evalu')
    capsys.readouterr()
    assert main([*ATTACK, "-o", str(run_dir)]) == 0
    err = capsys.readouterr().err
    assert "Traceback" not in err and "checkpoint.json is damaged (not readable JSON" in err
    assert json.loads((run_dir / "results.json").read_text())["status"] == "complete"


def test_a_damaged_index_is_rebuilt_and_complete_runs_are_not_run_again(tmp_path, capsys):
    """First-use mistake: a truncated index.json; on main the suite ran every job again."""
    path = suite_file(tmp_path, seeds=(0, 1), iterations=10)
    suite = load_suite(path)
    first = run_suite(suite, make_executor("local", 1), progress=Progress(io.StringIO()))
    index = suite.output / INDEX_JSON
    assert first.count(DONE) == 2, index.read_text()  # both jobs ran whole before the damage
    index.write_bytes(index.read_bytes()[:150])
    before = {p: p.stat().st_mtime_ns for p in suite.output.glob("runs/*/results.json")}
    capsys.readouterr()
    shown = io.StringIO()
    outcome = run_suite(suite, make_executor("local", 1), progress=Progress(shown))
    warnings = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert len(warnings) == 1 and "index.json is damaged" in warnings[0] and "2 of 2 jobs complete" in warnings[0]
    assert "2 jobs, 2 done before, 0 to run" in shown.getvalue()
    assert outcome.count(DONE) == 2
    assert {p: p.stat().st_mtime_ns for p in suite.output.glob("runs/*/results.json")} == before  # not rerun
    assert json.loads(index.read_text())["counts"]["done"] == 2


def truncated(data: bytes) -> bytes:
    return data[: len(data) // 2]


def flipped(data: bytes) -> bytes:
    """One bit flipped in the middle of the file."""
    middle = len(data) // 2
    return data[:middle] + bytes([data[middle] ^ 0x10]) + data[middle + 1:]


@pytest.mark.parametrize("damage", [truncated, flipped])
def test_damaged_run_files_are_one_clean_error_and_left_in_place(whole, tmp_path, damage):
    import shutil

    from attacks.run_directory import RunDirectory
    from harness.errors import AdvGraspError
    from harness.grasps import load_grasps

    run_dir = tmp_path / "run"
    shutil.copytree(whole, run_dir)
    obj = load_object("mug").refined(AttackConfig().max_edge_m)
    readers = {"deformation.npz": lambda: RunDirectory(run_dir).read_deformation(obj.vertices, obj.faces),
               "grasps.json": lambda: load_grasps(run_dir / "grasps.json")}
    for name, read in readers.items():
        path = run_dir / name
        path.write_bytes(damage(path.read_bytes()))
        try:
            read()  # a flipped bit inside a number of a grasps file still reads: it has no checksum
        except AdvGraspError as err:
            assert str(path) in str(err) and "\n" not in str(err)
        assert path.is_file()
    path = run_dir / "results.json"
    path.write_bytes(truncated(path.read_bytes()))
    with pytest.raises(AdvGraspError, match="not readable JSON"):
        RunDirectory(run_dir).results()
    assert path.is_file()


@pytest.mark.parametrize("damage", [truncated, flipped])
def test_a_damaged_cache_entry_is_made_again(tmp_path, monkeypatch, damage):
    import trimesh

    from harness.simulation.decomposition import decompose

    box = trimesh.creation.box((0.05, 0.04, 0.1))
    first = decompose(box.vertices, box.faces, "fast", cache_dir=tmp_path)
    (entry,) = tmp_path.glob("*.npz")
    entry.write_bytes(damage(entry.read_bytes()))
    again = decompose(box.vertices, box.faces, "fast", cache_dir=tmp_path)
    assert again.record["cache"] == "miss" and len(again) == len(first)
    assert decompose(box.vertices, box.faces, "fast", cache_dir=tmp_path).record["cache"] == "hit"
