"""The plugin's command-line options (their own ``advgrasp`` group) and their validated values."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

#: where saved runs live, under the rootdir, unless ``--advgrasp-baselines`` or the
#: ``advgrasp_baselines`` ini setting says otherwise
DEFAULT_BASELINES = Path(".advgrasp") / "baselines"
NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")


def add_options(parser: pytest.Parser) -> None:
    group = parser.getgroup("advgrasp", "advgrasp robustness suites")
    group.addoption("--advgrasp-report", metavar="DIR",
                    help="write the session's attack run directories (DIR/runs), its record (DIR/session.json) "
                         "and its HTML report to DIR")
    group.addoption("--advgrasp-seed", type=int, metavar="S",
                    help="run every @pytest.mark.advgrasp case with seed S instead of the marker's seeds, and "
                         "use S where a test passes no seed (default 0)")
    group.addoption("--advgrasp-quick", action="store_true",
                    help="smaller searches for a fast local run: every attack stops after "
                         "a few dozen objective evaluations, and its physics stage screens 2 candidates "
                         "and refines for 3 rounds")
    group.addoption("--advgrasp-save", metavar="NAME",
                    help="save the session's figures as the baseline NAME (see --advgrasp-baselines)")
    group.addoption("--advgrasp-compare", metavar="NAME",
                    help="compare the session's figures with the saved baseline NAME")
    group.addoption("--advgrasp-compare-fail", metavar="METRIC:PCT", action="append", default=[],
                    help="fail the session when METRIC (a summary figure, e.g. sim_success_rate_after) of any "
                         "case got worse than the compared baseline by more than PCT per cent (repeatable)")
    group.addoption("--advgrasp-baselines", metavar="DIR",
                    help=f"where saved baselines live (default: {DEFAULT_BASELINES} under the rootdir)")
    parser.addini("advgrasp_baselines", f"where saved advgrasp baselines live, relative to the ini file "
                                        f"(default: {DEFAULT_BASELINES} under the rootdir)")


@dataclass(frozen=True)
class Threshold:
    """``--advgrasp-compare-fail METRIC:PCT``: the largest worsening of a figure allowed, per cent."""

    metric: str
    percent: float

    @classmethod
    def parse(cls, text: str) -> "Threshold":
        metric, sep, percent = text.partition(":")
        try:
            value = float(percent.strip().rstrip("%"))
        except ValueError:
            value = math.nan
        if not sep or not metric.strip() or not (math.isfinite(value) and value >= 0):
            raise pytest.UsageError(f"--advgrasp-compare-fail {text!r}: expected METRIC:PCT with PCT a number "
                                    "≥ 0, e.g. sim_success_rate_after:10")
        return cls(metric.strip(), value)

    def __str__(self) -> str:
        return f"{self.metric}:{self.percent:g}%"


@dataclass(frozen=True)
class PluginOptions:
    """The options, checked (a mistake is a ``pytest.UsageError`` that says what to write).

    report_dir : absolute, or ``None``; baselines_dir : absolute
    seed : the session's seed, or ``None`` (the markers' seeds; 0 where a test gives none)
    """

    report_dir: Path | None
    seed: int | None
    quick: bool
    save: str | None
    compare: str | None
    compare_fail: tuple[Threshold, ...]
    baselines_dir: Path

    @classmethod
    def from_config(cls, config: pytest.Config) -> "PluginOptions":
        get = config.getoption
        here = config.invocation_params.dir
        seed = get("advgrasp_seed")
        if seed is not None and seed < 0:
            raise pytest.UsageError(f"--advgrasp-seed must be ≥ 0, not {seed}")
        for option in ("save", "compare"):
            name = get(f"advgrasp_{option}")
            if name is not None and not NAME.match(name):
                raise pytest.UsageError(f"--advgrasp-{option} {name!r}: a baseline's name is a file name (letters, "
                                        "digits, '.', '_' and '-'); --advgrasp-baselines says where they live")
        thresholds = tuple(Threshold.parse(t) for t in get("advgrasp_compare_fail"))
        if thresholds and get("advgrasp_compare") is None:
            raise pytest.UsageError("--advgrasp-compare-fail needs --advgrasp-compare NAME: the saved baseline "
                                    "to compare with")
        report = get("advgrasp_report")
        return cls(
            report_dir=(here / report).resolve() if report else None,
            seed=seed,
            quick=bool(get("advgrasp_quick")),
            save=get("advgrasp_save"),
            compare=get("advgrasp_compare"),
            compare_fail=thresholds,
            baselines_dir=_baselines_dir(config),
        )


def _baselines_dir(config: pytest.Config) -> Path:
    option = config.getoption("advgrasp_baselines")
    if option:
        return (config.invocation_params.dir / option).resolve()
    ini = config.getini("advgrasp_baselines")
    if ini:
        base = config.inipath.parent if config.inipath else config.rootpath
        return (base / ini).resolve()
    return config.rootpath / DEFAULT_BASELINES
