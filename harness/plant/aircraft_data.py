"""The B747 data of NASA CR-2144 (aircraft/b747/) and the one interpolation rule both backends use.

The rule (docs/model.md, "The aircraft data"): a rectangular table over the Mach breakpoints (the union of
the ten conditions' Mach numbers) and the three altitudes of the data (0, 20,000, 40,000 ft). Each
altitude row is filled by linear interpolation in Mach between that row's CR-2144 conditions,
clamped at the row's ends; a lookup is then bilinear in Mach and altitude, clamped at the table's
edges, exactly as a JSBSim 2-D ``<table>`` interpolates. The ten conditions are table nodes, so they
are reproduced exactly.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import csv
from typing import TYPE_CHECKING

import numpy as np

from harness.errors import HarnessError
from harness.units import RAD_PER_DEG

if TYPE_CHECKING:  # pandas is imported where a table is read: commands that read none start without it
    import pandas as pd

AIRCRAFT_NAME = "b747"

# Longitudinal and lateral derivatives the plant uses, as named in derivatives.csv (units in
# derivative_units.csv). Lateral L and N are primed. Ydr_star and Yda_star are turned into the
# dimensional Ydr and Yda (ft/s^2 per rad) by multiplying with the condition's true airspeed.
LONGITUDINAL_DERIVATIVES = (
    "Xu", "Xw", "Xde",
    "Zu", "Zw", "Zwdot", "Zq", "Zde",
    "Mu", "Mw", "Mwdot", "Mq", "Mde",
)
LATERAL_DERIVATIVES = (
    "Ybeta", "Yda", "Ydr",
    "Lbeta_p", "Lp_p", "Lr_p", "Lda_p", "Ldr_p",
    "Nbeta_p", "Np_p", "Nr_p", "Nda_p", "Ndr_p",
)
DERIVATIVES = LONGITUDINAL_DERIVATIVES + LATERAL_DERIVATIVES
# Condition quantities interpolated by the same rule (thesis: trim alpha, weight, inertias).
CONDITION_QUANTITIES = ("alpha_trim_rad", "weight_lb", "Ix_slugft2", "Iy_slugft2", "Iz_slugft2", "Ixz_slugft2")
TABLE_QUANTITIES = DERIVATIVES + CONDITION_QUANTITIES

_DERIVATIVE_COLUMNS = tuple(
    c for c in DERIVATIVES if c not in ("Yda", "Ydr")
) + ("Ydr_star", "tas_fps", "altitude_ft", "mach")
_CONDITION_COLUMNS = ("altitude_ft", "mach", "alpha_trim_deg", "weight_lb",
                      "Ix_slugft2", "Iy_slugft2", "Iz_slugft2", "Ixz_slugft2")
# Columns where a blank cell means "printed as zero or not given": Yda_star is printed 0 at every
# condition where it was found (FC1, FC2, FC5, FC9) and is taken as 0 at the others.
_BLANK_MEANS_ZERO = ("Yda_star",)


def aircraft_root() -> Path:
    """The JSBSim-style root that holds ``aircraft/b747/``.

    Inside an installed wheel the data sits at ``harness/aircraft/``; in a checkout it sits at the
    repository root beside ``harness/``.
    """
    package_dir = Path(__file__).resolve().parents[1]  # harness/, this module being harness/plant/
    for root in (package_dir, package_dir.parent):
        if (root / "aircraft" / AIRCRAFT_NAME / "derivatives.csv").is_file():
            return root
    raise HarnessError(
        f"The B747 aircraft data was not found under {package_dir} or {package_dir.parent}; "
        "reinstall the package or run from a complete checkout."
    )


def aircraft_dir() -> Path:
    return aircraft_root() / "aircraft" / AIRCRAFT_NAME


def _read_csv(path: Path) -> pd.DataFrame:
    """One aircraft CSV as text cells (comment lines start with #); unreadable files in one sentence."""
    import pandas as pd

    try:
        return pd.read_csv(path, comment="#", dtype=str, keep_default_na=False, encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise HarnessError(f"Aircraft data file {path} is not UTF-8 text (byte {exc.start}); save it as UTF-8.") from None
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise HarnessError(f"Cannot read aircraft data file {path}: {exc}.") from None


def read_table(path: Path, required: tuple[str, ...], blank_means_zero: tuple[str, ...] = ()) -> pd.DataFrame:
    """Read one of the aircraft CSVs, refusing a missing column or a non-numeric or blank cell."""
    import pandas as pd

    frame = _read_csv(path)
    row_names = frame["id"] if "id" in frame.columns else pd.Series(frame.index + 1).astype(str)
    if row_names.duplicated().any():
        raise HarnessError(f"Aircraft data file {path} has two rows for '{row_names[row_names.duplicated()].iloc[0]}'; "
                           "give each flight condition once.")
    for column in required + blank_means_zero:
        if column not in frame.columns:
            raise HarnessError(f"Aircraft data file {path} has no column '{column}'.")
    numeric = pd.DataFrame(index=frame.index)
    for column in required + blank_means_zero:
        text = frame[column].str.strip()
        if column in blank_means_zero:
            text = text.replace("", "0")
        values = pd.to_numeric(text, errors="coerce")
        bad = values.isna() | ~np.isfinite(values.fillna(0.0).astype(float))
        if bad.any():
            row = bad.to_numpy().nonzero()[0][0]
            raise HarnessError(
                f"Aircraft data file {path}, column '{column}', row '{row_names.iloc[row]}': "
                f"'{frame[column].iloc[row]}' is not a finite number."
            )
        numeric[column] = values.astype(float)
    numeric.index = row_names
    return numeric


def condition_name(row_id: str) -> str:
    """A condition's name from its row id: ``CR2144_FC8`` -> ``FC8``."""
    return row_id.replace("CR2144_", "")


def condition_coordinates(directory: Path | None = None) -> dict[str, tuple[float, float]]:
    """Each condition's (Mach, altitude ft) from flight_conditions.csv, read with the csv module: for what
    only lists points (``b747-harness points`` starts without pandas). Everything else reads the data
    through ``load_conditions``, which checks every cell."""
    path = (aircraft_dir() if directory is None else Path(directory)) / "flight_conditions.csv"
    try:
        with open(path, encoding="utf-8", newline="") as file:
            rows = list(csv.DictReader(line for line in file if not line.startswith("#")))
        return {condition_name(row["id"]): (float(row["mach"]), float(row["altitude_ft"])) for row in rows}
    except (OSError, UnicodeDecodeError, KeyError, TypeError, ValueError) as exc:
        raise HarnessError(f"Cannot read the flight conditions of {path}: {type(exc).__name__}: {exc}.") from None


def load_conditions(directory: Path | None = None) -> pd.DataFrame:
    """The ten CR-2144 conditions, one row each (index FC1..FC10), in the units the plant uses (read once
    per version of the files: a changed file is read again)."""
    directory = Path(aircraft_dir() if directory is None else directory)
    try:
        versions = tuple((directory / name).stat().st_mtime_ns for name in ("flight_conditions.csv", "derivatives.csv"))
    except OSError:
        versions = None  # reading reports the missing file in one sentence
    return _conditions(directory, versions).copy()


@functools.lru_cache(maxsize=8)
def _conditions(directory: Path, versions) -> pd.DataFrame:
    conditions = read_table(directory / "flight_conditions.csv", _CONDITION_COLUMNS)
    derivatives = read_table(directory / "derivatives.csv", _DERIVATIVE_COLUMNS, _BLANK_MEANS_ZERO)
    if list(conditions.index) != list(derivatives.index):
        raise HarnessError(
            f"{directory / 'flight_conditions.csv'} and {directory / 'derivatives.csv'} list different conditions."
        )
    for column in ("altitude_ft", "mach"):
        if not np.allclose(derivatives[column], conditions[column]):
            row = derivatives.index[~np.isclose(derivatives[column], conditions[column])][0]
            raise HarnessError(f"{directory / 'derivatives.csv'} gives {column} {derivatives.loc[row, column]:g} for "
                               f"'{row}', flight_conditions.csv {conditions.loc[row, column]:g}; they must agree.")
    at = conditions[["mach", "altitude_ft"]]
    if at.duplicated().any():
        row = at.index[at.duplicated()][0]
        raise HarnessError(f"{directory / 'flight_conditions.csv'} puts '{row}' at the Mach and altitude of another "
                           "condition; give each (Mach, altitude) once.")
    frame = derivatives.drop(columns=["altitude_ft", "mach"])
    frame["Ydr"] = frame["Ydr_star"] * frame["tas_fps"]
    frame["Yda"] = frame["Yda_star"] * frame["tas_fps"]
    frame["alpha_trim_rad"] = conditions["alpha_trim_deg"] * RAD_PER_DEG
    for column in ("altitude_ft", "mach", "weight_lb", "Ix_slugft2", "Iy_slugft2", "Iz_slugft2", "Ixz_slugft2"):
        frame[column] = conditions[column]
    frame.index = [condition_name(name) for name in frame.index]
    return frame[["mach", "altitude_ft", *TABLE_QUANTITIES]]


@dataclass(frozen=True)
class ScheduleTable:
    """Quantities tabulated on a rectangular Mach x altitude grid (the one interpolation rule)."""

    mach: np.ndarray  # (n_mach,) breakpoints
    altitude_ft: np.ndarray  # (n_alt,) breakpoints
    values: np.ndarray  # (n_mach, n_alt, n_quantities)
    quantities: tuple[str, ...]

    @property
    def mach_range(self) -> tuple[float, float]:
        return float(self.mach[0]), float(self.mach[-1])

    @property
    def altitude_range_ft(self) -> tuple[float, float]:
        return float(self.altitude_ft[0]), float(self.altitude_ft[-1])

    def index(self, name: str) -> int:
        return self.quantities.index(name)

    def lookup(self, mach, altitude_ft) -> np.ndarray:
        """Bilinear interpolation, clamped at the edges: array of shape (n_quantities, N).

        Each case's four corner values weighted elementwise, always in the same order, so a case gets
        the same bits whatever batch it is in (a matrix product's summation order depends on the batch
        size); a table node gets weight 1.0 exactly, so the nodes are reproduced bit for bit.
        """
        mach = np.atleast_1d(np.asarray(mach, dtype=float))
        altitude_ft = np.atleast_1d(np.asarray(altitude_ft, dtype=float))
        i, fm = _bracket(self.mach, mach)
        j, fh = _bracket(self.altitude_ft, altitude_ft)
        n_alt = len(self.altitude_ft)
        cell = i * n_alt + j
        cells = self._cells
        return ((cells[:, cell] * ((1.0 - fm) * (1.0 - fh)) + cells[:, cell + n_alt] * (fm * (1.0 - fh)))
                + cells[:, cell + 1] * ((1.0 - fm) * fh)) + cells[:, cell + n_alt + 1] * (fm * fh)

    @functools.cached_property
    def _cells(self) -> np.ndarray:
        """The values as (n_quantities, n_mach * n_alt), cell index = mach index * n_alt + alt index."""
        return np.ascontiguousarray(self.values.reshape(-1, self.values.shape[2]).T)

    def lookup_named(self, mach: float, altitude_ft: float) -> dict[str, float]:
        values = self.lookup(mach, altitude_ft)[:, 0]
        return dict(zip(self.quantities, (float(x) for x in values)))


def _bracket(breakpoints: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower breakpoint index and fraction of x in its interval, clamped to the table (np.minimum and
    np.maximum: np.clip's own overhead is most of its cost at these sizes)."""
    x = np.minimum(np.maximum(x, breakpoints[0]), breakpoints[-1])
    i = np.minimum(np.searchsorted(breakpoints, x, side="right") - 1, len(breakpoints) - 2)
    return i, (x - breakpoints[i]) / (breakpoints[i + 1] - breakpoints[i])


def build_schedule(conditions: pd.DataFrame, quantities: tuple[str, ...] = TABLE_QUANTITIES) -> ScheduleTable:
    """Fill the rectangular table from the conditions: per altitude row, linear in Mach, clamped."""
    mach_bp = np.unique(conditions["mach"].to_numpy())
    altitude_bp = np.unique(conditions["altitude_ft"].to_numpy())
    values = np.empty((len(mach_bp), len(altitude_bp), len(quantities)))
    for j, altitude in enumerate(altitude_bp):
        row = conditions[conditions["altitude_ft"] == altitude].sort_values("mach")
        for k, name in enumerate(quantities):
            values[:, j, k] = np.interp(mach_bp, row["mach"].to_numpy(), row[name].to_numpy())
    return ScheduleTable(mach=mach_bp, altitude_ft=altitude_bp, values=values, quantities=quantities)


@functools.lru_cache(maxsize=1)
def default_schedule() -> ScheduleTable:
    """The schedule built from the packaged data (read once per process)."""
    return build_schedule(load_conditions())


def read_actuators(directory: Path | None = None) -> pd.DataFrame:
    """Actuator transfer functions and limits (aircraft/b747/actuators.csv), indexed by (surface, variant)."""
    path = (aircraft_dir() if directory is None else directory) / "actuators.csv"
    frame = _read_csv(path)
    for column in ("surface", "variant", "numerator", "denominator", "rate_limit_deg_s", "position_limit_deg"):
        if column not in frame.columns:
            raise HarnessError(f"Aircraft data file {path} has no column '{column}'.")
    return frame.set_index(["surface", "variant"])


PRINTED_MODE_COLUMNS = ("short_period_zeta", "short_period_omega_rad_s", "phugoid_zeta", "phugoid_omega_rad_s",
                        "dutch_roll_zeta", "dutch_roll_omega_rad_s", "roll_inverse_time_constant_1_s",
                        "spiral_inverse_time_constant_1_s")


def read_printed_modes(directory: Path | None = None) -> pd.DataFrame:
    """CR-2144's own printed bare-airframe modes (Tables IX-5, IX-9), indexed by condition; NaN where the
    value is not at hand (aircraft/b747/cr2144_modes.csv)."""
    import pandas as pd

    path = (aircraft_dir() if directory is None else directory) / "cr2144_modes.csv"
    try:
        frame = pd.read_csv(path, comment="#", index_col="condition")
    except (OSError, ValueError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise HarnessError(f"Cannot read aircraft data file {path}: {exc}.") from None
    missing = [c for c in PRINTED_MODE_COLUMNS if c not in frame.columns]
    if missing:
        raise HarnessError(f"Aircraft data file {path} has no column '{missing[0]}'.")
    return frame[list(PRINTED_MODE_COLUMNS)].astype(float)


def read_rudder_limit_schedule(directory: Path | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The (secondary-sourced) rudder limit schedule: calibrated airspeed (kt) and limit (rad)."""
    path = (aircraft_dir() if directory is None else directory) / "rudder_limit_schedule.csv"
    table = read_table(path, ("vc_kts", "rudder_limit_deg"))
    return table["vc_kts"].to_numpy(), table["rudder_limit_deg"].to_numpy() * RAD_PER_DEG
