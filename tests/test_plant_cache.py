"""The compiled kernels' cache costs a recompile, never the run (harness.plant.compile_cache): with no folder it can
be written to, with a folder that stops being writable, and with truncated index (.nbi) or data (.nbc) files, a
child process flies, says so on one line of its messages, and gives the numbers of a process with a sound cache."""

import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import harness

PACKAGE = Path(harness.__file__).resolve().parent

# the airframe's rates at a perturbed cruise state: two small kernels (airframe_rates and its batch loop), a few
# seconds to compile
_RATES = """
import json, numpy as np
from harness.flight_points import point_by_name, reference_conditions
from harness.plant.aircraft_data import default_schedule
from harness.plant.equations import ReferenceArrays, state_rates
point = point_by_name("cruise")
refs = reference_conditions([point])
x = np.zeros((10, 1)); x[0], x[2], x[3], x[7], x[9] = 3.0, -2.0, 0.01, refs[0].theta_rad + 0.02, point.altitude_ft
rates, w_dot, nz = state_rates(x, default_schedule().lookup([point.mach], [point.altitude_ft]), (0.01, 0.02, -0.01),
                               ReferenceArrays.from_references(refs), 32.0, "full")
print(json.dumps([*rates[:, 0].tolist(), float(w_dot[0]), float(nz[0])]))
"""
# a native flight of 50 steps at approach, every surface moving: the whole plant compiled
_FLIGHT = """
import json, numpy as np
from harness.flight_points import point_by_name
from harness.plant.native import NativeBackend
from harness.state import Surfaces
backend = NativeBackend()
backend.reset([point_by_name("approach")])
for k in range(50):
    state = backend.step(Surfaces(np.array([0.02]), np.array([-0.3]), np.array([0.1 if k < 25 else -0.1])))
print(json.dumps(state.values[:, 0].tolist()))
"""


def _child(code: str, environment: dict, cwd: Path) -> subprocess.CompletedProcess:
    """``code`` run by a child process in ``cwd`` (not the checkout: ``python -c`` imports from its folder first)."""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600,
                          env={**os.environ, **environment}, cwd=cwd)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr, done.stderr
    return done


def _notes(done: subprocess.CompletedProcess) -> list[str]:
    """The child's notes: every line of its stderr, each a note."""
    lines = done.stderr.splitlines()
    assert all(line.startswith("note:") for line in lines), done.stderr
    return lines


def _unwritable(path: Path) -> Path:
    """A folder path no one can create or write, root included: below a regular file (NotADirectoryError, as
    EACCES is for an unprivileged user)."""
    path.write_text("a file, not a folder\n")
    return path / "cache"


def _read_only_package(tmp_path: Path) -> Path:
    """A copy of the harness package whose harness/plant/__pycache__ cannot be written (a regular file where the
    folder would be; the tree also read-only for a user who is not root), beside the aircraft data: the folder
    to put on PYTHONPATH."""
    root = tmp_path / "install"
    shutil.copytree(PACKAGE, root / "harness", ignore=shutil.ignore_patterns("__pycache__"))
    aircraft = PACKAGE / "aircraft" if (PACKAGE / "aircraft").is_dir() else PACKAGE.parent / "aircraft"
    shutil.copytree(aircraft, root / "aircraft")
    (root / "harness" / "plant" / "__pycache__").write_text("not a folder\n")
    for folder, _, _ in os.walk(root):
        os.chmod(folder, stat.S_IRUSR | stat.S_IXUSR | stat.S_IRGRP | stat.S_IXGRP | stat.S_IROTH | stat.S_IXOTH)
    return root


def _no_cache_anywhere(tmp_path: Path) -> dict:
    """NUMBA_CACHE_DIR, HOME and XDG_CACHE_HOME where nothing can be written, the package read-only first on the
    path: numba finds no cache locator."""
    unwritable = str(_unwritable(tmp_path / "blocked"))
    return {"NUMBA_CACHE_DIR": unwritable, "HOME": unwritable, "XDG_CACHE_HOME": unwritable,
            "PYTHONPATH": str(_read_only_package(tmp_path)), "PYTHONDONTWRITEBYTECODE": "1"}


def _restore_permissions(root: Path) -> None:
    for folder, _, _ in os.walk(root):
        os.chmod(folder, stat.S_IRWXU)


@pytest.fixture
def blocked(tmp_path):
    yield _no_cache_anywhere(tmp_path)
    _restore_permissions(tmp_path / "install")


@pytest.fixture(scope="module")
def reference_rates(tmp_path_factory):
    """The rates from a cache of their own (NUMBA_CACHE_DIR), written by this first run: the cache the
    corruption tests start from."""
    cache = tmp_path_factory.mktemp("sound_cache")
    done = _child(_RATES, {"NUMBA_CACHE_DIR": str(cache)}, cache)
    assert _notes(done) == []
    assert list(cache.rglob("*.nbi")) and list(cache.rglob("*.nbc"))
    return cache, json.loads(done.stdout)


