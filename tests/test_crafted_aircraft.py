"""Crafted aircraft and scripts: each refused in one sentence naming the bad value (exit status 2, before any run,
no traceback), nothing of JSBSim's console on stdout; the mass check reads JSBSim's own mass properties."""

import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import pytest

from harness.errors import HarnessError
from harness.plant.aircraft_data import aircraft_root

pytestmark = pytest.mark.jsbsim
REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "scripts" / "b747_cruise_doublets.xml"
BALLAST = ('<pointmass name="ballast"><weight unit="LBS">{}</weight>'
           '<location unit="IN"><x>0</x><y>0</y><z>0</z></location></pointmass>\n  </mass_balance>')


@pytest.fixture
def root(tmp_path):
    copy = tmp_path / "root"
    shutil.copytree(aircraft_root() / "aircraft", copy / "aircraft")
    return copy


def _edit(root, pattern, replacement, name="b747.xml"):
    path = root / "aircraft" / "b747" / name
    text = path.read_text()
    assert re.search(pattern, text, flags=re.S), pattern
    path.write_text(re.sub(pattern, replacement, text, count=1, flags=re.S))


def _refused_by(args, cwd, match):
    """The command exits with status 2, says one sentence on stderr matching ``match``, nothing on stdout."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    done = subprocess.run([sys.executable, "-m", "harness", *map(str, args)], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 2, (done.stdout[-2000:], done.stderr[-2000:])
    assert done.stdout == ""
    assert done.stderr.startswith("b747-harness: error: ") and done.stderr.count("\n") == 1, done.stderr
    assert re.search(match, done.stderr), done.stderr


def _run_and_linear_refuse(root, tmp_path, match):
    _refused_by(["run", "--backend", "jsbsim", "--aircraft-root", root, "--json", "--out", tmp_path / "out"], tmp_path,
                match)
    _refused_by(["linear", "--backend", "jsbsim", "--point", "cruise", "--aircraft-root", root, "--json"], tmp_path, match)
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def _validate(root):
    from harness.jsbsim.backend import validate_aircraft_root

    return validate_aircraft_root(root)


def test_a_feather_weight_aircraft_is_refused_by_run_and_linear(root, tmp_path):
    """1e-30 lb flew as the 747 (the model divides its mass out, below): JSBSim's total weight is checked."""
    _edit(root, r'(<emptywt unit="LBS">)[^<]*', r"\g<1>1e-30")
    _run_and_linear_refuse(root, tmp_path, r"total weight of 1e-30 lb \(JSBSim's inertia/weight-lbs\); accepted: "
                                           r"282,016 to 1,273,272 lb, within a factor of 2 of the B747 data's")


def test_a_negative_point_mass_is_refused_by_run_and_linear(root, tmp_path):
    _edit(root, r"\s*</mass_balance>", "\n    " + BALLAST.format(-600000))
    _run_and_linear_refuse(root, tmp_path, r"point mass of -600,000 lb \(JSBSim's inertia/pointmass-weight-lbs\[0\]\); "
                                           r"accepted: a finite weight of 0 lb or more")


@pytest.mark.parametrize(("pattern", "replacement", "match"), [
    (r'(<emptywt unit="LBS">)[^<]*', r"\g<1>1e7", r"total weight of 10,000,000 lb"),
    (r"\s*</mass_balance>", "\n    " + BALLAST.format(2e6), r"total weight of 2,636,636 lb"),
    (r'<ixx unit="SLUG\*FT2">.*</izz>',
     '<ixx unit="SLUG*FT2">1000</ixx><iyy unit="SLUG*FT2">1000</iyy><izz unit="SLUG*FT2">1500</izz>',
     r"moment of inertia of 1,000 slug ft\^2 \(JSBSim's inertia/ixx-slugs_ft2\); accepted: 7,100,000 to 36,400,000"),
    (r'(<ixz unit="SLUG\*FT2">)[^<]*', r"\g<1>4e7", r"products of inertia ixy, ixz, iyz 0, 4e\+07, 0 slug ft\^2"),
])
def test_mass_properties_as_jsbsim_has_them_must_be_a_b747_s(root, pattern, replacement, match):
    _edit(root, pattern, replacement)
    with pytest.raises(HarnessError, match=match):
        _validate(root)


