"""Where the full native assessment spends its wall time, phase by phase, measured in one run.

    python benchmarks/assess_phases.py [--json]

- import_s: importing the assessment (pandas, scipy, the controllers);
- simulate_s: every campaign's series, in lockstep batches dealt over the cores;
- grade_s: metrics over the graded windows, verdicts and the 150 equivalent-system fits (on every core);
- claims_s: the thesis's claims beside ours;
- margins_s: the stability margins of every thesis law at the four points (three rounds of trial batches,
  dealt over the cores);
- figures_s: the campaigns' figures (matplotlib, on every core);
- report_s: writing the tables, report.md and index.html;
- cores: the cores the shares were dealt over.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from output import print_figures  # noqa: E402  benchmarks/output.py


def phases() -> dict[str, float]:
    start = time.perf_counter()
    from harness.assess import campaigns, grading, report
    from harness.assess.claims import thesis_claims
    from harness.assess.margins import margins_table
    from harness.flight_points import THESIS_POINTS, point_by_name
    from harness.parallel import cores

    native = campaigns.backend_factory("native")
    names = list(campaigns.CAMPAIGNS)
    figures = {"import_s": time.perf_counter() - start}
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder)
        start = time.perf_counter()
        runs = campaigns.run_campaigns(names, native)
        figures["simulate_s"] = time.perf_counter() - start
        start = time.perf_counter()
        graded = grading.grade(names, runs)
        figures["grade_s"] = time.perf_counter() - start
        start = time.perf_counter()
        claims = thesis_claims(graded, runs)
        figures["claims_s"] = time.perf_counter() - start
        start = time.perf_counter()
        margins = margins_table(lambda: native(False, 0), [point_by_name(name) for name in THESIS_POINTS])
        figures["margins_s"] = time.perf_counter() - start
        start = time.perf_counter()
        drawn = report.draw_figures(names, runs, out, graded)
        figures["figures_s"] = time.perf_counter() - start
        start = time.perf_counter()
        report.write_report(out, "native", names, graded, runs, claims, None, drawn, margins)
        figures["report_s"] = time.perf_counter() - start
    figures["cores"] = cores()
    return figures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    figures = phases()
    print_figures(figures, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
