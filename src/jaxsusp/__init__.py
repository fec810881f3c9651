"""jaxsusp: differentiable suspension kinematics & compliance (K&C) analysis in JAX.

Pipeline: config -> :class:`Model` (:func:`load`) -> equilibrium (:func:`solve`, implicit
adjoint) -> compliance matrix (:func:`compliance_matrix`) -> characteristic values
(:func:`characteristics`); load cases by continuation (:func:`run`, :func:`continuation`).

jaxsusp computes in float64: enable it at the start of the program, before any array is made,
with ``jax.config.update("jax_enable_x64", True)`` (or ``JAX_ENABLE_X64=1``). Importing the
package changes no JAX setting; loading a model or solving with float64 off raises an error
saying so. The command-line tools switch it on themselves.

The names below are imported when first used, so that ``import jaxsusp`` is quick and loading
a model does not import the solver.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING

__version__ = "0.1.0"

# Public name -> the module that defines it.
_API = {
    "batched": "._batch",
    "SIDE_KEYS": "._outputs",
    "characteristics": "._characteristics",
    "ChronoWarning": "._chrono",
    "compliance_matrix": "._compliance",
    "compiler_options": "._xla",
    "mirrored": "._compliance",
    "ConfigError": "._config",
    "InputError": "._config",
    "Float64Error": "._precision",
    "OUTPUTS": "._outputs",
    "PlausibilityWarning": "._plausibility",
    "Drivers": "._inputs",
    "EquilibriumError": "._equilibrium",
    "Loads": "._inputs",
    "State": "._equilibrium",
    "solve": "._equilibrium",
    "LoadCase": "._loadcases",
    "SweepResult": "._continuation",
    "default_loadcases": "._loadcases",
    "eq10_15": "._eq10_15",
    "loadcase": "._loadcases",
    "run": "._continuation",
    "sweep": "._continuation",
    "Model": "._model",
    "Poses": "._model",
    "Problem": "._objective",
    "load_problem": "._objective",
    "Optimizer": "._optimize",
    "FitProblem": "._fit",
    "Fitter": "._fit",
    "analyse_fit": "._fit",
    "load_fit": "._fit",
    "simulate_tests": "._fit",
    "read_kc_data": "._kcdata",
    "kc_figure": "._plots",
    "fit_figure": "._plots",
    "view_figure": "._view",
    "axle_geometry": "._view",
    "animate_views": "._view",
    "targets_figure": "._plots",
    "Sensitivity": "._sensitivity",
    "design_variables": "._sensitivity",
    "sensitivity": "._sensitivity",
    "sensitivity_fd": "._sensitivity",
    "TEMPLATES": ".templates",
    "load": ".templates",
    "load_loadcases": ".templates",
    "continuation": "._continuation",
    "stacked": "._loadcases",
}

if TYPE_CHECKING:
    from ._batch import batched as batched
    from ._characteristics import characteristics as characteristics
    from ._chrono import ChronoWarning as ChronoWarning
    from ._compliance import compliance_matrix as compliance_matrix
    from ._compliance import mirrored as mirrored
    from ._config import ConfigError as ConfigError
    from ._config import InputError as InputError
    from ._continuation import SweepResult as SweepResult
    from ._continuation import continuation as continuation
    from ._continuation import run as run
    from ._continuation import sweep as sweep
    from ._eq10_15 import eq10_15 as eq10_15
    from ._equilibrium import EquilibriumError as EquilibriumError
    from ._equilibrium import State as State
    from ._equilibrium import solve as solve
    from ._fit import FitProblem as FitProblem
    from ._fit import Fitter as Fitter
    from ._fit import analyse_fit as analyse_fit
    from ._fit import load_fit as load_fit
    from ._fit import simulate_tests as simulate_tests
    from ._inputs import Drivers as Drivers
    from ._inputs import Loads as Loads
    from ._kcdata import read_kc_data as read_kc_data
    from ._loadcases import LoadCase as LoadCase
    from ._loadcases import default_loadcases as default_loadcases
    from ._loadcases import loadcase as loadcase
    from ._loadcases import stacked as stacked
    from ._model import Model as Model
    from ._model import Poses as Poses
    from ._objective import Problem as Problem
    from ._objective import load_problem as load_problem
    from ._optimize import Optimizer as Optimizer
    from ._outputs import OUTPUTS as OUTPUTS
    from ._outputs import SIDE_KEYS as SIDE_KEYS
    from ._plausibility import PlausibilityWarning as PlausibilityWarning
    from ._plots import fit_figure as fit_figure
    from ._plots import kc_figure as kc_figure
    from ._plots import targets_figure as targets_figure
    from ._precision import Float64Error as Float64Error
    from ._sensitivity import Sensitivity as Sensitivity
    from ._sensitivity import design_variables as design_variables
    from ._sensitivity import sensitivity as sensitivity
    from ._sensitivity import sensitivity_fd as sensitivity_fd
    from ._view import animate_views as animate_views
    from ._view import axle_geometry as axle_geometry
    from ._view import view_figure as view_figure
    from ._xla import compiler_options as compiler_options
    from .templates import TEMPLATES as TEMPLATES
    from .templates import load as load
    from .templates import load_loadcases as load_loadcases

__all__ = sorted(_API)


def __getattr__(name: str):
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'jaxsusp' has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_API))


class _Package(types.ModuleType):
    """The package module. ``python -m jaxsusp.sweep`` is the sweep command, a submodule of the
    same name as the function :func:`jaxsusp.sweep`; importing a submodule sets it as an
    attribute of its package, which would replace the function. The submodules named like a
    function of the API are kept out of the package namespace (import them by name from
    ``sys.modules`` or ``importlib``; their code lives in :mod:`jaxsusp.cli`)."""

    def __setattr__(self, name, value):
        if name in _API and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
