"""--aircraft-root is data, checked as data: regular files of a bounded size only, physical mass properties,
finite flight; JSBSim's own console output never in the command's output."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from harness.errors import HarnessError
from harness.plant.aircraft_data import aircraft_root

pytestmark = pytest.mark.jsbsim
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def root(tmp_path):
    copy = tmp_path / "root"
    shutil.copytree(aircraft_root() / "aircraft", copy / "aircraft")
    return copy


def _edit(root, pattern, replacement):
    path = root / "aircraft" / "b747" / "b747.xml"
    text = path.read_text()
    assert re.search(pattern, text)
    path.write_text(re.sub(pattern, replacement, text, count=1))


def _refused(root, match):
    from harness.jsbsim.backend import validate_aircraft_root

    with pytest.raises(HarnessError, match=match):
        validate_aircraft_root(root)


@pytest.mark.parametrize(("pattern", "replacement", "match"), [
    (r'(<emptywt unit="LBS">)[^<]*', r"\g<1>0", r"mass_balance/emptywt = 0; give a finite number above 0"),
    (r'(<ixx unit="SLUG\*FT2">)[^<]*', r"\g<1>nan", r"mass_balance/ixx = nan"),
    (r'(<izz unit="SLUG\*FT2">)[^<]*', r"\g<1>1e12", r"that no body has"),
])
def test_mass_properties_no_aircraft_has_are_refused(root, pattern, replacement, match):
    _edit(root, pattern, replacement)
    _refused(root, match)


def test_a_pipe_or_a_link_to_a_device_is_not_read(root):
    systems = root / "aircraft" / "b747" / "Systems"
    os.mkfifo(systems / "pipe.xml")
    _refused(root, "pipe.xml is not a regular file")
    (systems / "pipe.xml").unlink()
    (systems / "zero.xml").symlink_to("/dev/zero")
    _refused(root, "zero.xml is a link to /dev/zero, outside the aircraft root")


def test_what_library_code_writes_to_the_descriptor_never_reaches_the_command_s_output(tmp_path):
    """JSBSim's C++ writes some console messages to file descriptor 1 itself (its logger's go through Python and
    are taken by the backend); once the harness loads JSBSim
    (harness.console.shield_stdout) those writes go nowhere while the harness's own output still arrives."""
    code = ("import os\nfrom harness.console import shield_stdout\nprint('before', flush=True)\nshield_stdout()\n"
            "os.write(1, b'Attempt to divide by zero\\n')\nprint('own output')\n")
    done = subprocess.run([sys.executable, "-c", code], env={**os.environ, "PYTHONPATH": str(REPO)},
                          capture_output=True, text=True, timeout=60)
    assert done.stdout == "before\nown output\n", done.stdout


def test_linear_on_jsbsim_prints_its_json_alone(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    done = subprocess.run([sys.executable, "-m", "harness", "linear", "--backend", "jsbsim", "--point", "cruise",
                           "--json"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    import json

    assert set(json.loads(done.stdout)) >= {"longitudinal", "lateral", "models"}
