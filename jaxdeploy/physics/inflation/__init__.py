"""Synchronised deployment: the inflation sequence of core-shell tubes on shared supplies (Fig. 2d).

Layers: :mod:`.network` (description, validation), :mod:`.model` (assembly from the bulging
layer), :mod:`.sequence` (the scan solver), one module per effect (:mod:`.imperfections`,
:mod:`.fluctuations`, :mod:`.gas`), :mod:`.analysis` (events, synchrony) and :mod:`.paper`
(the paper's tubes and the inferred fluctuation level).
"""

from jaxdeploy.physics.inflation.analysis import (
    nucleation_order,
    nucleation_volumes,
    required_fluctuation,
    summary,
    synchrony,
    synchrony_margin,
)
from jaxdeploy.physics.inflation.fluctuations import Fluctuations
from jaxdeploy.physics.inflation.gas import Gas
from jaxdeploy.physics.inflation.imperfections import Imperfections
from jaxdeploy.physics.inflation.model import DeploymentModel, deployment_model, full_deployment_volume
from jaxdeploy.physics.inflation.network import EFFECTS, Inflatable, Network, SupplyLine
from jaxdeploy.physics.inflation.paper import paper_network, paper_tube
from jaxdeploy.physics.inflation.sequence import Sequence, linear_injection, simulate


def deploy(network: Network, injected, *, n_newton: int = 4, record: bool = True, throw: bool = False,
           **assemble_knobs) -> Sequence:
    """``simulate(deployment_model(network, **assemble_knobs), injected, ...)``: the inflation
    sequence (not the gridshell solve, :func:`jaxdeploy.rods.gridshell.solve_gridshell`)."""
    return simulate(deployment_model(network, **assemble_knobs), injected, n_newton=n_newton, record=record,
                    throw=throw)


__all__ = [
    "EFFECTS", "DeploymentModel", "Inflatable", "Fluctuations", "Gas", "Imperfections", "Network", "Sequence",
    "SupplyLine", "deployment_model", "deploy", "full_deployment_volume", "linear_injection", "nucleation_order",
    "nucleation_volumes", "paper_network", "paper_tube", "required_fluctuation", "simulate", "summary",
    "synchrony", "synchrony_margin",
]
