"""The classical and linear laws of thesis chapter 3, designed on the FC8 linear model (M 0.7, 40,000 ft).

- Pitch-rate feedback u = delta_eta - K q, K = -1.6 (3.8); on the plant, delta_eta = K q_c, so
  de = K (q_c - q).
- PI with an integral error state, gains by pole placement at -2.7 +- 1.3j and -6 on the reduced
  [w q] model (3.10), (3.11) (the printed matrix (3.11) has a typo; the gains follow from (3.10)):
  de = -Kw w - Kq q - Ki eps, eps' = q_c - q.
- C* = n_zp + (V_co / g) q (3.12), with a_zp = w' - U0 q + g sin(theta0) theta - x_p q' (3.13)
  (the state terms, as printed), V_co = 400 ft/s, x_p = 86 ft; feedback de = -0.19 (C*_c - C*) with the
  actuator, on the reduced [w q theta] model as (3.16) implies. On the plant the command of a pitch-rate
  step is the C* of a steady pull-up at that rate, C*_c = (U0 + V_co) q_c / g.

``classical_figures`` gives the gains, closed-loop modes, steady-state gains and T_theta that the
thesis prints, from our linear model; ``b747-harness classical`` prints them.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from controllers.base import Controller, Parameter
from controllers.design_model import design_point
from harness.state import Surfaces
from harness.plant.atmosphere import gravity_fps2
from harness.flight_points import reference_condition
from harness.errors import HarnessError
from harness.linear import linearise
from harness.state import Command, State

PITCH_RATE_GAIN = -1.6  # (3.8)
PI_POLES = (-2.7 + 1.3j, -2.7 - 1.3j, -6.0)  # section 3.1.3
CSTAR_GAIN = 0.19  # section 3.1.4, root locus
CROSSOVER_VELOCITY_FPS = 400.0
PILOT_STATION_FT = 86.0
ACTUATOR_ZETA, ACTUATOR_OMEGA_RAD_S = 0.7, 21.0  # the chapter-3 actuator
DESIGN_POINT_CH3 = Parameter("FC8", "design point of the linear model (thesis chapter 3: FC8)", per_case=False)


def _pair(values) -> dict[str, float]:
    a, b = values
    omega = math.sqrt(abs((a * b).real))
    return {"zeta": float(-(a + b).real / (2 * omega)), "omega_rad_s": omega}


def _by_magnitude(eigenvalues, names: tuple[str, ...]) -> dict[str, dict[str, float]]:
    """Pairs of roots, slowest first, named in that order."""
    roots = sorted(eigenvalues, key=abs)
    return {name: _pair(roots[2 * i: 2 * i + 2]) for i, name in enumerate(names)}


def _with_actuator(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The model driven through the second-order actuator: states [x, delta, delta'], input delta_c."""
    n = a.shape[0]
    w, z = ACTUATOR_OMEGA_RAD_S, ACTUATOR_ZETA
    big_a = np.zeros((n + 2, n + 2))
    big_a[:n, :n], big_a[:n, n] = a, b[:, 0]
    big_a[n, n + 1] = 1.0
    big_a[n + 1, n], big_a[n + 1, n + 1] = -w * w, -2 * z * w
    big_b = np.zeros((n + 2, 1))
    big_b[n + 1, 0] = w * w
    return big_a, big_b


@lru_cache(maxsize=8)
def chapter3_model(point_name: str = "FC8"):
    """[u w q theta] A, B of our linearisation, and the reference, at the design point."""
    point = design_point(point_name)
    longitudinal = linearise(point)[0]
    return longitudinal.a, longitudinal.b, reference_condition(point), float(gravity_fps2(point.altitude_ft))


def pi_gains(point_name: str = "FC8") -> dict[str, float]:
    """Kw, Kq, Ki placing (3.10) with the integral state at PI_POLES; de = -Kw w - Kq q - Ki eps."""
    from scipy.signal import place_poles
    a, b, _, _ = chapter3_model(point_name)
    a_aug = np.zeros((3, 3))
    a_aug[:2, :2] = a[1:3, 1:3]
    a_aug[2, 1] = -1.0  # eps' = q_c - q
    b_aug = np.vstack([b[1:3], [[0.0]]])
    k = place_poles(a_aug, b_aug, PI_POLES).gain_matrix[0]
    return {"Kw": float(k[0]), "Kq": float(k[1]), "Ki": float(k[2])}


def cstar_coefficients(point_name: str = "FC8") -> np.ndarray:
    """C* per [u w q theta] (3.13)-(3.15)."""
    a, _, ref, g = chapter3_model(point_name)
    unit_q, unit_theta = np.array([0, 0, 1.0, 0]), np.array([0, 0, 0, 1.0])
    a_zp = a[1] - ref.u_fps * unit_q + g * math.sin(ref.theta_rad) * unit_theta - PILOT_STATION_FT * a[2]
    return -a_zp / g + CROSSOVER_VELOCITY_FPS / g * unit_q


