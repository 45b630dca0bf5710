"""Words from data: every number README.md states about the thesis's best laws, checked against a fresh assessment
(best-of-each and the three laws' stability margins) at its printed precision, and every command named where the
README and docs/cli.md list them."""

import re
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
LAWS = ("ndi-pi", "smc-pi", "do-smc-p")
POINTS = ("climb", "cruise", "descent", "approach")


@pytest.fixture(scope="module")
def fresh():
    from harness.assess.campaigns import backend_factory, run_campaigns
    from harness.assess.design_card import cell_text
    from harness.assess.grading import grade_all
    from harness.assess.margins import margins_table
    from harness.assess.point_grading import margins_verdicts
    from harness.assess.scorecard import scorecard
    from harness.flight_points import point_by_name

    native = backend_factory("native")
    runs = run_campaigns(["best-of-each"], native)
    graded, verdicts = grade_all(["best-of-each"], runs)
    margins = margins_table(lambda: native(False, 0), [point_by_name(p) for p in POINTS],
                            [*LAWS, "pitch-rate-feedback"])
    verdicts = pd.concat([verdicts, margins_verdicts(margins)], ignore_index=True)
    card = scorecard(graded, verdicts)
    cells = {(row["series"], row["point"]): cell_text(row) for _, row in card.iterrows()}
    return {"graded": graded.set_index(["controller", "point"]), "margins": margins.set_index(["controller", "point"]),
            "cells": cells}


def _row(table_header: str, law: str) -> list[str]:
    """The cells of README's table (found by its header) in the row of ``law``."""
    table = README[README.index(table_header):]
    line = next(x for x in table.splitlines() if f"(`{law}`)" in x)
    return [c.strip() for c in line.strip("|").split("|")][1:]


def _matches(printed: str, value: float) -> bool:
    """A value matches its printed figure when it rounds to it: within half a unit of the last printed digit."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return abs(value - float(printed)) <= 0.5 * 10 ** -decimals + 1e-12


@pytest.mark.slow
def test_the_readme_s_design_margins_are_a_fresh_assessment_s(fresh):
    for law in LAWS:
        for point, printed in zip(POINTS, _row("| controller | climb | cruise | descent | approach |", law)):
            assert fresh["cells"][(law, point)] == printed, (law, point)


@pytest.mark.slow
def test_the_readme_s_time_domain_figures_are_a_fresh_assessment_s(fresh):
    graded = fresh["graded"]
    columns = ("rise_time_s", "settling_time_5pct_s", "overshoot_pct")
    for law in LAWS:
        cells = _row("| controller | rise s |", law)
        for column, cell in zip(columns, cells):
            for point, printed in zip(POINTS, cell.split(" / ")):
                assert _matches(printed, graded.loc[(law, point), column]), (law, point, column, printed)
        ten, whole = cells[3].split("; ")
        for point, a, b in zip(POINTS, ten.split(" / "), whole.split(" / ")):
            assert _matches(a, graded.loc[(law, point), "steady_state_error_pct"]), (law, point)
            assert _matches(b, graded.loc[(law, point), "long_steady_state_error_pct"]), (law, point)


def _span(values) -> tuple[float, float]:
    return min(values), max(values)


@pytest.mark.slow
def test_the_readme_s_sentences_state_a_fresh_assessment_s_numbers(fresh):
    graded, margins = fresh["graded"], fresh["margins"]
    for law in ("ndi-pi", "smc-pi"):
        found = re.search(rf"{law} \+([\d.]+) to \+([\d.]+) dB and\s+([\d.]+) to\s+([\d.]+) s", README)
        upper = _span([margins.loc[(law, p), "gain_margin_upper_db"] for p in POINTS])
        delay = _span([margins.loc[(law, p), "delay_margin_s"] for p in POINTS])
        assert found and all(_matches(x, v) for x, v in zip(found.groups(), (*upper, *delay))), law
    found = re.search(r"do-smc-p\s+\+([\d.]+) to\s+\+([\d.]+) dB and\s+([\d.]+) s or more", README)
    upper = _span([margins.loc[("do-smc-p", p), "gain_margin_upper_db"] for p in POINTS])
    delays = [margins.loc[("do-smc-p", p), "delay_margin_s"] for p in POINTS]
    assert found and _matches(found[1], upper[0]) and _matches(found[2], upper[1])
    assert _matches(found[3], min(d for d in delays if pd.notna(d)))
    text = " ".join(README.split())  # the sentences as read, across line breaks
    assert f"+{upper[0]:.2f} to +{upper[1]:.2f} dB, fails MIL-F-9490D's" in text
    rise = _span([graded.loc[("do-smc-p", p), "rise_time_s"] for p in POINTS])
    settle = _span([graded.loc[("do-smc-p", p), "settling_time_5pct_s"] for p in POINTS])
    assert f"rises in {rise[0]:.2f} to {rise[1]:.2f} s and settles in {settle[0]:.2f} to {settle[1]:.2f} s" in text
    assert f"overshoots {graded.loc[('do-smc-p', 'approach'), 'overshoot_pct']:.1f} % at approach" in text
    assert f"equivalent delay is {graded.loc[('do-smc-p', 'approach'), 'loes_delay_s']:.2f} s" in text
    drift = _span([abs(graded.loc[(law, p), "long_steady_state_error_pct"]) for law in ("ndi-pi", "smc-pi")
                   for p in POINTS])
    assert f"({drift[0]:.1f} to {drift[1]:.1f} % by 30 s)" in text
    lower = {margins.loc[(law, "cruise"), "gain_margin_lower_db"] for law in ("ndi-pi", "smc-pi")}
    assert len(lower) == 1 and f"a lower gain margin of {lower.pop():.1f} dB at cruise" in text
    assessment = (ROOT / "docs" / "assessment.md").read_text()
    for law in ("pitch-rate-feedback", "ndi-pi"):  # docs/assessment.md's margins
        found = re.search(rf"{law} \+([\d.]+) to \+([\d.]+) dB and\s+([\d.]+) to ([\d.]+) s", assessment)
        upper = _span([margins.loc[(law, p), "gain_margin_upper_db"] for p in POINTS])
        delay = _span([margins.loc[(law, p), "delay_margin_s"] for p in POINTS])
        assert found and all(_matches(x, v) for x, v in zip(found.groups(), (*upper, *delay))), law
    within = all(abs(graded.loc[("do-smc-p", p), c]) <= 2.0 for p in POINTS
                 for c in ("steady_state_error_pct", "long_steady_state_error_pct"))
    assert within == ("holds within 2 % over 10 s and over the whole run" in text)


def test_every_command_is_named_in_the_readme_and_the_cli_reference():
    from harness.cli import build_parser

    parser = build_parser()
    commands = next(a for a in parser._actions if a.dest == "command").choices
    listing = README[README.index("## Command line"):README.index("## Python API")]
    synopsis = (ROOT / "docs" / "cli.md").read_text().split("```")[1]
    for name in commands:
        assert re.search(rf"\b{name}\b", listing), f"README's command list lacks {name}"
        assert f"b747-harness {name}" in synopsis, f"docs/cli.md's synopsis lacks {name}"
