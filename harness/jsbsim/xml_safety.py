"""What is refused in an aircraft root or a script, each in one sentence: before JSBSim reads the files, and
after a child process has loaded the aircraft (its mass, its inertias, the properties the harness reads).

Before JSBSim: files that are not regular files of a bounded size, XML entities (JSBSim does not expand them),
malformed XML, a number that is nan or infinite, a file reference (``file=``, a script's ``initialize``) that
leads outside the aircraft root, mass-balance entries no aircraft has and an ``<aerodynamics>`` with no axis.
A script must ``<use>`` the root's aircraft. After JSBSim loaded the aircraft in a child process (some
malformed files abort the process that loads them): every property the backend reads must exist, and the
total mass, the inertias and each point mass as JSBSim has them must be physical and plausible for the B747.
"""

from __future__ import annotations

import functools
import json
import math
import os
import stat
import subprocess
import sys
import xml.etree.ElementTree as ElementTree
from pathlib import Path

from harness.errors import HarnessError
from harness.plant.aircraft_data import AIRCRAFT_NAME

MAX_AIRCRAFT_FILE_BYTES = 16 * 2**20  # the packaged aircraft's files are under 100 kB
# the derivative model divides its mass and inertias out (forces are mass x specific force, moments inertia x
# angular acceleration), so a mass far from the data's is not another aircraft but a file that is not the B747
MASS_FACTOR = 2.0
_FREE_TEXT = frozenset({"fileheader", "description", "notify"})  # words, not numbers (also in their children)
# where JSBSim looks for a file an aircraft file names: the aircraft's folder, its Systems/, the root's
# systems/ and engine/ folders, the root itself
_AIRCRAFT_BASES = (("aircraft", AIRCRAFT_NAME), ("aircraft", AIRCRAFT_NAME, "Systems"), ("systems",), ("engine",), ())


def refuse_entities(path: Path, text: str) -> None:
    """An XML entity declaration is refused: JSBSim does not expand it and would run with an empty value."""
    if "<!ENTITY" in text:
        raise HarnessError(f"{path} declares an XML entity (<!ENTITY ...>), which JSBSim does not expand; write the "
                           "value in place.")


def read_xml(path: Path, what: str = "aircraft file", numbers: bool = True) -> ElementTree.Element:
    """A regular file of at most 16 MiB, without entities, well-formed, every number in it finite (unless not
    ``numbers``): its root element."""
    try:
        status = path.stat()
        if not stat.S_ISREG(status.st_mode):
            raise HarnessError(f"The {what} {path} is not a regular file; give files, not devices, pipes or links "
                               "to them.")
        if status.st_size > MAX_AIRCRAFT_FILE_BYTES:
            raise HarnessError(f"The {what} {path} is {status.st_size / 2**20:.0f} MiB; {what}s are at most "
                               f"{MAX_AIRCRAFT_FILE_BYTES // 2**20} MiB.")
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise HarnessError(f"Cannot read the {what} {path}: {exc.strerror}.") from None
    refuse_entities(path, text)
    try:
        tree = ElementTree.fromstring(text)
    except (ElementTree.ParseError, RecursionError) as exc:
        raise HarnessError(f"The {what} {path} is not well-formed XML: {exc}.") from None
    if numbers:
        refuse_non_finite(path, tree, what)
    return tree


def _non_finite(token: str) -> bool:
    try:
        return not math.isfinite(float(token))
    except ValueError:
        return False


def refuse_non_finite(path: Path, element: ElementTree.Element, what: str = "aircraft file") -> None:
    """A nan or an infinity where JSBSim reads a number (an attribute, or an element's text made of numbers alone)."""
    stack = [element]  # not recursive: a document may nest deeper than Python's recursion limit
    while stack:
        element = stack.pop()
        if element.tag in _FREE_TEXT:
            continue
        for key, value in element.attrib.items():
            if _non_finite(value.strip()):
                raise HarnessError(f"The {what} {path} gives {key}=\"{value}\" in a <{element.tag}>; give a finite "
                                   "number.")
        tokens = (element.text or "").split() if len(element) == 0 else []
        bad = [t for t in tokens if _non_finite(t)]
        if bad and all(_is_number(t) for t in tokens):
            raise HarnessError(f"The {what} {path} gives <{element.tag}> {bad[0]}; give a finite number.")
        stack.extend(reversed(element))


def _is_number(token: str) -> bool:
    try:
        float(token)
        return True
    except ValueError:
        return False


def inside(root: Path, base: Path, reference: str) -> Path | None:
    """The file ``reference`` names from ``base`` (as written, links not followed), or None when it leads
    outside ``root``."""
    candidate = Path(os.path.normpath(base / reference))
    if Path(reference).is_absolute() or not candidate.is_relative_to(root):
        return None
    return candidate