def test_a_heavier_747_and_an_empty_point_mass_are_accepted(root):
    _edit(root, r'(<emptywt unit="LBS">)[^<]*', r"\g<1>800000")
    _edit(root, r"\s*</mass_balance>", "\n    " + BALLAST.format(0))
    assert _validate(root) == root.resolve()


def test_the_derivative_model_divides_its_mass_out(root):
    """Why 1e-30 lb flew as the 747: the file writes forces as inertia/mass-slugs x specific force and moments as
    inertia x angular acceleration, and JSBSim divides by the same mass, so the mass never reaches the motion.
    The backend takes its mass from the file and overrides nothing."""
    from harness.flight_points import point_by_name
    from harness.jsbsim.backend import JSBSimBackend
    from harness.state import STATE_INDEX, Surfaces

    _edit(root, r'(<emptywt unit="LBS">)[^<]*', r"\g<1>1000000")
    histories = []
    for backend, weight_lb in ((JSBSimBackend(), 636636.0), (JSBSimBackend(aircraft_root_dir=root), 1e6)):
        backend.reset([point_by_name("cruise")])
        assert backend._fdms[0]["inertia/weight-lbs"] == weight_lb
        q = [backend.step(Surfaces(np.array([0.02 if k < 100 else 0.0]), np.zeros(1), np.zeros(1)))
             .values[STATE_INDEX["q_rad_s"], 0] for k in range(300)]
        histories.append(np.array(q))
    assert np.max(np.abs(histories[0])) > 1e-3
    assert np.max(np.abs(histories[1] - histories[0])) < 1e-10 * np.max(np.abs(histories[0]))  # measured 6e-14


def test_an_emptied_aerodynamics_is_refused_naming_what_is_missing(root, tmp_path):
    _edit(root, r"<aerodynamics>.*</aerodynamics>", "<aerodynamics>\n  </aerodynamics>")
    _run_and_linear_refuse(root, tmp_path, r"has an empty <aerodynamics>: no <axis> gives a force or a moment")


def test_functions_the_backend_reads_must_exist(root):
    """Was an AttributeError traceback in reset: JSBSim's get_node gives None for a property nobody defined."""
    _edit(root, r'name="aero/force/z-lbs"', 'name="aero/force/zz-lbs"')
    with pytest.raises(HarnessError, match=r"defines no aero/force/z-lbs, which the harness reads"):
        _validate(root)


@pytest.mark.parametrize(("name", "pattern", "replacement", "match"), [
    ("init_cruise.xml", r'(<altitudeMSL unit="FT">)[^<]*', r"\g<1>nan", r"init_cruise.xml gives <altitudeMSL> nan; give a "
                                                                       r"finite number"),
    ("Systems/b747-fcs.xml", r'<property value="0">', '<property value="inf">',
     r'b747-fcs.xml gives value="inf" in a <property>; give a finite number'),
    ("b747.xml", r'<system file="b747-fcs"/>', '<system file="../../../../../../etc/passwd"/>',
     r"names the file '\.\./\.\./\.\./\.\./\.\./\.\./etc/passwd' \(<system file=\.\.\.>\), which leads outside the "
     r"aircraft root"),
    ("b747.xml", r'<system file="b747-fcs"/>', '<system file="/etc/passwd"/>', r"names the file '/etc/passwd'"),
])
def test_bad_numbers_and_references_in_the_root_s_files_are_refused(root, tmp_path, name, pattern, replacement, match):
    _edit(root, pattern, replacement, name)
    _refused_by(["run", "--backend", "jsbsim", "--aircraft-root", root, "--json", "--out", tmp_path / "out"], tmp_path,
                match)


