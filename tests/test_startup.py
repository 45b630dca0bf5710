"""Fast start: the commands that simulate nothing import none of the heavy libraries."""

import subprocess
import sys

import pytest

HEAVY = ("pandas", "matplotlib", "dask", "control", "jsbsim", "scipy", "numba")  # numba: nothing is compiled


@pytest.mark.parametrize("arguments", [["points"], ["points", "--json"], ["controllers"], ["--help"], ["--version"],
                                       ["run", "--help"]])
def test_commands_that_simulate_nothing_import_no_heavy_library(arguments):
    probe = ("import runpy, sys; sys.argv = ['b747-harness', *sys.argv[1:]]\n"
             "try:\n    runpy.run_module('harness', run_name='__main__')\nexcept SystemExit:\n    pass\n"
             f"print('IMPORTED', *sorted(m for m in {HEAVY!r} if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", probe, *arguments], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    imported = done.stdout.strip().splitlines()[-1].split()[1:]
    assert imported == [], f"b747-harness {' '.join(arguments)} imported {imported}"
