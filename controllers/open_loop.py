"""The trivial controller: surfaces follow the scenario's open-loop inputs."""

from __future__ import annotations

import numpy as np

from controllers.base import Controller
from harness.state import Surfaces
from harness.state import Command, State


class OpenLoop(Controller):
    name = "none"
    description = "no feedback: the surfaces follow the scenario's open-loop inputs"
    scenario = "elevator-doublet"

    def update(self, t_s: float, state: State, command: Command) -> Surfaces:
        ones = np.ones(state.n_cases)
        return Surfaces(
            ones * command.elevator_input_rad,
            ones * command.aileron_input_rad,
            ones * command.rudder_input_rad,
        )
