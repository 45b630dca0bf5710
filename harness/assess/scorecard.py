"""The scorecard: how good each controller is, where, on one screen.

One row per series flown on the 1 deg/s q-step at all four of Table 7.3's points without turbulence (a
series is a controller with its parameters: design point, gains), named by its controller and the
parameters it sets away from their defaults; one column per point; the rows that meet every verdict at the
fewest failed cells, then the most passed, first. A cell holds the verdicts an engineer flies the law for,
that it holds its command over the whole run: Table 7.2 against the steady state and the steady-state error
against the demand (|e| <= 2 %) over the whole run after the step, the civil requirements (7.5) over their own
window (harness.assess.grading.civil_window_s), and the MIL-F-8785C short-period level of the fitted
equivalent system; then the rise time, overshoot and the whole run's steady-state error against the demand.
A verdict that differs over the campaign's shorter window (the thesis's figures: 10 s) is marked in the cell
with that window's verdict. A series flown by several campaigns is scored from the first that flies it (its
numbers are the same in each). The cell's grade: ``pass`` when every verdict passes and the level is 1,
``fail`` when the run did not end ``ok`` or Table 7.2 fails, ``mixed`` otherwise. Each row ends with one
sentence saying where the series passes and where it fails, generated from the verdicts.
"""

from __future__ import annotations

import math

import pandas as pd

from harness.assess.campaigns import CAMPAIGNS, FOUR_POINTS
from harness.units import readable_number

VERDICTS = (("t72_pass", "Table 7.2"), ("sse_pass", "steady-state error"), ("civil_pass", "civil"))
SHORT = {"t72_pass": "T7.2", "sse_pass": "SSE", "civil_pass": "civil"}  # the cells' labels


def series_name(controller: str, params: tuple) -> str:
    """A series as a reader names it: the controller and the parameters it sets (``ndi-pi, design point
    climb``); an outside controller by its class (``LQRPitchRate (outside)``)."""
    outside = ":" in controller or "/" in controller
    name = f"{controller.rsplit(':', 1)[-1]} (outside)" if outside else controller
    return ", ".join([name, *(f"{k.replace('_', ' ')} {v}" for k, v in params)])


def _set_params(controller: str, params: tuple) -> tuple:
    """The parameters a series sets away from the controller's defaults."""
    from controllers import BUILTIN_CONTROLLERS

    declared = BUILTIN_CONTROLLERS[controller].parameters if controller in BUILTIN_CONTROLLERS else {}
    return tuple((k, v) for k, v in params if k not in declared or declared[k].default != v)


