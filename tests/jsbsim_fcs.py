"""An independent model of the JSBSim twin's flight-control chain (harness.jsbsim.model.fcs_xml), to check the
XML against: each surface's command clipped, its transfer function discretised with the bilinear transform
(scipy, as JSBSim's filters are: notes/jsbsim.md), a rate limit on the previous output, the position clip."""

import numpy as np
from scipy import signal


class DiscreteActuator:
    def __init__(self, spec, dt_s: float):
        a, b, c, d = signal.tf2ss(spec.numerator, spec.denominator)
        self.a, self.b, self.c, dd, _ = signal.cont2discrete((a, b, c, d), dt_s, method="bilinear")
        self.d = float(dd[0, 0])
        self.x = np.zeros(len(self.b))
        self.max_change_rad = spec.rate_limit_rad_s * dt_s
        self.output = 0.0

    def step(self, command_rad: float, limit_rad: float) -> float:
        u = min(max(command_rad, -limit_rad), limit_rad)
        filtered = (self.c @ self.x)[0] + self.d * u
        self.x = self.a @ self.x + self.b[:, 0] * u
        self.output += min(max(filtered - self.output, -self.max_change_rad), self.max_change_rad)
        return min(max(self.output, -limit_rad), limit_rad)
