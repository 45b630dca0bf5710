"""The B747 of the native plant written as a JSBSim aircraft: generated from the aircraft data.

    python -m harness.jsbsim.model [DIR]      (default: the aircraft folder, aircraft/b747/)

writes ``b747.xml`` (metrics, mass, planet, aerodynamics) and ``Systems/b747-fcs.xml`` (the actuators). The
derivative tables are JSBSim 2-D ``<table>``s on Mach and altitude with exactly the breakpoints and
values of the native plant's schedule (harness.plant.aircraft_data), printed so that they read back bit
for bit; tests fail if the XML and the data disagree. How the file expresses the model:

- forces are mass x (nominal specific force + derivative terms in the perturbations from the
  reference condition), moments inertia x derivative terms; the primed lateral angular accelerations
  p' and r' become body moments L = Ix p' - Ixz r', N = Iz r' - Ixz p' (PROVENANCE.md). JSBSim's
  ``<ixz>`` has the opposite sign to CR-2144's body-axis Ixz (checked against the native plant with a
  roll/yaw-coupled response), so the file holds -Ixz;
- the reference condition (U0, W0, theta0) is the run's initial condition, read from JSBSim's
  ``ic/*`` properties: set at reset by the backend or by a script's initialisation file, so one file
  serves every point;
- the planet is the 1976 standard's sphere (R = 6,356,766 m, GM = g0 R^2, not rotating): JSBSim's
  gravity is then the native plant's g(h) exactly. Level flight over a sphere needs a steady pitch
  rate q0 = -V / (R + h) and slightly less lift; the nominal forces include those terms and the
  aerodynamics see q - q0, so trim holds as on the native plant's flat Earth;
- mass properties are fixed (FC3-FC10, 636,636 lb): JSBSim cannot change inertias at run time. Forces
  and moments are built from JSBSim's own mass and inertias, so the derivative accelerations are exact;
  only the inertia-coupling terms differ where the native plant interpolates mass (points that blend
  FC1 or FC2, e.g. approach);
- the actuators are exact for the command held over a frame, as the native plant holds it over its step:
  each transfer function discretised for a held command (zero-order hold, output at the end of the frame)
  and written as the JSBSim filters whose Tustin images those are (filter_sections), so the file holds
  for one frame time (``fcs/actuator-frame-dt-sec``; aircraft_root_for_step). The aerodynamics use the
  surface at the start of the frame: JSBSim integrates the next frame with Adams-Bashforth 2, which carries
  it to the middle of the frame, where the native plant's RK4 has it on average.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from harness.jsbsim.properties import (
    ALTITUDE_PROPERTY, COMMAND_PROPERTIES, DERIVATIVE_PROPERTY, MACH_PROPERTY, Q0,
    RUDDER_LIMIT_PROPERTY, THETA0, U0, W0,
)
from harness.plant.actuators import SURFACES, actuator_specs
from harness.plant.aircraft_data import (
    AIRCRAFT_NAME, DERIVATIVES, ScheduleTable, aircraft_dir, aircraft_root, default_schedule, load_conditions,
    read_rudder_limit_schedule,
)
from harness.plant.native import DEFAULT_DT_S
from harness.units import EARTH_RADIUS_M, FT_PER_M, G0_FPS2
from harness.console import say
from harness.outputs import whole

AIRCRAFT_FILE = "b747.xml"
FCS_FILE = "Systems/b747-fcs.xml"  # JSBSim looks for <system file> in the aircraft's Systems/
STEP_PROPERTY = "fcs/actuator-frame-dt-sec"  # the frame time the FCS file was generated for
EARTH_RADIUS_FT = EARTH_RADIUS_M * FT_PER_M
GM_FT3_S2 = G0_FPS2 * EARTH_RADIUS_FT**2


def _number(x: float) -> str:
    return repr(float(x))


def _table_xml(schedule: ScheduleTable, name: str, indent: str) -> str:
    k = schedule.index(name)
    header = " ".join(f"{_number(h):>22}" for h in schedule.altitude_ft)
    rows = [f"{indent}    {' ' * 22} {header}"]
    for i, mach in enumerate(schedule.mach):
        values = " ".join(f"{_number(v):>22}" for v in schedule.values[i, :, k])
        rows.append(f"{indent}    {_number(mach):>22} {values}")
    data = "\n".join(rows)
    return (
        f'{indent}<function name="{DERIVATIVE_PROPERTY.format(name)}">\n'
        f"{indent}  <table>\n"
        f'{indent}    <independentVar lookup="row">{MACH_PROPERTY}</independentVar>\n'
        f'{indent}    <independentVar lookup="column">{ALTITUDE_PROPERTY}</independentVar>\n'
        f"{indent}    <tableData>\n{data}\n{indent}    </tableData>\n"
        f"{indent}  </table>\n"
        f"{indent}</function>\n"
    )


def _terms(pairs: list[tuple[str, str]]) -> str:
    """<sum> of derivative x perturbation products."""
    return "".join(
        f"          <product><property>{DERIVATIVE_PROPERTY.format(d)}</property><property>{x}</property></product>\n"
        for d, x in pairs
    )


U, W, Q = "aero/perturbation/u-fps", "aero/perturbation/w-fps", "aero/perturbation/q-rad_sec"
P, R, BETA = "velocities/p-aero-rad_sec", "velocities/r-aero-rad_sec", "aero/beta-rad"
WDOT = "accelerations/wdot-ft_sec2"
DE, DA, DR = (f"fcs/{s}-start-rad" for s in SURFACES)
MASS = "inertia/mass-slugs"
# gravity of the sphere at the current altitude, GM / (R + h)^2: JSBSim's own value, computed here from
# the position so that it is current even in the first evaluation at run_ic (JSBSim's
# accelerations/gravity-ft_sec2 is still the pre-initialisation value then)
GRAVITY = "aero/reference/gravity-ft_sec2"

_X_TERMS = [("Xu", U), ("Xw", W), ("Xde", DE)]
_Z_TERMS = [("Zu", U), ("Zw", W), ("Zq", Q), ("Zwdot", WDOT), ("Zde", DE)]
_M_TERMS = [("Mu", U), ("Mw", W), ("Mq", Q), ("Mwdot", WDOT), ("Mde", DE)]
_Y_TERMS = [("Ybeta", BETA), ("Yda", DA), ("Ydr", DR)]
_L_TERMS = [("Lbeta_p", BETA), ("Lp_p", P), ("Lr_p", R), ("Lda_p", DA), ("Ldr_p", DR)]
_N_TERMS = [("Nbeta_p", BETA), ("Np_p", P), ("Nr_p", R), ("Nda_p", DA), ("Ndr_p", DR)]


def aircraft_xml(schedule: ScheduleTable | None = None) -> str:
    schedule = default_schedule() if schedule is None else schedule
    c = load_conditions().loc["FC8"]  # FC3-FC10 share weight and inertias
    tables = "".join(_table_xml(schedule, name, "    ") for name in DERIVATIVES)
    return f"""<?xml version="1.0"?>
