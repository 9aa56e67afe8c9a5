"""The worked example suite (examples/): it passes with plain ``pytest examples/`` and prints its
summary; the deliberately weak planner beside it fails, naming the object, the figure and the
threshold; and ``pytest`` with no arguments still collects tests/ alone. Quick searches here."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def run_pytest(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_the_example_suite_passes_and_lists_each_object_and_generator_before_and_after():
    done = run_pytest("examples/", "--advgrasp-quick")
    assert done.returncode == 0, done.stdout + done.stderr
    section = done.stdout.split("= advgrasp =")[1].splitlines()
    for case in ("mustard_bottle-antipodal-2mm-s0", "mustard_bottle-antipodal-5mm-s0",
                 "toys-cylinder-antipodal-2mm-s0", "toys-cylinder-antipodal-5mm-s0"):
        line = next(x for x in section if x.startswith(case + " "))
        assert " held " in line and "% → " in line and line.endswith("PASSED"), line
    assert "7 passed" in done.stdout


@pytest.mark.slow
def test_the_weak_planner_fails_the_suite_naming_the_object_the_figure_and_the_threshold():
    # off-centre grasps slip on the small cylinder; the mustard bottle's are still held at F_max
    done = run_pytest("examples/weak_planner", "--advgrasp-quick")
    assert done.returncode == 1, done.stdout + done.stderr
    assert re.search(r"^toys/cylinder \(off-centre, 2 mm budget, seed 0\): sim_success_rate_after [0-9.]+, "
                     r"required ≥ 0\.75$", done.stdout, re.MULTILINE), done.stdout
    section = done.stdout.split("= advgrasp =")[1].splitlines()
    assert next(x for x in section if x.startswith("mustard_bottle-off-centre-2mm-s0 ")).endswith("PASSED")
    assert "Traceback" not in done.stdout and "1 failed, 1 passed" in done.stdout


@pytest.mark.slow
def test_pytest_without_arguments_collects_only_the_projects_tests():
    done = run_pytest("--collect-only", "-q")
    assert done.returncode == 0, done.stdout + done.stderr
    collected = [line for line in done.stdout.splitlines() if "::" in line]
    assert collected and all(line.startswith("tests/") for line in collected)
