"""Control laws behind one interface (controllers.base.Controller)."""

from __future__ import annotations

from controllers.base import Controller, Parameter
from controllers.adaptive_ndi import AdaptiveNDI
from controllers.classical import CLASSICAL_CONTROLLERS
from controllers.do_smc import DO_SMC_CONTROLLERS
from controllers.ndi import NDI_CONTROLLERS
from controllers.open_loop import OpenLoop
from controllers.smc import SMC_CONTROLLERS
from harness.errors import HarnessError

BUILTIN_CONTROLLERS: dict[str, type[Controller]] = {
    cls.name: cls
    for cls in (OpenLoop, *CLASSICAL_CONTROLLERS, *NDI_CONTROLLERS, *SMC_CONTROLLERS, AdaptiveNDI,
                *DO_SMC_CONTROLLERS)
}


def make_controller(name: str, params: dict[str, object] | None = None) -> Controller:
    """A controller by name (built-in, module:Class, file.py:Class or an installed plug-in), its
    parameters validated against its declaration."""
    from controllers.loading import resolve_controller

    cls = resolve_controller(name)
    try:
        return cls(**(params or {}))
    except HarnessError:
        raise
    except Exception as exc:
        raise HarnessError(f"Controller '{name}' failed to start: {type(exc).__name__}: {exc}") from None


__all__ = ["BUILTIN_CONTROLLERS", "Controller", "Parameter", "make_controller"]
