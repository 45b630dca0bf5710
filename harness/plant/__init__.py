"""The reference plant: the CR-2144 data and its one interpolation rule (aircraft_data), the 1976
standard atmosphere and gravity, the equations of motion (6.21)-(6.22), the actuators, Dryden
turbulence, the native backend, and the true q-dot disturbance of a recorded run."""