def classical_figures(point_name: str = "FC8") -> dict:
    """The chapter-3 laws' figures on the linear model (python-control, imported here: it is slow to import
    and brings matplotlib)."""
    import control
    a, b, _, _ = chapter3_model(point_name)
    unit_q = np.array([[0, 0, 1.0, 0]])
    # pitch-rate feedback (3.8)
    k = PITCH_RATE_GAIN
    closed = a - k * b @ unit_q
    prf = {"K": k, **_by_magnitude(np.linalg.eigvals(closed), ("phugoid", "short_period"))}
    reduced = control.ss(a[1:, 1:] - k * b[1:] @ unit_q[:, 1:], b[1:], unit_q[:, 1:], 0)  # (3.9)
    zeros = [z.real for z in control.zeros(reduced) if abs(z) > 1e-6]
    poles = sorted(control.poles(reduced), key=abs)
    numerator_gain = float(control.ss2tf(reduced).num[0][0][0])
    short_period_omega2 = float((poles[1] * poles[2]).real)
    # "allocate the feedback gain to the forward path" and drop the slow pole against the zero at 0
    prf["steady_state_gain"] = abs(k * numerator_gain * -zeros[0] / short_period_omega2)
    prf["T_theta_s"] = float(-1.0 / zeros[0])
    a_act, b_act = _with_actuator(a, b)
    feedback = np.zeros((1, 6))
    feedback[0, 2] = k
    prf["with_actuator"] = _by_magnitude(np.linalg.eigvals(a_act - b_act @ feedback),
                                         ("phugoid", "short_period", "actuator"))
    # PI by pole placement (3.10)-(3.11)
    gains = pi_gains(point_name)
    a_aug = np.zeros((3, 3))
    a_aug[:2, :2], a_aug[2, 1] = a[1:3, 1:3], -1.0
    b_aug = np.vstack([b[1:3], [[0.0]]])
    k_aug = np.array([[gains["Kw"], gains["Kq"], gains["Ki"]]])
    a_pi, b_pi = _with_actuator(a_aug, b_aug)
    k_pi = np.zeros((1, 5))
    k_pi[0, :3] = k_aug
    values = np.linalg.eigvals(a_pi - b_pi @ k_pi)
    pairs = sorted([v for v in values if v.imag > 1e-9], key=abs)
    real_roots = [v.real for v in values if abs(v.imag) <= 1e-9]
    pi = {**gains,
          "short_period": _pair([pairs[0], pairs[0].conjugate()]),
          "actuator": _pair([pairs[1], pairs[1].conjugate()]),
          "integral_pole_1_s": float(real_roots[0]),
          "without_actuator": {"short_period": _pair(sorted(np.linalg.eigvals(a_aug - b_aug @ k_aug), key=abs)[:2])}}
    q_loop = control.ss(a_aug - b_aug @ k_aug, np.array([[0.0], [0.0], [1.0]]), [[0, 1.0, 0]], 0)
    pi["steady_state_gain"] = float(control.dcgain(q_loop))
    # C* (3.12)-(3.17), reduced [w q theta] with the actuator
    c_star = cstar_coefficients(point_name)
    a_c, b_c = _with_actuator(a[1:, 1:], b[1:])
    c_out = np.zeros((1, 5))
    c_out[0, :3] = c_star[1:]
    open_loop = control.ss(a_c, b_c, c_out, 0)  # (3.16)
    closed_loop = control.feedback(-CSTAR_GAIN * open_loop, 1)  # de = -0.19 (C*_c - C*)
    roots = sorted(control.poles(closed_loop), key=abs)
    cstar = {"gain": CSTAR_GAIN, "V_co_fps": CROSSOVER_VELOCITY_FPS, "pilot_station_ft": PILOT_STATION_FT,
             "cstar_per_state": dict(zip(("u_fps", "w_fps", "q_rad_s", "theta_rad"), map(float, c_star))),
             "slow_pole_1_s": float(roots[0].real),
             "short_period": _pair(roots[1:3]), "actuator": _pair(roots[3:5]),
             "steady_state_gain": float(control.dcgain(closed_loop)),
             "open_loop_zeros": sorted(float(z.real) for z in control.zeros(open_loop) if abs(z) < 1e6)}
    return {"design_point": point_name, "pitch_rate_feedback": prf, "pi_pole_placement": pi, "cstar": cstar}


