"""b747-harness: evaluation harness for nonlinear flight control of the Boeing 747.

The pieces, each a module of its own: aircraft data and its interpolation rule
(``aircraft_data``), the atmosphere, flight points and trim (``flight_points``), actuators, the
equations of motion and the native plant (``native``), the backend interface, scenarios, the
closed-loop runner, metrics, linear analysis, plotting and the command line.
"""

__version__ = "0.1.0"
