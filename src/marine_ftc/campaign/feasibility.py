"""The feasibility class of a run, from its faults alone (no controller, no simulation).

A run is **feasible** when, at every control sample ``t_j = j * sample_time`` of the run, at
least as many thrusters as the vehicle has degrees of freedom (3: surge, sway, yaw) are
*usable*: effectiveness ``zeta >= 0.3`` and not stuck (``chi = 0``).  Otherwise it is
**infeasible**: at some instant fewer than three thrusters can be commanded to a useful
share of their thrust, so no allocation keeps full authority in every direction.

The fault state is the run's own: the scenario's faults compiled to the tables the simulation
reads (:func:`marine_ftc.sim.inputs.compile_tables`, same seed, so the same poor-contact
draws), evaluated by the plant's kernel (:func:`marine_ftc.faults.fault_states_on_grid`) on
the controller grid.  A poor contact whose ``lo`` is below 0.3 is therefore unusable at the
samples where its draw falls below 0.3, and a fault that ends gives its thruster back.

The class says how hard the faults are, not how a controller fares: it is the same for every
controller of a run, and it is what ``campaign compare`` and the benchmark split survival by.
"""

from __future__ import annotations

import numpy as np

from marine_ftc.faults import fault_states_on_grid
from marine_ftc.sim.inputs import compile_tables

#: effectiveness below which a thruster does not count as usable
MIN_EFFECTIVENESS = 0.3
FEASIBLE, INFEASIBLE = "feasible", "infeasible"
#: the classes, in report order; ``invalid``: the run's scenario could not be built
CLASSES = (FEASIBLE, INFEASIBLE, "invalid")
DEFINITION = (
    f"feasible: at every control sample at least 3 thrusters (the degrees of freedom) have "
    f"effectiveness >= {MIN_EFFECTIVENESS} and are not stuck (the run's compiled fault "
    f"tables); otherwise infeasible"
)


def usable_thrusters(scenario) -> np.ndarray:
    """Number of usable thrusters at every control sample of ``scenario``'s run, shape (N,)."""
    tab = compile_tables(scenario)
    n = tab.G.shape[1]
    N = tab.n_ticks
    zeta, chi, ths = np.ones((N, n)), np.zeros((N, n)), np.zeros((N, n))
    fault_states_on_grid(N, tab.n_sub, tab.dt, tab.faults, zeta, chi, ths)
    return ((zeta >= MIN_EFFECTIVENESS) & (chi == 0.0)).sum(axis=1)


def feasibility_class(scenario) -> str:
    """``"feasible"`` or ``"infeasible"`` (see the module docstring)."""
    dof = len(scenario.thrusters.G)
    return FEASIBLE if bool((usable_thrusters(scenario) >= dof).all()) else INFEASIBLE