def _script(tmp_path, old, new):
    text = SCRIPT.read_text()
    assert old in text
    path = tmp_path / "crafted.xml"
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize(("old", "new", "match"), [
    ('initialize="init_cruise"', 'initialize="../../../../etc/passwd"',
     r"initialises from '\.\./\.\./\.\./\.\./etc/passwd', which leads outside the aircraft root"),
    ('initialize="init_cruise"', 'initialize="/etc/passwd"', r"initialises from '/etc/passwd', which leads outside"),
    ('initialize="init_cruise"', 'initialize="init_nowhere"', r"initialises from 'init_nowhere', but there is no "),
    ('aircraft="b747"', 'aircraft="nosuch"', r"flies the aircraft 'nosuch'; accepted: 'b747'"),
    ('  <use aircraft="b747" initialize="init_cruise"/>\n', "", r'has no <use aircraft="b747" initialize="..."/>'),
    ('value="0.017453292519943295"', 'value="nan"', r'gives value="nan" in a <set>; give a finite number'),
    ('<set name="fcs/elevator-cmd-rad" value="0.017453292519943295"/>',
     '<set name="inertia/pointmass-weight-lbs" value="-600000"/>',
     r"sets inertia/pointmass-weight-lbs to -600000 lb; accepted: 0 lb or more"),
])
def test_bad_scripts_are_refused_before_jsbsim_reads_them(tmp_path, old, new, match):
    _refused_by(["script", _script(tmp_path, old, new), "--json", "--out", tmp_path / "out"], tmp_path, match)


def test_a_nan_in_the_initialisation_file_of_a_script_is_refused(root, tmp_path):
    _edit(root, r'(<altitudeMSL unit="FT">)[^<]*', r"\g<1>nan", "init_cruise.xml")
    _refused_by(["script", SCRIPT, "--aircraft-root", root, "--json", "--out", tmp_path / "out"], tmp_path,
                r"init_cruise.xml gives <altitudeMSL> nan")


def test_jsbsim_s_messages_never_reach_stdout_and_are_kept_for_the_harness_s_sentence(tmp_path):
    """JSBSim 1.3.3's default logger prints through Python's sys.stdout, which shield_stdout keeps for the harness:
    the backend routes the logger to itself (harness.jsbsim.backend.said)."""
    code = ("import sys\nfrom harness.jsbsim.backend import _quiet_jsbsim, said\njsbsim = _quiet_jsbsim()\n"
            f"fdm = jsbsim.FGFDMExec({str(aircraft_root())!r})\nprint('loaded' if fdm.load_model('nosuch') else 'refused')\n"
            "print(said(), file=sys.stderr)\n")
    done = subprocess.run([sys.executable, "-c", code], env={**os.environ, "PYTHONPATH": str(REPO)}, cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert done.stdout == "refused\n", done.stdout
    assert "nosuch.xml" in done.stderr and done.stderr.count("\n") == 1, done.stderr


def test_words_in_descriptions_are_not_numbers():
    from harness.jsbsim.xml_safety import refuse_non_finite

    tree = ElementTree.fromstring("<a><description>inf nan</description><fileheader><note>infinity</note></fileheader>"
                                  "<tableData>1 2\n3 4</tableData><property>fcs/nan</property><b name='x'>nan rad</b></a>")
    refuse_non_finite(Path("f.xml"), tree)
    with pytest.raises(HarnessError, match=r"gives <tableData> -inf"):
        refuse_non_finite(Path("f.xml"), ElementTree.fromstring("<a><tableData>1 -inf</tableData></a>"))


def test_the_packaged_aircraft_passes_with_its_mass_as_jsbsim_reads_it():
    from harness.jsbsim.xml_safety import plausible_mass

    assert plausible_mass()["weight-lbs"] == (564032.0, 636636.0, "lb")
    assert _validate(aircraft_root()) == aircraft_root().resolve()


@pytest.mark.parametrize("name", ["init_climb.xml", "Systems/b747-fcs.xml"])
def test_a_file_of_the_root_that_links_outside_it_is_refused(root, tmp_path, name):
    """Links are followed by JSBSim: one leading outside the root is a way round the file= check."""
    outside = tmp_path / "elsewhere.xml"
    target = root / "aircraft" / "b747" / name
    outside.write_text(target.read_text())
    target.unlink()
    target.symlink_to(outside)
    with pytest.raises(HarnessError, match=r"is a link to .*elsewhere.xml, outside the aircraft root"):
        _validate(root)