<!-- GENERATED by `python -m harness.jsbsim.model` from aircraft/b747/*.csv: do not edit by hand.
     The B747 derivative model of NASA CR-2144 (thesis equations (6.21)-(6.22)) for JSBSim. -->
<fdm_config name="b747" version="2.0" release="BETA">
  <fileheader>
    <author>b747-harness</author>
    <description>Boeing 747-100, NASA CR-2144 body-axis stability derivatives scheduled on Mach and altitude</description>
  </fileheader>
  <metrics>
    <wingarea unit="FT2">5500</wingarea>
    <wingspan unit="FT">195.68</wingspan>
    <chord unit="FT">27.31</chord>
    <location name="AERORP" unit="IN"><x>0</x><y>0</y><z>0</z></location>
    <location name="EYEPOINT" unit="IN"><x>0</x><y>0</y><z>0</z></location>
    <location name="VRP" unit="IN"><x>0</x><y>0</y><z>0</z></location>
  </metrics>
  <planet name="1976-standard-sphere">
    <semimajor_axis unit="FT">{_number(EARTH_RADIUS_FT)}</semimajor_axis>
    <semiminor_axis unit="FT">{_number(EARTH_RADIUS_FT)}</semiminor_axis>
    <rotation_rate unit="RAD/SEC">0</rotation_rate>
    <GM unit="FT3/SEC2">{_number(GM_FT3_S2)}</GM>
    <J2>0</J2>
  </planet>
  <mass_balance>
    <ixx unit="SLUG*FT2">{_number(c['Ix_slugft2'])}</ixx>
    <iyy unit="SLUG*FT2">{_number(c['Iy_slugft2'])}</iyy>
    <izz unit="SLUG*FT2">{_number(c['Iz_slugft2'])}</izz>
    <!-- JSBSim's sign convention: -Ixz of CR-2144's body axes -->
    <ixz unit="SLUG*FT2">{_number(-c['Ixz_slugft2'])}</ixz>
    <emptywt unit="LBS">{_number(c['weight_lb'])}</emptywt>
    <location name="CG" unit="IN"><x>0</x><y>0</y><z>0</z></location>
  </mass_balance>
  <ground_reactions/>
  <propulsion/>
  <system file="{Path(FCS_FILE).stem}"/>
  <aerodynamics>
    <!-- derivatives at the current Mach and altitude: 2-D tables, linear and clamped -->
{tables}
    <function name="{GRAVITY}">
      <quotient>
        <value>{_number(GM_FT3_S2)}</value>
        <pow><sum><value>{_number(EARTH_RADIUS_FT)}</value><property>{ALTITUDE_PROPERTY}</property></sum><value>2</value></pow>
      </quotient>
    </function>
    <!-- pitch rate of level flight over the sphere, q0 = -V / (R + h) at the initial condition -->
    <function name="{Q0}">
      <quotient>
        <product><value>-1</value><property>ic/vt-fps</property></product>
        <sum><value>{_number(EARTH_RADIUS_FT)}</value><property>ic/h-sl-ft</property></sum>
      </quotient>
    </function>
    <!-- perturbations from the reference condition; q relative to the level-flight pitch rate q0 -->
    <function name="{U}">
      <difference><property>velocities/u-aero-fps</property><property>{U0}</property></difference>
    </function>
    <function name="{W}">
      <difference><property>velocities/w-aero-fps</property><property>{W0}</property></difference>
    </function>
    <function name="{Q}">
      <difference><property>velocities/q-aero-rad_sec</property><property>{Q0}</property></difference>
    </function>
    <!-- primed lateral angular accelerations p' and r' (rad/s^2) -->
    <function name="aero/primed/pdot-rad_sec2">
      <sum>
{_terms(_L_TERMS)}        </sum>
    </function>
    <function name="aero/primed/rdot-rad_sec2">
      <sum>
{_terms(_N_TERMS)}        </sum>
    </function>
    <axis name="X">
      <function name="aero/force/x-lbs">
        <description>m (g sin(theta0) + q0 W0 + Xu u + Xw w + Xde de)</description>
        <product>
          <property>{MASS}</property>
          <sum>
            <product><property>{GRAVITY}</property><sin><property>{THETA0}</property></sin></product>
            <product><property>{Q0}</property><property>{W0}</property></product>
{_terms(_X_TERMS)}          </sum>
        </product>
      </function>
    </axis>
    <axis name="Y">
      <function name="aero/force/y-lbs">
        <description>m (Ybeta beta + Yda da + Ydr dr)</description>
        <product>
          <property>{MASS}</property>
          <sum>
{_terms(_Y_TERMS)}          </sum>
        </product>
      </function>
    </axis>
    <axis name="Z">
      <function name="aero/force/z-lbs">
        <description>m (-g cos(theta0) - q0 U0 + Zu u + Zw w + Zq q + Zwdot wdot + Zde de)</description>
        <product>
          <property>{MASS}</property>
          <sum>
            <product><value>-1</value><property>{GRAVITY}</property><cos><property>{THETA0}</property></cos></product>
            <product><value>-1</value><property>{Q0}</property><property>{U0}</property></product>
{_terms(_Z_TERMS)}          </sum>
        </product>
      </function>
    </axis>
    <axis name="ROLL">
      <function name="aero/moment/l-lbsft">
        <description>Ix p' - Ixz r' (JSBSim's ixz property is -Ixz)</description>
        <sum>
          <product><property>inertia/ixx-slugs_ft2</property><property>aero/primed/pdot-rad_sec2</property></product>
          <product><property>inertia/ixz-slugs_ft2</property><property>aero/primed/rdot-rad_sec2</property></product>
        </sum>
      </function>
    </axis>
    <axis name="PITCH">
      <function name="aero/moment/m-lbsft">
        <description>Iy (Mu u + Mw w + Mq q + Mwdot wdot + Mde de); wdot is the previous frame's</description>
        <product>
          <property>inertia/iyy-slugs_ft2</property>
          <sum>
{_terms(_M_TERMS)}          </sum>
        </product>
      </function>
    </axis>
    <axis name="YAW">
      <function name="aero/moment/n-lbsft">
        <description>Iz r' - Ixz p'</description>
        <sum>
          <product><property>inertia/izz-slugs_ft2</property><property>aero/primed/rdot-rad_sec2</property></product>
          <product><property>inertia/ixz-slugs_ft2</property><property>aero/primed/pdot-rad_sec2</property></product>
        </sum>
      </function>
    </axis>
  </aerodynamics>
</fdm_config>
"""


def _padded(polynomial, degree: int) -> np.ndarray:
    polynomial = np.atleast_1d(np.asarray(polynomial, dtype=float))
    return np.r_[np.zeros(degree + 1 - len(polynomial)), polynomial]


def bilinear_preimage(numerator_z, denominator_z, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The continuous transfer function (descending powers of s, constant term of the denominator 1) whose
    bilinear (Tustin) image at dt_s is numerator_z / denominator_z (descending powers of z, one degree n):
    z = (1 + s dt/2) / (1 - s dt/2) substituted and both sides multiplied by (1 - s dt/2)^n."""
    n = len(denominator_z) - 1
    plus, minus = np.poly1d([dt_s / 2, 1.0]), np.poly1d([-dt_s / 2, 1.0])
    numerator, denominator = (_padded(sum(float(b) * plus ** (n - k) * minus ** k for k, b in enumerate(_padded(c, n))).coeffs, n)
                              for c in (numerator_z, denominator_z))
    return numerator / denominator[-1], denominator / denominator[-1]


def held_command_response(numerator, denominator, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The actuator exact for a command held over a frame of dt_s, output the surface at the END of the frame
    that set it: x_{j+1} = Ad x_j + Bd u_j, y_j = C x_{j+1} (z times the zero-order hold); gain at rest exact."""
    from scipy import signal

    a, b, c, d = signal.tf2ss(numerator, denominator)
    ad, bd = signal.cont2discrete((a, b, c, d), dt_s, method="zoh")[:2]
    numerator_z, denominator_z = signal.ss2tf(ad, bd, c @ ad, c @ bd)
    return numerator_z[0] * (numerator[-1] / denominator[-1]) * np.sum(denominator_z) / np.sum(numerator_z[0]), denominator_z


def filter_sections(numerator, denominator, dt_s: float) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """JSBSim filters in cascade, (element, numerator, denominator in s), whose Tustin images at dt_s multiply
    to held_command_response exactly: one second_order_filter up to second order; the rudder's third
    factored in z, a lead_lag_filter for the discrete lag (1 - p) z / (z - p) of the real pole p (the
    response's zero at z = 0), then a second_order_filter for the rest."""
    numerator_z, denominator_z = held_command_response(numerator, denominator, dt_s)
    numerator_z, denominator_z = numerator_z / denominator_z[0], denominator_z / denominator_z[0]
    scale = denominator[-1] / denominator[0]  # the second-order filter's c6 the transfer function's constant term
    if len(denominator_z) <= 3:
        return [("second_order_filter", *(scale * c for c in bilinear_preimage(_padded(numerator_z, 2), denominator_z, dt_s)))]
    poles = np.roots(denominator_z)
    pole = poles[np.argmin(np.abs(poles.imag))].real
    quadratic, _ = np.polydiv(denominator_z, [1.0, -pole])
    lag = (np.array([1.0 - pole, 0.0]), np.array([1.0, -pole]))
    rest = (_padded(numerator_z[:-1], 2) / (1.0 - pole), quadratic)  # numerator_z / z (its last term is 0)
    return [("lead_lag_filter", *bilinear_preimage(*lag, dt_s)),
            ("second_order_filter", *(scale * c for c in bilinear_preimage(*rest, dt_s)))]


def _filter_xml(element: str, name: str, input_property: str, numerator, denominator, indent: str) -> str:
    """A lead_lag_filter or second_order_filter, every coefficient written (a missing one crashes JSBSim)."""
    order = 1 if element == "lead_lag_filter" else 2
    values = [*_padded(numerator, order), *_padded(denominator, order)]
    coefficients = "".join(f"<c{i + 1}>{_number(v)}</c{i + 1}>" for i, v in enumerate(values))
    return (f'{indent}<{element} name="{name}">\n{indent}  <input>{input_property}</input>\n'
            f"{indent}  {coefficients}\n{indent}</{element}>\n")


def fcs_xml(rudder_variant: str = "thesis", dt_s: float = DEFAULT_DT_S) -> str:
    specs = actuator_specs(rudder_variant)
    vc_kts, limit_rad = read_rudder_limit_schedule()
    schedule_rows = "\n".join(f"            {_number(v)} {_number(lim)}" for v, lim in zip(vc_kts, limit_rad))
    channels = []
    for surface in SURFACES:
        spec = specs[surface]
        cmd, clipped, start, end = (f"fcs/{surface}-{x}-rad" for x in ("cmd", "cmd-clipped", "start", "end"))
        if spec.position_limit_rad is None:
            low, high = "fcs/rudder-limit-neg-rad", RUDDER_LIMIT_PROPERTY
        else:
            low, high = _number(-spec.position_limit_rad), _number(spec.position_limit_rad)
        body = (f'      <pure_gain name="{clipped}">\n        <input>{cmd}</input>\n'
                f"        <gain>1</gain>\n        <clipto><min>{low}</min><max>{high}</max></clipto>\n"
                f"      </pure_gain>\n      <!-- the surface at the start of this frame: the end of the last one -->\n"
                f'      <pure_gain name="{start}">\n        <input>{end}</input>\n        <gain>1</gain>\n      </pure_gain>\n')
        sections = filter_sections(spec.numerator, spec.denominator, dt_s)
        source = clipped
        for i, (element, numerator, denominator) in enumerate(sections):
            name = f"fcs/{surface}-filtered-rad" if i == len(sections) - 1 else f"fcs/{surface}-lag-rad"
            body += _filter_xml(element, name, source, numerator, denominator, "      ")
            source = name
        body += (f'      <actuator name="{end}">\n        <input>{source}</input>\n'
                 f"        <rate_limit>{_number(spec.rate_limit_rad_s)}</rate_limit>\n"
                 f"        <clipto><min>{low}</min><max>{high}</max></clipto>\n      </actuator>\n"
                 f'      <fcs_function name="fcs/{surface}-pos-rad">\n        <function><product><value>0.5</value>'
                 f"<sum><property>{start}</property><property>{end}</property></sum></product></function>\n"
                 f"      </fcs_function>\n")
        channels.append(f'    <channel name="{surface}">\n{body}    </channel>\n')
    declarations = "".join(f'  <property value="0">{p}</property>\n' for p in COMMAND_PROPERTIES)
    declarations += f'  <property value="{_number(dt_s)}">{STEP_PROPERTY}</property>\n'
    return f"""<?xml version="1.0"?>
<!-- GENERATED by `python -m harness.jsbsim.model` from aircraft/b747/actuators.csv and
     rudder_limit_schedule.csv for a frame of {_number(dt_s)} s: do not edit by hand. Thesis section 7.2,
     Table 7.1: each surface is command clip, transfer function, 60 deg/s rate limit, position clip. The
     filters' coefficients are those whose Tustin images are the transfer function discretised exactly
     for a command held over the frame (exact at this frame time only); X-end-rad is the surface at the
     end of the frame, X-start-rad at its start (what the aerodynamics use: JSBSim's Adams-Bashforth
     integration in the next frame carries it to mid-frame), X-pos-rad their mean. Commands and
     positions are perturbations from trim, rad. -->
<system name="b747-fcs">
{declarations}  <channel name="rudder-limit">
    <fcs_function name="{RUDDER_LIMIT_PROPERTY}">
      <description>SECONDARY-SOURCED schedule (rudder_limit_schedule.csv): limit on calibrated airspeed</description>
      <function>
        <table>
          <independentVar lookup="row">velocities/vc-kts</independentVar>
          <tableData>
{schedule_rows}
          </tableData>
        </table>
      </function>
    </fcs_function>
    <pure_gain name="fcs/rudder-limit-neg-rad">
      <input>{RUDDER_LIMIT_PROPERTY}</input>
      <gain>-1</gain>
    </pure_gain>
  </channel>
{''.join(channels)}</system>
"""


def write_aircraft(directory: Path | None = None, dt_s: float = DEFAULT_DT_S) -> list[Path]:
    directory = aircraft_dir() if directory is None else Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in ((AIRCRAFT_FILE, aircraft_xml()), (FCS_FILE, fcs_xml(dt_s=dt_s))):
        path = directory / name
        path.parent.mkdir(exist_ok=True)
        with whole(path) as temporary:
            temporary.write_text(text)
        written.append(path)
    return written


def aircraft_root_for_step(dt_s: float) -> Path:
    """A JSBSim root whose actuators are exact at a frame of dt_s: the packaged one at DEFAULT_DT_S, else one
    written for dt_s into the user's cache (B747_HARNESS_CACHE, default ~/.cache/b747-harness), kept while it is
    what the data gives."""
    if float(dt_s) == DEFAULT_DT_S:
        return aircraft_root()
    cache = Path(os.environ.get("B747_HARNESS_CACHE") or Path.home() / ".cache" / "b747-harness")
    root = cache / "jsbsim" / f"dt-{float(dt_s)!r}"
    directory = root / "aircraft" / AIRCRAFT_NAME
    if not all((directory / name).is_file() and (directory / name).read_text() == text
               for name, text in ((AIRCRAFT_FILE, aircraft_xml()), (FCS_FILE, fcs_xml(dt_s=dt_s)))):
        write_aircraft(directory, dt_s)
    return root


if __name__ == "__main__":
    for path in write_aircraft(Path(sys.argv[1]) if len(sys.argv) > 1 else None):
        say(f"wrote {path}")
