"""Finding a controller by name: built-in, ``package.module:ClassName``, ``path/to/file.py:ClassName``, or
an installed plug-in of the entry-point group ``b747_harness.controllers``.

A plug-in must be a subclass of ``controllers.base.Controller`` (or provide the same interface: a
``name``, a ``parameters`` mapping of ``Parameter``s, ``reset`` and ``update``). Anything that fails to
import or lacks the interface is refused with one sentence naming the plug-in.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from importlib import metadata
from pathlib import Path

from controllers.base import Controller
from harness.errors import HarnessError

ENTRY_POINT_GROUP = "b747_harness.controllers"


def _entry_points() -> dict:
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def _check_interface(reference: str, cls) -> type[Controller]:
    if not isinstance(cls, type):
        raise HarnessError(f"Plug-in '{reference}' is not a class.")
    missing = [attr for attr in ("update", "reset", "parameters") if not hasattr(cls, attr)]
    if missing:
        raise HarnessError(f"Plug-in '{reference}' lacks the controller interface: no {missing[0]} "
                           "(subclass controllers.base.Controller).")
    return cls


def _load_file(path_text: str, class_name: str, reference: str):
    path = Path(path_text)
    if not path.is_file():
        raise HarnessError(f"Plug-in '{reference}': no file {path}.")
    module_name = f"b747_plugin_{abs(hash(str(path.resolve())))}"
    spec = importlib.util.spec_from_file_location(module_name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:
        raise HarnessError(f"Plug-in '{reference}' failed to import: {type(exc).__name__}: {exc}") from None
    return module


def resolve_controller(reference: str) -> type[Controller]:
    """The controller class a name refers to (see the module docstring for the forms)."""
    from controllers import BUILTIN_CONTROLLERS

    if reference in BUILTIN_CONTROLLERS:
        return BUILTIN_CONTROLLERS[reference]
    entry_points = _entry_points()
    if reference in entry_points:
        try:
            return _check_interface(reference, entry_points[reference].load())
        except HarnessError:
            raise
        except Exception as exc:
            raise HarnessError(f"Plug-in '{reference}' failed to import: {type(exc).__name__}: {exc}") from None
    if ":" not in reference:
        known = ", ".join([*BUILTIN_CONTROLLERS, *entry_points])
        raise HarnessError(f"Unknown controller '{reference}'; known controllers: {known} "
                           "(or give package.module:ClassName or path/to/file.py:ClassName).")
    target, _, class_name = reference.rpartition(":")
    if target.endswith(".py"):
        module = _load_file(target, class_name, reference)
    else:
        try:
            module = importlib.import_module(target)
        except Exception as exc:
            raise HarnessError(f"Plug-in '{reference}' failed to import: {type(exc).__name__}: {exc}") from None
    if not hasattr(module, class_name):
        raise HarnessError(f"Plug-in '{reference}': {target} has no {class_name}.")
    return _check_interface(reference, getattr(module, class_name))


def outside_controllers() -> dict[str, type[Controller]]:
    """Installed plug-ins (entry points), loaded; one that fails to load is left out of the listing."""
    found = {}
    for name in _entry_points():
        try:
            found[name] = resolve_controller(name)
        except HarnessError:
            continue
    return found