def refuse_outside(path: Path, tree: ElementTree.Element, root: Path, bases: list[Path], what: str) -> list[Path]:
    """Every ``file=`` of the document read from any of ``bases`` (JSBSim tries them in turn) stays inside ``root``;
    the files so named that exist."""
    found = []
    for element in tree.iter():
        reference = element.get("file")
        if reference is None:
            continue
        for base in bases:
            for name in {reference, reference if reference.endswith(".xml") else f"{reference}.xml"}:
                target = inside(root, base, name)
                if target is None:
                    raise HarnessError(f"The {what} {path} names the file '{reference}' (<{element.tag} file=...>), "
                                       f"which leads outside the aircraft root {root}; name a file inside it.")
                if target.is_file():
                    found.append(target)
    return found


def check_mass_balance(path: Path, tree: ElementTree.Element | str) -> None:
    """Refuse mass properties no aircraft has, as the file writes them: an empty weight or a moment of inertia that
    is not a finite positive number, or principal inertias that break the triangle inequality (Ixx + Iyy >= Izz
    and its kin); and an ``<aerodynamics>`` with no ``<axis>``."""
    if isinstance(tree, str):
        try:
            tree = ElementTree.fromstring(tree)
        except ElementTree.ParseError as exc:
            raise HarnessError(f"The aircraft file {path} is not well-formed XML: {exc}.") from None
    balance = tree.find("mass_balance")
    if balance is None:
        raise HarnessError(f"The aircraft file {path} has no <mass_balance>.")
    values = {}
    for name in ("emptywt", "ixx", "iyy", "izz"):
        element = balance.find(name)
        try:
            values[name] = float(element.text)
        except (AttributeError, TypeError, ValueError):
            raise HarnessError(f"The aircraft file {path} gives no number for mass_balance/{name}.") from None
        if not (math.isfinite(values[name]) and values[name] > 0.0):
            raise HarnessError(f"The aircraft file {path} gives mass_balance/{name} = {element.text.strip()}; "
                               "give a finite number above 0.")
    ixx, iyy, izz = values["ixx"], values["iyy"], values["izz"]
    if ixx + iyy < izz or iyy + izz < ixx or izz + ixx < iyy:
        raise HarnessError(f"The aircraft file {path} gives inertias ixx {ixx:g}, iyy {iyy:g}, izz {izz:g} that no "
                           "body has (each must be at most the sum of the other two).")
    aerodynamics = tree.find("aerodynamics")
    if aerodynamics is None or (aerodynamics.get("file") is None and aerodynamics.find("axis") is None):
        raise HarnessError(f"The aircraft file {path} has {'an empty' if aerodynamics is not None else 'no'} "
                           "<aerodynamics>: no <axis> gives a force or a moment (python -m harness.jsbsim.model writes "
                           "the six).")


def validate_aircraft_root(root: Path) -> Path:
    """Refuse a root without aircraft/b747/b747.xml, one whose files fail ``read_xml`` or name a file outside the
    root, whose mass balance no aircraft has, or whose aircraft JSBSim cannot load (or loads without a property the
    harness reads, or with a mass or inertias no B747 has) and fly to finite states; the resolved root."""
    root = Path(root).resolve()
    aircraft_file = root / "aircraft" / AIRCRAFT_NAME / f"{AIRCRAFT_NAME}.xml"
    if not aircraft_file.is_file():
        raise HarnessError(f"No JSBSim aircraft at {aircraft_file}; --aircraft-root must hold "
                           f"aircraft/{AIRCRAFT_NAME}/{AIRCRAFT_NAME}.xml.")
    bases = [root.joinpath(*parts) for parts in _AIRCRAFT_BASES]
    queue, seen = sorted(aircraft_file.parent.rglob("*.xml")), set()
    while queue:
        path = queue.pop(0)
        if path in seen:
            continue
        seen.add(path)
        if not path.resolve().is_relative_to(root):  # a link: JSBSim would read the file it leads to
            raise HarnessError(f"The aircraft file {path} is a link to {path.resolve()}, outside the aircraft root "
                               f"{root}; copy the file into the root.")
        tree = read_xml(path, numbers=path != aircraft_file)
        if path == aircraft_file:  # its mass balance first, in its own words
            check_mass_balance(path, tree)
            refuse_non_finite(path, tree)
        queue += refuse_outside(path, tree, root, bases, "aircraft file")
    _validate(str(root), str(aircraft_file), max(p.stat().st_mtime_ns for p in seen))
    return root


