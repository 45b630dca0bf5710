"""How the benchmark scripts print their figures: one JSON object, or one aligned line per figure."""

from __future__ import annotations

import json


def print_figures(figures: dict, as_json: bool) -> None:
    """``figures`` as JSON (``--json``) or as ``key value`` lines, numbers to four significant figures."""
    if as_json:
        print(json.dumps(figures, indent=2))
        return
    width = max(len(key) for key in figures) + 2
    for key, value in figures.items():
        shown = f"{value:,.4g}" if isinstance(value, (int, float)) and not isinstance(value, bool) else value
        print(f"{key:<{width}}{shown}")
