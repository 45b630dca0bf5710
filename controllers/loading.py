"""Finding a controller by name: built-in, ``package.module:ClassName``, ``path/to/file.py:ClassName``, or
an installed plug-in of the entry-point group ``b747_harness.controllers``.

A plug-in must be a subclass of ``controllers.base.Controller`` (or provide the same interface: a
``name``, a ``parameters`` mapping of ``Parameter``s, ``reset`` and ``update``). Anything that fails to
import or lacks the interface is refused with one sentence naming the plug-in. What is loaded is a subclass of the
plug-in's class (same name) whose ``update`` refuses a command that is not real (``NonRealCommand``: its cases stop
as controller-error, naming the plug-in and the value, as a non-finite one stops as nonfinite-command) and tells a
watching parent that it returned (harness.containment.tick).
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
from importlib import metadata
from pathlib import Path

import numpy as np

from controllers.base import Controller
from harness.errors import HarnessError

ENTRY_POINT_GROUP = "b747_harness.controllers"
# the folder a relative path/to/file.py:ClassName is found from, whatever outside code does to the working directory
# once it runs (set by the command line, ``find_files_from``); empty: the working directory of the moment
_ORIGIN: list[str] = []


def find_files_from(folder) -> None:
    """Find relative plug-in files from ``folder`` from now on (None: from the working directory of the moment)."""
    _ORIGIN[:] = [] if folder is None else [os.path.abspath(folder)]


class NonRealCommand(TypeError):
    """A plug-in's update returned a complex surface command."""


def _complex(value) -> bool:
    dtype = getattr(value, "dtype", None)
    return dtype.kind == "c" if dtype is not None else not isinstance(value, (float, int)) and np.iscomplexobj(value)


def _checked(reference: str, cls):
    """``cls`` with an ``update`` that refuses a complex command and ticks (the module doc)."""
    from harness.containment import tick

    def update(self, t_s, state, command):
        surfaces = super(checked, self).update(t_s, state, command)
        tick()
        try:
            values = tuple(surfaces)
        except TypeError:  # not three arrays: the runner says so
            return surfaces
        if any(map(_complex, values)):
            field, value = next((f, v) for f, v in zip(("elevator", "aileron", "rudder"), values) if _complex(v))
            value = np.asarray(value).reshape(-1)
            value = value[np.flatnonzero(value.imag)[:1]] if value.imag.any() else value[:1]
            raise NonRealCommand(f"plug-in '{reference}' returned a complex {field} command ({complex(value[0])} at "
                                 f"t = {t_s:g} s); surface commands are real numbers (rad)")
        return surfaces

    checked = type(cls)(cls.__name__, (cls,), {"update": update, "__module__": cls.__module__,
                                              "__qualname__": cls.__qualname__, "__doc__": cls.__doc__})
    return checked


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
    path = Path(_ORIGIN[0] if _ORIGIN else ".") / path_text if not os.path.isabs(path_text) else Path(path_text)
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
    return _checked(reference, _resolve_outside(reference))


def _resolve_outside(reference: str):
    from controllers import BUILTIN_CONTROLLERS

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


def installed_plug_ins() -> dict[str, str]:
    """The installed plug-ins (entry points) by name, each with what it points at (``module:attribute``), read
    from the installed packages' metadata: nothing of theirs is imported."""
    return {name: entry_point.value for name, entry_point in _entry_points().items()}


def _declaration(reference: str, param_sets) -> dict:
    """The controller loaded and constructed with each of ``param_sets`` (in a child for outside code); what the
    parent needs of it, in plain values."""
    cls = resolve_controller(reference)
    for params in param_sets:
        try:
            cls(**params)
        except HarnessError:
            raise
        except Exception as exc:
            raise HarnessError(f"Controller '{reference}' failed to start: {type(exc).__name__}: {exc}") from None
    parameters = getattr(cls, "parameters", {}) or {}
    return {"name": str(getattr(cls, "name", reference)), "description": str(getattr(cls, "description", "")),
            "equations": str(getattr(cls, "equations", "")), "scenario": str(getattr(cls, "scenario", "q-step")),
            "loop_transfer": callable(getattr(cls, "loop_transfer", None)),
            "parameters": {str(k): {"default": p.default, "description": str(getattr(p, "description", "")),
                                    "per_case": bool(getattr(p, "per_case", False))} for k, p in parameters.items()}}


def declare(reference: str, param_sets=({},), log_path: str = os.devnull, time_limit_s: float | None = None,
            limit_name: str = "--time-limit-s") -> dict:
    """What a controller declares (name, description, equations, scenario, whether it has a loop_transfer, its
    parameters with defaults), checked by constructing it with each of ``param_sets``. A built-in is read here;
    outside code is loaded in a child process (harness.containment) with its output to ``log_path``, so nothing
    it does at import or construction reaches the harness: a refusal or its process's end is one sentence. The
    child is killed past ``time_limit_s`` (default harness.containment.IDLE_LIMIT_S), said naming ``limit_name``."""
    from controllers import BUILTIN_CONTROLLERS
    from harness.containment import IDLE_LIMIT_S, check_limit, run_contained

    check_limit(time_limit_s)
    if reference in BUILTIN_CONTROLLERS:
        return _declaration(reference, param_sets)
    limit = IDLE_LIMIT_S if time_limit_s is None else time_limit_s
    outcome = run_contained(_declaration, (reference, tuple(param_sets)), log_path=str(log_path), time_limit_s=limit)
    if outcome.failure is None:
        return outcome.value
    if outcome.timed_out:
        raise HarnessError(f"Plug-in '{reference}' did not load within {limit_name} = {limit:g} s; give it more time.")
    if outcome.failure.startswith("HarnessError: "):
        raise HarnessError(outcome.failure.removeprefix("HarnessError: "))
    raise HarnessError(f"Plug-in '{reference}' failed to load: {outcome.failure}.")
