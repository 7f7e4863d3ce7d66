"""Trajectory planning for the AFP cell (thesis ch. 4): time-jerk optimal joint trajectories of
the serial robot (eqs. 4.2-4.20), 0-degree fiber paths on the Y mandrel, leader-follower
trajectories (eqs. 4.21-4.24).

Planning is not a controller: it runs offline and hands trajectories to scenarios (CSV tables).
It builds on the plain-data robot and mandrel descriptions and the CasADi nominal model; it never
imports the Exudyn plants or the orchestration.
"""