def elevator_loop(controller: Controller, point, channel: str, feedback: dict):
    """L(s) = A(s) sum_j K_j(s) G_j(s), python-control's, the loop broken at the elevator actuator's input
    (negative feedback): the law with its command at zero is elevator = -sum_j K_j(s) x_j, ``feedback``
    maps the longitudinal states it feeds back (harness.linear's names) to K_j (a number or a transfer
    function); A(s) is the elevator actuator of Table 7.1, G_j(s) the state x_j per elevator of the plant
    linearised at the point (actuator limits left out: the linear loop)."""
    import control

    from harness.plant.actuators import actuator_specs

    if channel != "elevator":
        raise HarnessError(f"Controller '{controller.name}' closes no loop on the {channel}; its channel is the elevator.")
    longitudinal, _ = linearise(point)
    rows = np.eye(len(longitudinal.states))
    loop = sum(gain * control.ss(longitudinal.a, longitudinal.b, rows[[longitudinal.states.index(name)]], 0)
               for name, gain in feedback.items())
    spec = actuator_specs()["elevator"]
    return control.tf(list(spec.numerator), list(spec.denominator)) * loop


class PitchRateFeedback(Controller):
    name = "pitch-rate-feedback"
    description = "pitch-rate feedback with the gain in the forward path"
    equations = "(3.8)"
    parameters = {"K": Parameter(PITCH_RATE_GAIN, "pitch-rate feedback gain, rad per rad/s (3.8)")}

    def update(self, t_s: float, state: State, command: Command) -> Surfaces:
        zeros = np.zeros(state.n_cases)
        return Surfaces(self.params["K"] * (command.q_cmd_rad_s - state.q_rad_s), zeros, zeros)

    def loop_transfer(self, point, channel: str):
        """L(s) = K A(s) G_q(s) (``elevator_loop``): elevator = -K q."""
        return elevator_loop(self, point, channel, {"q_rad_s": float(self.params["K"])})


class PIPlacement(Controller):
    name = "pi-placement"
    description = "PI with an integral error state, gains by pole placement"
    equations = "(3.10), (3.11)"
    parameters = {
        "Kw": Parameter(0.2386, "w gain, rad per ft/s (section 3.1.3)"),
        "Kq": Parameter(-14.8554, "q gain, rad per rad/s (section 3.1.3)"),
        "Ki": Parameter(199.6376, "integral gain, rad per rad (section 3.1.3)"),
    }

    def reset(self, state: State, dt_s: float) -> None:
        self.dt_s = dt_s
        self.integral = np.zeros(state.n_cases)

    def update(self, t_s: float, state: State, command: Command) -> Surfaces:
        p = self.params
        elevator = -p["Kw"] * state.w_pert_fps - p["Kq"] * state.q_rad_s - p["Ki"] * self.integral
        self.integral = self.integral + (command.q_cmd_rad_s - state.q_rad_s) * self.dt_s
        zeros = np.zeros(state.n_cases)
        return Surfaces(elevator, zeros, zeros)

    def loop_transfer(self, point, channel: str):
        """``elevator_loop``: elevator = -(Kw w + (Kq - Ki / s) q), the integral of the error in continuous time."""
        import control

        p = self.params
        return elevator_loop(self, point, channel, {"w_fps": float(p["Kw"]),
                                                    "q_rad_s": control.tf([float(p["Kq"]), -float(p["Ki"])], [1, 0])})


class CStar(Controller):
    name = "cstar"
    description = "C* feedback (blend of normal load factor at the pilot and pitch rate)"
    equations = "(3.12)-(3.17)"
    parameters = {"gain": Parameter(CSTAR_GAIN, "C* feedback gain, rad per g (section 3.1.4)", positive=True),
                  "design_point": DESIGN_POINT_CH3}

    def __init__(self, **params):
        super().__init__(**params)
        self.coefficients = cstar_coefficients(self.params["design_point"])
        _, _, ref, g = chapter3_model(self.params["design_point"])
        self.cstar_per_q = (ref.u_fps + CROSSOVER_VELOCITY_FPS) / g

    def update(self, t_s: float, state: State, command: Command) -> Surfaces:
        c = self.coefficients
        cstar = (c[0] * state.u_pert_fps + c[1] * state.w_pert_fps + c[2] * state.q_rad_s
                 + c[3] * state.theta_pert_rad)
        elevator = -self.params["gain"] * (self.cstar_per_q * command.q_cmd_rad_s - cstar)
        zeros = np.zeros(state.n_cases)
        return Surfaces(elevator, zeros, zeros)

    def loop_transfer(self, point, channel: str):
        """``elevator_loop``: elevator = gain C* = -sum_j (-gain c_j) x_j, the C* blend of the design point."""
        gain = float(self.params["gain"])
        return elevator_loop(self, point, channel, {name: -gain * float(c) for name, c in
                                                    zip(("u_fps", "w_fps", "q_rad_s", "theta_rad"), self.coefficients)})


CLASSICAL_CONTROLLERS = [PitchRateFeedback, PIPlacement, CStar]
