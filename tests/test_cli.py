"""The advgrasp command line: every sub-command's help, the main paths and bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest

from console import advgrasp
from harness.cli.main import main


def run(*args, cwd=None):
    return advgrasp(*args, cwd=cwd)


def test_version_and_help_of_every_sub_command():
    assert run("--version").stdout.strip() == "advgrasp 0.1.0"
    for command in ("objects", "generators", "generate", "evaluate", "demo"):
        result = run(command, "--help")
        assert result.returncode == 0 and "usage: advgrasp " + command in result.stdout


def test_every_sub_commands_help_prints(capsys):
    """Every sub-command's help is formatted (a stray % in a help text raises in argparse)."""
    from harness.cli.main import build_parser

    commands = next(a for a in build_parser()._actions if a.dest == "command").choices
    assert {"attack", "run", "evaluate", "export"} <= set(commands)
    for command in commands:
        with pytest.raises(SystemExit) as stop:
            main([command, "--help"])
        assert stop.value.code == 0 and "usage: advgrasp " + command in capsys.readouterr().out


def test_objects_and_generators_listing(capsys):
    assert main(["objects", "--json"]) == 0
    names = [row["name"] for row in json.loads(capsys.readouterr().out)]
    assert {"mug", "duck", "teddy", "mustard_bottle", "random_urdfs/999"} <= set(names)
    assert main(["generators", "--json"]) == 0
    status = {r["name"]: r["status"] for r in json.loads(capsys.readouterr().out)}
    assert {"antipodal", "file", "three-finger", "hand-optim"} <= set(status)  # the built-ins (plugins may add more)
    assert set(status.values()) == {"ok"}


@pytest.fixture(scope="module")
def grasps_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "grasps.json"
    assert main(["generate", "tomato_soup_can", "--generator", "antipodal", "-n", "4", "--seed", "2",
                 "-o", str(path)]) == 0
    return path


def test_generate_then_evaluate_as_json_and_csv(grasps_file, tmp_path, capsys):
    capsys.readouterr()
    assert main(["evaluate", "tomato_soup_can", "--grasps", str(grasps_file), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 4 and {"id", "force_closure", "epsilon", "min_grip_force_N", "max_lift_mass_kg",
                               "lift_margin", "max_disturbance_N", "max_disturbance_torque_Nm"} <= set(rows[0])
    out = tmp_path / "m.csv"
    assert main(["evaluate", "tomato_soup_can", "--grasps", str(grasps_file), "-o", str(out)]) == 0
    import pandas as pd

    table = pd.read_csv(out)
    assert list(table["id"]) == [r["id"] for r in rows]
    assert np.allclose(table["min_grip_force_N"], [r["min_grip_force_N"] for r in rows])


def test_infinite_values_are_null_in_json(grasps_file, capsys):
    # frictionless contacts cannot hold anything: MinGF is infinite
    assert main(["evaluate", "tomato_soup_can", "--grasps", str(grasps_file), "--mu", "0", "--gamma", "0", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert all(r["min_grip_force_N"] is None and r["lift_margin"] == 0 for r in rows)


def test_overrides_change_the_physics(grasps_file, capsys):
    main(["evaluate", "tomato_soup_can", "--grasps", str(grasps_file), "--json"])
    base = json.loads(capsys.readouterr().out)
    main(["evaluate", "tomato_soup_can", "--grasps", str(grasps_file), "--mass", "0.698", "--json"])
    heavy = json.loads(capsys.readouterr().out)
    assert heavy[0]["min_grip_force_N"] == pytest.approx(2 * base[0]["min_grip_force_N"], rel=1e-6)


def bad_inputs(tmp, grasps):
    nan = tmp / "nan.obj"
    nan.write_text("v nan 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n")
    sheet = tmp / "sheet.obj"
    sheet.write_text("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\n")
    malformed = tmp / "malformed.json"
    malformed.write_text('{"schema": "advgrasp.grasps/1", "object": "x", "grasps": [{"id": 1}]}')
    unsupported = tmp / "part.xyz"
    unsupported.write_text("0 0 0\n")
    return {
        "missing file": (["evaluate", str(tmp / "missing.stl"), "--grasps", grasps], "no such file"),
        "unsupported format": (["evaluate", str(unsupported), "--grasps", grasps], "unsupported format"),
        "NaN vertices": (["evaluate", str(nan), "--grasps", grasps], "NaN"),
        "open mesh": (["evaluate", str(sheet), "--grasps", grasps], "open"),
        "unknown object": (["evaluate", "no_such_thing", "--grasps", grasps], "unknown object"),
        "unknown generator": (["generate", "mug", "--generator", "nope", "-o", str(tmp / "g.json")], "unknown generator"),
        "setting of the wrong type": (["generate", "mug", "--generator", "antipodal", "--set", "max_rounds=x", "-o",
                                       str(tmp / "g.json")], "a setting has a value of the wrong type"),
        "number setting given text": (["generate", "mug", "--generator", "hand-optim", "--set", "press_m=abc", "-o",
                                       str(tmp / "g.json")], "press_m='abc': expected a number"),
        "integer setting given true": (["generate", "mug", "--generator", "antipodal", "--set", "approaches=true",
                                        "-o", str(tmp / "g.json")], "approaches=True: expected an integer"),
        "malformed grasps": (["evaluate", "mug", "--grasps", str(malformed)], "missing 'gripper'"),
        "negative mass": (["evaluate", "mug", "--grasps", grasps, "--mass", "-1"], "mass must be"),
        "negative friction": (["evaluate", "mug", "--grasps", grasps, "--mu", "-0.5"], "mu must be"),
        "bad -n": (["generate", "mug", "--generator", "antipodal", "-n", "0", "-o", str(tmp / "g.json")], "-n"),
    }


def test_bad_input_gives_one_line_and_a_non_zero_exit(grasps_file, tmp_path):
    for label, (args, message) in bad_inputs(tmp_path, str(grasps_file)).items():
        result = run(*args)
        assert result.returncode == 2, label
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("advgrasp: error:") and message in lines[0], (label, lines)
        assert "Traceback" not in result.stderr and result.stdout == "", label


def test_nothing_already_written_is_lost(grasps_file, tmp_path):
    out = tmp_path / "metrics.csv"
    out.write_text("precious\n")
    result = run("evaluate", "no_such_thing", "--grasps", str(grasps_file), "-o", str(out))
    assert result.returncode == 2 and out.read_text() == "precious\n"
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.csv"]  # no temporary left behind


def test_usage_errors_are_one_line_too():
    result = run("evaluate", "mug")
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1
    assert "--grasps" in result.stderr


def test_module_entry_point():
    result = subprocess.run([sys.executable, "-m", "harness.cli.main", "--version"], capture_output=True, text=True)
    assert result.stdout.strip() == "advgrasp 0.1.0"
