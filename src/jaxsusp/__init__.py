"""jaxsusp: differentiable suspension kinematics & compliance (K&C) analysis in JAX.

Pipeline: config -> :class:`Model` (:func:`load`) -> equilibrium (:func:`solve`, implicit
adjoint) -> compliance matrix (:func:`compliance_matrix`) -> characteristic values
(:func:`characteristics`).
"""

import jax as _jax

_jax.config.update("jax_enable_x64", True)

from ._batch import batched as batched  # noqa: E402
from ._characteristics import SIDE_KEYS as SIDE_KEYS  # noqa: E402
from ._characteristics import characteristics as characteristics  # noqa: E402
from ._chrono import ChronoWarning as ChronoWarning  # noqa: E402
from ._compliance import compliance_matrix as compliance_matrix  # noqa: E402
from ._compliance import mirrored as mirrored  # noqa: E402
from ._config import ConfigError as ConfigError  # noqa: E402
from ._equilibrium import Drivers as Drivers  # noqa: E402
from ._equilibrium import EquilibriumError as EquilibriumError  # noqa: E402
from ._equilibrium import Loads as Loads  # noqa: E402
from ._equilibrium import State as State  # noqa: E402
from ._equilibrium import solve as solve  # noqa: E402
from ._loadcases import LoadCase as LoadCase  # noqa: E402
from ._loadcases import SweepResult as SweepResult  # noqa: E402
from ._loadcases import default_loadcases as default_loadcases  # noqa: E402
from ._loadcases import eq10_15 as eq10_15  # noqa: E402
from ._loadcases import loadcase as loadcase  # noqa: E402
from ._loadcases import run as run  # noqa: E402
from ._loadcases import sweep as sweep  # noqa: E402
from ._model import Model as Model  # noqa: E402
from ._model import Poses as Poses  # noqa: E402
from ._objective import Problem as Problem  # noqa: E402
from ._objective import load_problem as load_problem  # noqa: E402
from ._optimize import Optimizer as Optimizer  # noqa: E402
from ._plots import kc_figure as kc_figure  # noqa: E402
from ._plots import targets_figure as targets_figure  # noqa: E402
from ._sensitivity import Sensitivity as Sensitivity  # noqa: E402
from ._sensitivity import design_variables as design_variables  # noqa: E402
from ._sensitivity import sensitivity as sensitivity  # noqa: E402
from ._sensitivity import sensitivity_fd as sensitivity_fd  # noqa: E402
from .templates import TEMPLATES as TEMPLATES  # noqa: E402
from .templates import load as load  # noqa: E402
from .templates import load_loadcases as load_loadcases  # noqa: E402

__version__ = "0.1.0"