def check_script_use(script: Path, tree: ElementTree.Element, root: Path) -> None:
    """The script flies the root's aircraft (``<use aircraft="b747" initialize=...>``), from an initialisation file
    inside the root that passes ``read_xml``, and names no file outside the root; no point mass set below 0."""
    root = Path(root).resolve()
    uses = list(tree.iter("use"))
    if not uses:
        raise HarnessError(f"The script {script} has no <use aircraft=\"{AIRCRAFT_NAME}\" initialize=\"...\"/>; JSBSim "
                           "could not load the script without one (it says what to fly and from where).")
    folder = root / "aircraft" / AIRCRAFT_NAME
    for use in uses:
        if use.get("aircraft") != AIRCRAFT_NAME:
            raise HarnessError(f"The script {script} flies the aircraft '{use.get('aircraft', '')}'; accepted: "
                               f"'{AIRCRAFT_NAME}', the aircraft of the root {root} the harness checks.")
        name = use.get("initialize", "")
        if not name.strip():
            raise HarnessError(f"The script {script} names no initialisation file (<use initialize=...>).")
        target = inside(root, folder, name if name.endswith(".xml") else f"{name}.xml")
        if target is None:
            raise HarnessError(f"The script {script} initialises from '{name}', which leads outside the aircraft root "
                               f"{root}; name a file in {folder}.")
        if not target.is_file():
            raise HarnessError(f"The script {script} initialises from '{name}', but there is no {target}.")
        read_xml(target, "initialisation file")
    refuse_outside(script, tree, root, [folder, root], "script")
    for element in tree.iter():
        value = element.get("value", "0")
        if element.get("name", "").startswith("inertia/pointmass-weight") and _is_number(value) and float(value) < 0:
            raise HarnessError(f"The script {script} sets {element.get('name')} to {element.get('value')} lb; "
                               "accepted: 0 lb or more.")


# Loads the aircraft in a child process and flies it a second. JSBSim's messages go to stderr, one line a record,
# its exception's last line last; stdout gets one JSON line: the properties the harness reads that the aircraft
# lacks, and its mass properties. os._exit skips destroying the FDM, which can abort the process.
_PROBE = """
import json, math, os, sys, jsbsim
class Say(jsbsim.FGLogger):
    def __init__(self):
        super().__init__()
        self.parts = []
    def set_level(self, level): self.parts = []
    def file_location(self, name, line): pass
    def format(self, style): pass
    def message(self, text): self.parts.append(text)
    def flush(self):
        text = " ".join("".join(self.parts).split())
        if text:
            print(text, file=sys.stderr, flush=True)
        self.parts = []
jsbsim.set_logger(Say())
jsbsim.FGJSBBase().debug_lvl = 0
fdm = jsbsim.FGFDMExec(sys.argv[1])
try:
    if not fdm.load_model(sys.argv[2]):
        os._exit(3)
    pm = fdm.get_property_manager()
    missing = [name for name in json.loads(sys.argv[3]) if not pm.hasNode(name)]
    fdm['ic/h-sl-ft'] = 20000.0
    fdm['ic/u-fps'] = 500.0
    fdm.run_ic()
    mass = {name: fdm[f'inertia/{name}'] for name in ('weight-lbs', 'ixx-slugs_ft2', 'iyy-slugs_ft2', 'izz-slugs_ft2',
                                                      'ixy-slugs_ft2', 'ixz-slugs_ft2', 'iyz-slugs_ft2')}
    points = []
    while pm.hasNode(f'inertia/pointmass-weight-lbs[{len(points)}]'):
        points.append(fdm[f'inertia/pointmass-weight-lbs[{len(points)}]'])
    print(json.dumps({'missing': missing, 'mass': mass, 'pointmasses': points}), flush=True)
    for _ in range(100):
        fdm.run()
    if not all(math.isfinite(fdm[name]) for name in ('velocities/u-fps', 'velocities/q-rad_sec', 'attitude/theta-rad')):
        os._exit(5)
except Exception as exc:
    print(str(exc).strip().splitlines()[-1], file=sys.stderr, flush=True)
    os._exit(4)
os._exit(0)
"""