def scorecard(graded: pd.DataFrame, verdicts: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per scored series and point: the series' name, the point, the verdicts, the level, the key
    figures and the cell's grade (module docstring); with ``verdicts`` (the verdicts table) the handling sheet's
    lead too (harness.assess.design_card: ``level``, ``design_margin``, ``limiting_spec``, ``handling_grade``,
    ``not_graded``), the best series by it first."""
    rows, seen = [], set()
    by_row = {(r["campaign"], r["series"], r["point"]): r for r in graded.to_dict("records")}
    for name in dict.fromkeys(graded["campaign"]):
        for series in CAMPAIGNS[name].series:
            key = (series.controller, _set_params(series.controller, series.params))
            if series.scenario != "q-step" or series.turbulence or key in seen:
                continue
            cells = [by_row[(name, series.label, p)] for p in FOUR_POINTS if (name, series.label, p) in by_row]
            if len(cells) < len(FOUR_POINTS):
                continue
            seen.add(key)
            for cell in cells:
                rows.append({"series": series_name(*key), "campaign": name, "label": series.label, **_cell(cell)})
    card = pd.DataFrame(rows)
    if card.empty:
        return card
    from harness.assess.knife_edges import knife_edges

    edges = knife_edges(graded)
    on_edge = edges.groupby(["campaign", "series", "point"])["criterion"].agg(lambda c: "; ".join(dict.fromkeys(c)))
    card["on_edge"] = [on_edge.get((c, label, p), "") for c, label, p in zip(card["campaign"], card["label"],
                                                                                card["point"])]
    ranked_by = "grade"
    if verdicts is not None and len(verdicts):
        from harness.assess.design_card import cell_verdicts, design_columns

        lead = pd.DataFrame([design_columns(cell_verdicts(verdicts, row)) for row in card.to_dict("records")])
        card = pd.concat([card, lead], axis=1)
        ranked_by = "handling_grade"
    score = card.groupby("series", sort=False)[ranked_by].agg(lambda g: ((g == "fail").sum(), -(g == "pass").sum()))
    order = {name: rank for rank, name in enumerate(sorted(score.index, key=lambda n: score[n]))}
    return card.sort_values("series", key=lambda s: s.map(order), kind="stable").reset_index(drop=True)


def _known(value) -> bool:
    return value is not None and not (isinstance(value, float) and math.isnan(value))


def _cell(row: dict) -> dict:
    """A scorecard cell from a graded row: the verdicts over the whole run where the row has them (``long_*``),
    those over the campaign's window beside them (``*_window``), the level, the figures and the grade."""
    whole = _known(row.get("long_t72_pass"))
    verdicts = {"t72_pass": _verdict(row["long_t72_pass"] if whole else row["t72_pass"]),
                "sse_pass": _verdict(row["long_sse_pass"] if whole else row["sse_pass"]),
                "civil_pass": _verdict(row["civil_pass"])}
    reasons = {"t72_pass": row["long_t72_reason"] if whole else row["t72_reason"],
               "sse_pass": row["long_sse_reason"] if whole else row["sse_reason"], "civil_pass": row["civil_reason"]}
    window_civil = row.get("window_civil_pass")
    in_window = {"t72_pass": _verdict(row["t72_pass"]), "sse_pass": _verdict(row["sse_pass"]),
                 "civil_pass": _verdict(window_civil) if _known(window_civil) else verdicts["civil_pass"]}
    cell = {"point": row["point"], "status": row["status"], **verdicts,
            **{f"{column}_window": in_window[column] for column, _ in VERDICTS},
            "window_s": row["window_s"], "whole_run_s": row["long_window_s"] if whole else row["window_s"],
            "short_period_level": _level(row.get("short_period_level")),
            "rise_time_s": row["rise_time_s"], "overshoot_pct": row["overshoot_pct"],
            "steady_state_error_pct": row["long_steady_state_error_pct"] if whole else row["steady_state_error_pct"],
            "loes_zeta": row.get("loes_zeta"), "loes_cap_1_s2": row.get("loes_cap_1_s2"), "category": row.get("category"),
            "reasons": "; ".join(reason for column, _ in VERDICTS if not verdicts[column]
                                 for reason in [reasons[column]] if isinstance(reason, str) and reason)}
    return {**cell, "grade": _grade(cell)}


def _level(value) -> int | None:
    return None if value is None or (isinstance(value, float) and math.isnan(value)) else int(value)


def level_text(level: int) -> str:
    """A MIL-F-8785C level as the standard has it: it defines Levels 1-3 only."""
    return "worse than Level 3" if level > 3 else f"Level {level}"


def _verdict(value) -> bool | None:
    """A verdict column's value: met, not met, or None when not graded (the run left the model inside its window)."""
    return bool(value) if _known(value) else None


def _grade(cell: dict) -> str:
    if cell["status"] != "ok" or not cell["t72_pass"]:
        return "fail"
    if all(cell[c] for c, _ in VERDICTS) and _level(cell.get("short_period_level")) == 1:
        return "pass"
    return "mixed"


STATUS_WORDS = {"outside-model": "leaves the model's range", "diverged": "diverges"}


def verdict_lines(card: pd.DataFrame) -> dict[str, str]:
    """One sentence per series, what matters first: where it holds every verdict, then each verdict it fails,
    the one failed at the most points first ("everywhere" when at all), with its figures there (the overshoot
    range of a civil failure, the error range of a steady-state-error failure)."""
    lines = {}
    for name, rows in card.groupby("series", sort=False):
        passing = list(rows.loc[rows["grade"] == "pass", "point"])
        failures: dict[str, list] = {}
        for _, row in rows[rows["grade"] != "pass"].iterrows():
            what = [f"fails {label}" if row[column] is False else f"{label} not graded"
                    for column, label in VERDICTS if row[column] is not True]
            if row["status"] != "ok":
                what.insert(0, STATUS_WORDS.get(row["status"], row["status"]))
            level = _level(row["short_period_level"])
            if level is None:
                what.append("no valid equivalent system")
            elif level != 1:
                what.append(level_text(level))
            for item in what or ["level not graded"]:
                failures.setdefault(item, []).append(row)
        text = (f"holds every verdict at {_and(passing)}" if passing else "holds every verdict at no point")
        for item, failed in sorted(failures.items(), key=lambda kv: -len(kv[1])):
            where = "everywhere" if len(failed) == len(rows) else f"at {_and([r['point'] for r in failed])}"
            text += f"; {item}{_figures_of(item, failed)} {where}"
        lines[name] = text + "."
    return lines


def _and(names: list[str]) -> str:
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"


def _figures_of(item: str, rows: list) -> str:
    """The figures behind a failed verdict, where one number says it: " (overshoot 6.2-16.8 %)"."""
    # the civil verdict has four items, the overshoot seldom the failing one: its reasons say which
    column, label = {"fails steady-state error": ("steady_state_error_pct", "|error|")}.get(item, (None, None))
    values = [abs(r[column]) for r in rows if column and r[column] is not None and not math.isnan(r[column])]
    if not values:
        return ""
    low, high = readable_number(min(values), 2), readable_number(max(values), 2)
    return f" ({label} {low} %)" if low == high else f" ({label} {low}-{high} %)"


def _figures(row) -> str:
    def number(value, unit):
        return "-" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{readable_number(value)}{unit}"

    return (f"rise {number(row['rise_time_s'], ' s')}, OS {number(row['overshoot_pct'], ' %')}, "
            f"SSE {number(row['steady_state_error_pct'], ' %')}")


def _mark(passed: bool | None) -> str:
    if passed is None:
        return "n/g"
    return "✓" if passed else "✗"


def _verdicts(row) -> str:
    """The cell's verdicts, each followed by the campaign window's where that differs: "SSE ✗ (10 s ✓)"; a cell
    with a value on the edge of its limit (harness.assess.knife_edges) ends "on edge"."""
    marks = [f"{SHORT[column]} {_mark(row[column])}" + (
        f" ({row['window_s']:g} s {_mark(row[f'{column}_window'])})" if row[f"{column}_window"] != row[column] else "")
        for column, _ in VERDICTS]
    if row.get("on_edge"):
        marks.append("on edge")
    level = _level(row["short_period_level"])
    return " ".join([*marks[:3], "no LOES" if level is None else ("L>3" if level > 3 else f"L{level}"), *marks[3:]])


def scorecard_table(card: pd.DataFrame) -> pd.DataFrame:
    """The scorecard as text, series x point, each cell its verdicts and figures, plus the verdict line."""
    if card.empty:
        return pd.DataFrame()
    points = [p for p in FOUR_POINTS if p in set(card["point"])]
    lines = verdict_lines(card)
    table = []
    for name, rows in card.groupby("series", sort=False):
        cells = {row["point"]: f"{_verdicts(row)}; {_figures(row)}" for _, row in rows.iterrows()}
        table.append({"series": name, **{p: cells.get(p, "-") for p in points}, "where": lines[name]})
    return pd.DataFrame(table)


def is_variant(series: str) -> bool:
    """A series that sets parameters away from its law's defaults (a design point, a gain): a variant, shown
    folded under the laws; a law at its defaults (the thesis's design) and an outside controller are not."""
    return ", " in series


def scorecard_html(card: pd.DataFrame) -> str:
    """The scorecard as HTML: one row per law at its defaults, best first, each cell coloured by its grade
    (green pass, amber mixed, red fail) with its reasons on the page (unfolded by a click, printed unfolded);
    the variants (design points, gains) in a folded table of their own below."""
    if card.empty:
        return "<p>No series flies the q-step at the four points.</p>"
    main = card[~card["series"].map(is_variant)]
    variants = card[card["series"].map(is_variant)]
    parts = [_html_rows(main if len(main) else card, "scorecard")]
    if len(main) and len(variants):
        count = variants["series"].nunique()
        parts.append(f"<details class='variants'><summary>The laws' variants (design points, gains): {count} series"
                     f"</summary>{_html_rows(variants, 'scorecard variants')}</details>")
    return "".join(parts)


def _html_rows(card: pd.DataFrame, css_class: str) -> str:
    import html

    from harness.assess.report_page import law_grid_html

    def cell(row) -> tuple[str, str]:
        edge = f"on the edge of its limit: {row['on_edge']}" if row.get("on_edge") else ""
        why = "; ".join(text for text in (row["reasons"], edge) if text)
        reasons = f"<details class='why'><summary>why</summary>{html.escape(why)}</details>" if why else ""
        return row["grade"], f"<b>{html.escape(_verdicts(row))}</b><br>{html.escape(_figures(row))}{reasons}"

    points = [p for p in FOUR_POINTS if p in set(card["point"])]
    return law_grid_html(card, points, "series", "where it holds and where it fails", verdict_lines(card), cell,
                         css_class)
