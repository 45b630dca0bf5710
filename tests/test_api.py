"""The public surface: what `import harness` gives, the one backend factory, the README's example."""

import re
from pathlib import Path

import pytest

import harness
from harness.errors import HarnessError

README = Path(__file__).resolve().parents[1] / "README.md"


def test_the_public_names_resolve():
    for name in harness.__all__:
        assert getattr(harness, name) is not None, name
    with pytest.raises(AttributeError):
        harness.not_a_name  # noqa: B018


@pytest.mark.parametrize(("call", "message"), [
    (lambda: harness.make_backend("x-plane"), "Unknown backend 'x-plane'; known backends: native, jsbsim"),
    (lambda: harness.make_backend("native", turbulence="severe"), "Turbulence 'severe' is not available"),
    (lambda: harness.make_backend("native", aircraft_root_dir="/tmp"), "--aircraft-root applies to the jsbsim backend"),
    (lambda: harness.make_backend("jsbsim", equations="thesis"), "--equations thesis applies to the native backend"),
    (lambda: harness.make_backend("native", flaps=20), "Unknown backend option 'flaps'"),
])
def test_the_backend_factory_refuses_what_does_not_apply(call, message):
    with pytest.raises(HarnessError, match=re.escape(message)):
        call()


def test_backends_declare_their_batch_limits():
    assert harness.NativeBackend.max_batch is None and harness.JSBSimBackend.max_batch == 50
    backend = harness.make_backend("native", equations="thesis", dt_s=0.005)
    assert backend.options()["equations"] == "thesis" and backend.dt_s == 0.005


def test_the_readme_python_example_runs():
    text = README.read_text()
    block = re.search(r"## Python API\n\n```python\n(.*?)```", text, re.S).group(1)
    assert block.count("import ") == 2  # two imports
    namespace: dict = {}
    exec(compile(block, "README.md", "exec"), namespace)
    assert namespace["results"][0].status == "ok"


def _imports(path: Path) -> set[str]:
    import ast

    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def test_the_core_the_backends_and_the_plant_import_no_controllers():
    """Controllers depend on the harness, never the other way round (only cli, assess, sweep and the
    cross-check name controllers)."""
    root = Path(harness.__file__).parent
    modules = [root / "runner.py", root / "backend.py", root / "state.py", root / "jsbsim" / "backend.py",
               root / "jsbsim" / "replay.py", *sorted((root / "plant").glob("*.py"))]
    for module in modules:
        assert not any(name == "controllers" or name.startswith("controllers.") for name in _imports(module)), module


def test_no_module_is_over_400_lines():
    root = Path(harness.__file__).parents[1]
    for module in [*root.glob("harness/**/*.py"), *root.glob("controllers/*.py")]:
        assert len(module.read_text().splitlines()) <= 400, module


def test_one_point_label_read_back_by_the_one_parser():
    from harness.flight_points import FlightPoint, parse_point
    from harness.sweep.spec import _points

    grid = _points({"mach": [0.6], "altitude_ft": [30000]})
    assert grid == ((FlightPoint(0.6, 30000.0).label, 0.6, 30000.0),) and grid[0][0] == "M0.6_30000ft"
    for text in ("M0.6_30000ft", "0.6/30000"):
        assert parse_point(text) == FlightPoint(0.6, 30000.0)
    assert parse_point("cruise").label == "cruise"
    with pytest.raises(HarnessError, match="Mach 0.95 is outside the data envelope"):
        parse_point("M0.95_30000ft")
