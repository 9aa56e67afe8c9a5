"""Every place that states a simulated success rate counts the same trials the same way: the
trials that blew up left out and counted apart, those that could not start counted as failures."""

import pandas as pd
import pytest

from attacks.recipe import summarise
from harness.physics import METRIC_NAMES
from harness.pytest_plugin.facade import evaluation_figures
from harness.simulation.tally import tally
from reports.tables import outcomes


def trial(outcome, success=None, unstable=False):
    return {"sim_success": outcome == "held" if success is None else success, "sim_unstable": unstable,
            "sim_outcome": outcome}


#: held 2 of 6 that did not blow up (4 judged, one started in collision, one had no force)
TRIALS = [trial("held"), trial("slipped"), trial("dropped"), trial("held"), trial("unstable", False, True),
          trial("start_collision"), trial("no_force")]
#: a static-hand check (no outcome) that held, and a record without a trial
OTHERS = [{"sim_success": True, "sim_unstable": False}, {}]


def metrics(lift_margin=2.0):
    return {**{name: 1.0 for name in METRIC_NAMES}, "force_closure": True, "lift_margin": lift_margin}


def test_the_tally_counts_verdicts_and_keeps_the_rest_apart():
    counts = tally(TRIALS + OTHERS)
    assert (counts.verdicts, counts.unstable, counts.not_run) == (5, 1, 2)
    assert counts.success_rate == pytest.approx(3 / 7)  # the static-hand check held too
    assert tally([trial("unstable", False, True), trial("start_collision")]).success_rate == 0.0
    assert tally([trial("unstable", False, True)]).success_rate is None
    # a results file from before outcomes were recorded: the unstable flag decides
    assert tally([{"sim_success": False, "sim_unstable": True}, {"sim_success": True}]).success_rate == 1.0


def test_the_attack_summary_the_report_and_the_plugin_count_alike():
    records = [{"id": f"g{i}", "before": {**metrics(), **t}, "after": {**metrics(0.5), **t},
                "after_com_only": metrics()} for i, t in enumerate(TRIALS + OTHERS[:1])]
    expected = tally(TRIALS + OTHERS[:1])

    summary = summarise(records, simulated=True)
    for phase in ("before", "after"):
        assert summary[f"sim_success_rate_{phase}"] == pytest.approx(expected.success_rate)
        assert (summary[f"sim_unstable_{phase}"], summary[f"sim_not_run_{phase}"]) == (1, 2)

    figures = evaluation_figures([{**metrics(), **t} for t in TRIALS + OTHERS[:1]], simulated=True)
    assert figures["sim_success_rate"] == pytest.approx(expected.success_rate)
    assert (figures["sim_unstable"], figures["sim_not_run"]) == (1, 2)

    pairs = pd.DataFrame([{"sim_success_before": t.get("sim_success"), "sim_unstable_before": t.get("sim_unstable"),
                           "sim_outcome_before": t.get("sim_outcome"), "force_closure_before": True,
                           "lift_margin_before": 2.0} for t in TRIALS + OTHERS[:1]])
    pairs = pairs.astype({"sim_success_before": "boolean", "sim_unstable_before": "boolean",
                          "sim_outcome_before": "string"})
    table = outcomes(pairs, "before")
    assert table["sim_success_rate"].mean() == pytest.approx(expected.success_rate)
    assert (table["sim_unstable"].sum(), table["sim_not_run"].sum()) == (1, 2)