@functools.lru_cache(maxsize=None)
def _validate(root: str, aircraft_file: str, mtime_ns: int) -> None:
    from harness.jsbsim.properties import COMMAND_PROPERTIES, Q0, READ_EVERY_STEP

    needed = list(dict.fromkeys((*READ_EVERY_STEP, *COMMAND_PROPERTIES, Q0)))
    done = subprocess.run([sys.executable, "-c", _PROBE, root, AIRCRAFT_NAME, json.dumps(needed)], capture_output=True,
                          text=True, timeout=120)
    lines = [line.strip() for line in done.stderr.strip().splitlines() if line.strip()]
    reason = lines[-1] if lines else f"exit status {done.returncode}"
    report = next((json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")), None)
    if report is not None:
        if report["missing"]:
            names = report["missing"]
            listed = names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"
            raise HarnessError(f"The aircraft of {aircraft_file} defines no {listed}, which the harness reads "
                               f"(the {'<aerodynamics>' if names[0].startswith('aero/') else 'flight control'} "
                               "functions python -m harness.jsbsim.model writes).")
        check_mass_properties(Path(aircraft_file), report["mass"], report["pointmasses"])
    if done.returncode == 0:
        return
    if done.returncode == 3:
        raise HarnessError(f"JSBSim could not load the aircraft file {aircraft_file}: {reason}")
    if done.returncode == 5:
        raise HarnessError(f"The aircraft of {aircraft_file} flies to non-finite states within a second of its start; "
                           "its mass properties or aerodynamics are not physical.")
    if done.returncode < 0:
        raise HarnessError(f"JSBSim crashed (signal {-done.returncode}) loading the aircraft file {aircraft_file}; "
                           "the file is malformed.")
    raise HarnessError(f"JSBSim refused the aircraft file {aircraft_file}: {reason}")


def _amount(value: float) -> str:
    return f"{value:,.0f}" if 1.0 <= abs(value) < 1e13 else f"{value:g}"


def plausible_mass() -> dict[str, tuple[float, float, str]]:
    """Per JSBSim property: the B747 data's lowest and highest value (all ten conditions) and its unit."""
    from harness.plant.aircraft_data import load_conditions

    c = load_conditions()
    return {name: (float(c[column].min()), float(c[column].max()), unit) for name, column, unit in (
        ("weight-lbs", "weight_lb", "lb"), ("ixx-slugs_ft2", "Ix_slugft2", "slug ft^2"),
        ("iyy-slugs_ft2", "Iy_slugft2", "slug ft^2"), ("izz-slugs_ft2", "Iz_slugft2", "slug ft^2"))}


def check_mass_properties(aircraft_file: Path, mass: dict[str, float], pointmasses: list[float]) -> None:
    """JSBSim's mass properties of the loaded aircraft (``inertia/*``): each point mass finite and at least 0 lb, the
    total weight and the moments of inertia within a factor of 2 of the B747 data's range, and an inertia tensor
    a body has (positive principal moments, each at most the sum of the other two)."""
    import numpy as np

    for i, weight in enumerate(pointmasses):
        if not (math.isfinite(weight) and weight >= 0.0):
            raise HarnessError(f"The aircraft of {aircraft_file} has a point mass of {_amount(weight)} lb "
                               f"(JSBSim's inertia/pointmass-weight-lbs[{i}]); accepted: a finite weight of 0 lb or more.")
    for name, (low, high, unit) in plausible_mass().items():
        value = mass[name]
        if not (math.isfinite(value) and low / MASS_FACTOR <= value <= high * MASS_FACTOR):
            raise HarnessError(
                f"The aircraft of {aircraft_file} has {'a total weight' if unit == 'lb' else 'a moment of inertia'} of "
                f"{_amount(value)} {unit} (JSBSim's inertia/{name}); accepted: {_amount(low / MASS_FACTOR)} to "
                f"{_amount(high * MASS_FACTOR)} {unit}, within a factor of {MASS_FACTOR:g} of the B747 data's "
                f"{_amount(low)}-{_amount(high)} {unit}.")
    products = [mass[name] for name in ("ixy-slugs_ft2", "ixz-slugs_ft2", "iyz-slugs_ft2")]
    ixx, iyy, izz = (mass[f"{axis}-slugs_ft2"] for axis in ("ixx", "iyy", "izz"))
    if all(math.isfinite(v) for v in products):
        ixy, ixz, iyz = products
        principal = np.linalg.eigvalsh(np.array([[ixx, -ixy, ixz], [-ixy, iyy, -iyz], [ixz, -iyz, izz]]))
        if principal[0] > 0.0 and principal[0] + principal[1] >= principal[2] * (1 - 1e-12):
            return
    raise HarnessError(f"The aircraft of {aircraft_file} has products of inertia ixy, ixz, iyz "
                       f"{', '.join(f'{v + 0.0:g}' for v in products)} slug ft^2 (JSBSim's inertia/*) that no body has with "
                       f"ixx {ixx:g}, iyy {iyy:g}, izz {izz:g}: its principal moments must be positive and each at most "
                       "the sum of the other two.")