def test_with_no_folder_to_cache_in_the_kernels_compile_in_memory_and_say_so_once(blocked, reference_rates, tmp_path):
    done = _child(_RATES, blocked, tmp_path)
    notes = _notes(done)
    assert len(notes) == 1, done.stderr
    assert "no folder to cache the compiled plant in" in notes[0] and "compiled in memory" in notes[0]
    assert json.loads(done.stdout) == reference_rates[1]


def test_the_read_only_copy_is_what_the_child_imports(blocked, tmp_path):
    done = _child("import harness.plant.kernels as k; print(k.__file__)", blocked, tmp_path)
    assert done.stdout.strip() == str(Path(blocked["PYTHONPATH"]) / "harness" / "plant" / "kernels.py")


def test_a_cache_folder_that_cannot_be_written_any_more_costs_the_cache_not_the_run(tmp_path, reference_rates):
    """The folder is there as the kernels are imported (numba's locator takes it), and by the time they are compiled
    a dangling link: reading finds no cache, writing fails (for root too)."""
    cache = tmp_path / "cache"
    code = ("import os, shutil\nimport harness.plant.kernels as k\npath = k.airframe_rates_batch._cache.cache_path\n"
            f"shutil.rmtree(path)\nos.symlink({str(tmp_path / 'nowhere' / 'cache')!r}, path)\n{_RATES}")
    done = _child(code, {"NUMBA_CACHE_DIR": str(cache)}, tmp_path)
    notes = _notes(done)
    assert len(notes) == 1 and "could not be written" in notes[0] and "compiled in memory" in notes[0], done.stderr
    assert json.loads(done.stdout) == reference_rates[1]


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[:len(data) // 2])


def _flip_bits(path: Path) -> None:
    """64 bytes inverted a third of the way in: the pickle still loads, LLVM's bitcode reader refuses it."""
    data = bytearray(path.read_bytes())
    start = len(data) // 3
    data[start:start + 64] = bytes(b ^ 0xFF for b in data[start:start + 64])
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("suffix, damage", [(".nbi", _truncate), (".nbc", _truncate), (".nbc", _flip_bits)],
                         ids=["index-truncated", "data-truncated", "data-bits-flipped"])
def test_a_damaged_cache_file_is_compiled_again_and_rewritten(tmp_path, reference_rates, suffix, damage):
    sound, expected = reference_rates
    cache = tmp_path / "cache"
    shutil.copytree(sound, cache)
    for path in sorted(cache.rglob(f"*{suffix}")):
        damage(path)
    again = _child(_RATES, {"NUMBA_CACHE_DIR": str(cache)}, tmp_path)
    notes = _notes(again)
    assert len(notes) == 1 and "could not be read" in notes[0] and "rewriting it" in notes[0], again.stderr
    assert json.loads(again.stdout) == expected
    # rewritten: the next process reads it without a word
    after = _child(_RATES, {"NUMBA_CACHE_DIR": str(cache)}, tmp_path)
    assert _notes(after) == []
    assert json.loads(after.stdout) == expected


@pytest.mark.slow
def test_a_native_flight_with_no_folder_to_cache_in_flies_as_a_cached_one(blocked, tmp_path):
    """The whole plant compiled in memory (tens of seconds): the flight's State that of a process with a cache."""
    cached = _child(_FLIGHT, {"NUMBA_CACHE_DIR": str(tmp_path / "cache")}, tmp_path)
    done = _child(_FLIGHT, blocked, tmp_path)
    notes = _notes(done)
    assert len(notes) == 1 and "compiled in memory" in notes[0], done.stderr
    assert np.array_equal(np.array(json.loads(done.stdout)), np.array(json.loads(cached.stdout)))


@pytest.mark.slow
def test_a_native_flight_on_a_corrupted_cache_flies_and_rewrites_it(tmp_path):
    cache = tmp_path / "cache"
    first = _child(_FLIGHT, {"NUMBA_CACHE_DIR": str(cache)}, tmp_path)
    for path in [*cache.rglob("*.nbi"), *cache.rglob("*.nbc")]:
        _truncate(path)
    again = _child(_FLIGHT, {"NUMBA_CACHE_DIR": str(cache)}, tmp_path)
    assert len(_notes(again)) == 1 and "could not be read" in _notes(again)[0], again.stderr
    after = _child(_FLIGHT, {"NUMBA_CACHE_DIR": str(cache)}, tmp_path)
    assert _notes(after) == []
    assert json.loads(first.stdout) == json.loads(again.stdout) == json.loads(after.stdout)
