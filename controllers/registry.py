"""Name -> factory of every exportable step function (`cosim export NAME`).

Factories are imported lazily: `cosim export smc` does not build the others.
Each factory takes keyword overrides of its defaults and returns a StepFunction; the schema of
those keywords (scenario key `build:`) is its module's BUILD_OPTIONS (`build_options(name)`).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

from controllers.spec import StepFunction
from cosim.errors import CosimError


class UnknownControllerError(CosimError, LookupError):
    """No controller of that name is registered; the message lists the known names."""

    def __str__(self) -> str:
        return str(self.args[0])


_FACTORIES: dict[str, tuple[str, str]] = {
    "smc": ("controllers.smc", "make_serial_smc"),
    "akf": ("controllers.akf", "make_akf"),
    "pid": ("controllers.pid", "make_pid"),
    "task_smc": ("controllers.task_smc", "make_task_smc"),
    "rss_transformer": ("controllers.transformer", "make_transformer"),
    "rbf_smc": ("controllers.rbf_tuner", "make_rbf_smc"),
    "bp_smc": ("controllers.bp_tuner", "make_bp_smc"),
    "sn_smc": ("controllers.sn_tuner", "make_sn_smc"),
    "drnn_asmc": ("controllers.asmc", "make_drnn_asmc"),
    "rnn_asmc": ("controllers.asmc", "make_rnn_asmc"),
    "rbf_asmc": ("controllers.asmc", "make_rbf_asmc"),
    "task_drnn_asmc": ("controllers.task_asmc", "make_task_drnn_asmc"),
    "task_rnn_asmc": ("controllers.task_asmc", "make_task_rnn_asmc"),
    "task_rbf_asmc": ("controllers.task_asmc", "make_task_rbf_asmc"),
}


def names() -> list[str]:
    """All registered names (whether or not their module imports here)."""
    return sorted(_FACTORIES)


def factory(name: str) -> Callable[..., StepFunction]:
    """The factory of `name`; UnknownControllerError lists the known names."""
    if name not in _FACTORIES:
        raise UnknownControllerError(f"unknown controller {name!r}; known: {', '.join(names())}")
    module, attr = _FACTORIES[name]
    return getattr(importlib.import_module(module), attr)


def build_options(name: str) -> type:
    """The schema of `name`'s build options (controllers.build_options): its module's
    BUILD_OPTIONS, a dataclass in the format of a unit kind's options."""
    factory(name)  # UnknownControllerError with the known names
    return importlib.import_module(_FACTORIES[name][0]).BUILD_OPTIONS


def available() -> dict[str, Callable[..., StepFunction]]:
    """Every factory (tests cover each one); an import error of one is a bug and propagates."""
    return {name: factory(name) for name in names()}
