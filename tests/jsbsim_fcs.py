"""An independent model of the JSBSim twin's flight-control chain (harness.jsbsim.model.fcs_xml), to check the
XML against: each surface's command clipped, its transfer function discretised exactly for the command held over
the frame (scipy's zero-order hold, the surface at the end of the frame), a rate limit on the previous output, the
position clip; the reported surface the mean of the frame's start and end."""

import numpy as np
from scipy import signal


class DiscreteActuator:
    def __init__(self, spec, dt_s: float):
        a, b, c, d = signal.tf2ss(spec.numerator, spec.denominator)
        self.a, self.b, self.c, _, _ = signal.cont2discrete((a, b, c, d), dt_s, method="zoh")
        self.x = np.zeros(len(self.b))
        self.max_change_rad = spec.rate_limit_rad_s * dt_s
        self.output = 0.0
        self.end = 0.0

    def step(self, command_rad: float, limit_rad: float) -> float:
        u = min(max(command_rad, -limit_rad), limit_rad)
        self.x = self.a @ self.x + self.b[:, 0] * u
        filtered = (self.c @ self.x)[0]
        self.output += min(max(filtered - self.output, -self.max_change_rad), self.max_change_rad)
        start, self.end = self.end, min(max(self.output, -limit_rad), limit_rad)
        return 0.5 * (start + self.end)
