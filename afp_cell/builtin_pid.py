"""Gains of the 6-RSS robot's built-in joint PID (thesis eq. 5.48) and of its stage servo.

The PID belongs to the robot (the plant runs it, plant_exudyn.parallel_robot.JointPid); the
torque-to-position transformer (eq. 5.49, controllers/transformer.py) inverts it and so must
know the same gains: both read them here.

Estimates (the gains identified in the thesis' ref. [119] are not public), chosen for the
crank-space inertia of this model (eigenvalues 0.027..0.54 kg m^2 at home): damped, with
kd dt / J_min < 1 at dt = 1 ms. (400 / 4000 / 4 was unstable on the slow mode.)
"""

from __future__ import annotations

KP = (2000.0,) * 6  # N m/rad
KI = (10000.0,) * 6  # N m/(rad s)
KD = (20.0,) * 6  # N m s/rad
STAGE_GAINS = (20.0, 100.0, 0.4)  # kp, ki, kd of the stage servo (estimates)
