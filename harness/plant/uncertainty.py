"""What an uncertainty does to the native plant: each quantity of the tables scaled by its case's factor.

A case's scale factors (``derivative_scales``, one a quantity of harness.plant.aircraft_data.TABLE_QUANTITIES,
1 the nominal aircraft) act on the plant as the quantity acts in the equations (docs/model.md, "Uncertainties"):

- a derivative: its value, at every lookup (every RK4 stage), times the factor;
- ``weight_lb`` (factor k): the mass. The derivatives of CR-2144 are normalised, forces per unit mass, so the
  aerodynamic forces being the same, the force derivatives (X, Z, Y: MASS_NORMALISED, Zwdot and Zq included)
  are divided by k; and the aircraft is trimmed again at the point's Mach, level (gamma = 0, theta0 = alpha0),
  at the angle of attack that carries k times the weight: the tables' Z and M derivatives from the nominal trim,
  the elevator moving to hold the pitching moment at zero, solve (Newton) for alpha0' in
  (Zw - Zde Mw / Mde) dW + (Zu - Zde Mu / Mde) dU = g (cos alpha0 - k cos alpha0'),
  dU = V (cos alpha0' - cos alpha0), dW = V (sin alpha0' - sin alpha0): the lift coefficient k times the
  nominal's, to the derivatives' first order. U0, W0, theta0 and the mass of the case's reference are then
  those of the new trim (the surfaces stay deflections from the trim, the thrust the trim's);
- ``Iy_slugft2``: the pitching-moment derivatives (PITCH_NORMALISED, per unit Iy) divided by its factor, and the
  inertia coupling of the moment equations (harness.plant.equations.ReferenceArrays) with the scaled Iy;
- ``Ix_slugft2``, ``Iz_slugft2``, ``Ixz_slugft2``: the inertia coupling with the scaled inertias, and the primed
  lateral derivatives taken back to the body moments with the table's inertias at the point
  (L = Ix L' - Ixz N', N = Iz N' - Ixz L') and primed again with the scaled ones (L' = (Iz L + Ixz N) / Gamma,
  N' = (Ix N + Ixz L) / Gamma, Gamma = Ix Iz - Ixz^2): a mix of each pair (L', N') (harness.plant.kernels, MIX_LL
  ...);
- ``alpha_trim_rad``: the reference's trim angle of attack (theta0 = alpha0, U0 = V cos alpha0, W0 = V sin alpha0),
  before a weight's retrim.

Each takes the quantity the data give at the point; as everywhere in the plant, mass and inertias stay those of
the initial point over a run. A quantity zero at every condition of the data (``Yda``) is no uncertainty: its
scale would change nothing, and clear and sweep refuse it (``refusal``). A case whose factors are all 1 gets the
nominal numbers bit for bit.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from harness.errors import HarnessError
from harness.plant.aircraft_data import DERIVATIVES, TABLE_QUANTITIES, ScheduleTable, default_schedule
from harness.plant.atmosphere import gravity_fps2

# forces per unit mass (Zwdot a force per unit mass per unit w-dot, Zq's per unit q)
MASS_NORMALISED = ("Xu", "Xw", "Xde", "Zu", "Zw", "Zwdot", "Zq", "Zde", "Ybeta", "Yda", "Ydr")
# pitching moments per unit Iy
PITCH_NORMALISED = ("Mu", "Mw", "Mwdot", "Mq", "Mde")
# the primed lateral moments, (L', N') of one variable each
LATERAL_PAIRS = (("Lbeta_p", "Nbeta_p"), ("Lp_p", "Np_p"), ("Lr_p", "Nr_p"), ("Lda_p", "Nda_p"), ("Ldr_p", "Ndr_p"))
if sorted((*MASS_NORMALISED, *PITCH_NORMALISED, *(n for pair in LATERAL_PAIRS for n in pair))) != sorted(DERIVATIVES):
    raise ImportError("harness.plant.uncertainty does not say how every derivative of DERIVATIVES is normalised")
INERTIAS = ("Ix_slugft2", "Iy_slugft2", "Iz_slugft2", "Ixz_slugft2")
CONDITION_SCALED = ("alpha_trim_rad", "weight_lb", *INERTIAS)
POSITIVE = ("weight_lb", "Ix_slugft2", "Iy_slugft2", "Iz_slugft2")  # a mass and principal inertias
IDENTITY_MIX = (1.0, 0.0, 0.0, 1.0)  # (LL, LN, NL, NN): L' -> LL L' + LN N', N' -> NL L' + NN N'
TRIM_ITERATIONS = 30
MAX_TRIM_ALPHA_RAD = math.radians(30.0)  # a retrim past this is not an aircraft the derivatives describe


@functools.lru_cache(maxsize=1)
def uncertain_quantities() -> tuple[str, ...]:
    """The quantities an uncertainty may scale: those of the packaged tables not zero at every condition."""
    schedule = default_schedule()
    return tuple(q for q in TABLE_QUANTITIES if np.any(schedule.values[:, :, schedule.index(q)] != 0.0))


def refusal(name: str) -> str | None:
    """Why ``name`` cannot be an uncertainty, as the rest of a sentence that names it ("'Yda' is zero ..."), or
    None when it can."""
    accepted = uncertain_quantities()
    if name in accepted:
        return None
    why = ("is zero at every condition of the data, so scaling it would change nothing" if name in TABLE_QUANTITIES
           else "is not a derivative or condition quantity of the data")
    return f"{why}; accepted: {', '.join(accepted)}"


def check_names(names, what: str) -> None:
    """Refuse (HarnessError, one sentence) the first of ``names`` that cannot be an uncertainty (``refusal``)."""
    for name in names:
        why = refusal(name)
        if why:
            raise HarnessError(f"{what} '{name}' {why}.")


@dataclass(frozen=True)
class CaseParameters:
    """What a batch's scale factors make of its cases: each case's reference (retrimmed where its weight or trim
    alpha is scaled), its derivative factors (N, len(DERIVATIVES)) and its lateral mix (N, 4)."""

    references: list
    derivative_factors: np.ndarray
    lateral_mix: np.ndarray


def case_parameters(schedule: ScheduleTable, references: list, scales) -> CaseParameters:
    """The parameters of each case (``references``: the nominal trim of each, harness.flight_points) under
    ``scales``: None, or factors (len(schedule.quantities), N), or one column for all."""
    n = len(references)
    if scales is None:
        return CaseParameters(list(references), np.ones((n, len(DERIVATIVES))), np.tile(IDENTITY_MIX, (n, 1)))
    scales = np.broadcast_to(np.asarray(scales, dtype=float), (len(schedule.quantities), n))
    factor = {name: scales[schedule.index(name)] if name in schedule.quantities else np.ones(n)
              for name in TABLE_QUANTITIES}
    _check(factor, references)
    derivative = {name: factor[name].copy() for name in DERIVATIVES}
    for name in MASS_NORMALISED:
        derivative[name] /= factor["weight_lb"]
    for name in PITCH_NORMALISED:
        derivative[name] /= factor["Iy_slugft2"]
    mix = np.tile(IDENTITY_MIX, (n, 1))
    references = list(references)
    for j, ref in enumerate(references):
        k = {name: float(factor[name][j]) for name in CONDITION_SCALED}
        if all(value == 1.0 for value in k.values()):
            continue  # the nominal aircraft, bit for bit
        inertias = {name: getattr(ref, name) * k[name] for name in INERTIAS}
        if k["Ix_slugft2"] != 1.0 or k["Iz_slugft2"] != 1.0 or k["Ixz_slugft2"] != 1.0:
            mix[j] = lateral_mix(ref.Ix_slugft2, ref.Iz_slugft2, ref.Ixz_slugft2,
                                 *(inertias[name] for name in ("Ix_slugft2", "Iz_slugft2", "Ixz_slugft2")))
        alpha = ref.alpha_rad * k["alpha_trim_rad"]
        if k["weight_lb"] != 1.0:
            point = ref.point
            table = dict(zip(schedule.quantities, schedule.lookup(point.mach, point.altitude_ft)[:, 0]))
            scaled = {name: float(table[name] * factor[name][j]) for name in ("Zu", "Zw", "Zde", "Mu", "Mw", "Mde")}
            alpha = retrim_alpha(alpha, k["weight_lb"], ref.tas_fps, float(gravity_fps2(point.altitude_ft)), scaled,
                                 point.label)
        references[j] = dataclasses.replace(
            ref, alpha_rad=alpha, theta_rad=alpha, u_fps=ref.tas_fps * math.cos(alpha), w_fps=ref.tas_fps * math.sin(alpha),
            mass_slug=ref.mass_slug * k["weight_lb"], **inertias)
    factors = np.ascontiguousarray(np.column_stack([derivative[name] for name in DERIVATIVES]))
    return CaseParameters(references, factors, np.ascontiguousarray(mix))


def case_n_alpha_g_rad(schedule: ScheduleTable, case: CaseParameters) -> list[float]:
    """Each case's n/alpha (g/rad; harness.flight_points.n_alpha_g_rad) from its own Zw and Zwdot and its trim:
    a CAP graded on the aircraft flown, its weight and Z-derivative scales included."""
    from harness.flight_points import n_alpha_g_rad

    z_w, z_wdot = DERIVATIVES.index("Zw"), DERIVATIVES.index("Zwdot")
    values = []
    for j, ref in enumerate(case.references):
        table = dict(zip(schedule.quantities, schedule.lookup(ref.point.mach, ref.point.altitude_ft)[:, 0]))
        z_w_1_s = table["Zw"] * case.derivative_factors[j, z_w]
        z_wdot_value = table["Zwdot"] * case.derivative_factors[j, z_wdot]
        values.append(float(n_alpha_g_rad(z_w_1_s, z_wdot_value, ref.u_fps, float(gravity_fps2(ref.point.altitude_ft)))))
    return values


def _check(factor: dict, references: list) -> None:
    """Refuse, in one sentence, a factor that is not finite, a mass or principal inertia not above zero, and
    inertias whose Ix Iz - Ixz^2 is not (the lateral equations divide by it)."""
    for name, values in factor.items():
        bad = ~np.isfinite(values) | ((values <= 0.0) if name in POSITIVE else False)
        if np.any(bad):
            raise HarnessError(f"The scale {float(values[np.argmax(bad)])!r} of {name} is not accepted; give a finite "
                               f"factor{' above 0' if name in POSITIVE else ''}.")
    for j, ref in enumerate(references):
        ix, iz, ixz = (getattr(ref, name) * float(factor[name][j]) for name in ("Ix_slugft2", "Iz_slugft2", "Ixz_slugft2"))
        if not ix * iz - ixz * ixz > 0.0:
            raise HarnessError(f"The scales of Ix_slugft2, Iz_slugft2 and Ixz_slugft2 at {ref.point.label} give "
                               f"Ix Iz - Ixz^2 = {ix * iz - ixz * ixz:.6g} slug^2 ft^4; it must stay above 0.")


def lateral_mix(ix, iz, ixz, ix_new, iz_new, ixz_new) -> tuple[float, float, float, float]:
    """(LL, LN, NL, NN) taking primed derivatives with inertias (ix, iz, ixz) to those with the new inertias: the
    body moments L = Ix L' - Ixz N', N = Iz N' - Ixz L', primed again."""
    gamma = ix_new * iz_new - ixz_new * ixz_new
    return ((iz_new * ix - ixz_new * ixz) / gamma, (ixz_new * iz - iz_new * ixz) / gamma,
            (ixz_new * ix - ix_new * ixz) / gamma, (ix_new * iz - ixz_new * ixz) / gamma)


def retrim_alpha(alpha0: float, k: float, tas_fps: float, g: float, d: dict, label: str) -> float:
    """The level trim alpha (rad) at k times the weight trimmed at ``alpha0``, at the same airspeed, the elevator
    holding the pitching moment at zero (the module's equation; ``d``: Zu, Zw, Zde, Mu, Mw, Mde at the point)."""
    z_w = d["Zw"] - d["Zde"] * d["Mw"] / d["Mde"]
    z_u = d["Zu"] - d["Zde"] * d["Mu"] / d["Mde"]
    alpha = alpha0
    for _ in range(TRIM_ITERATIONS):
        residual = (z_w * tas_fps * (math.sin(alpha) - math.sin(alpha0)) + z_u * tas_fps * (math.cos(alpha) - math.cos(alpha0))
                    - g * (math.cos(alpha0) - k * math.cos(alpha)))
        slope = z_w * tas_fps * math.cos(alpha) - z_u * tas_fps * math.sin(alpha) - g * k * math.sin(alpha)
        step = residual / slope
        alpha -= step
        if not (math.isfinite(alpha) and abs(alpha) <= MAX_TRIM_ALPHA_RAD):
            break
        if abs(step) < 1e-13:
            return alpha
    raise HarnessError(f"The weight scale {k:g} leaves no level trim at {label} within "
                       f"{math.degrees(MAX_TRIM_ALPHA_RAD):g} deg of angle of attack the derivatives describe; "
                       "give a smaller weight uncertainty.")
