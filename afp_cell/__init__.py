"""The cell as plain data: what the plants and the controllers both read.

M-20iA parameters (`m20ia`), 6-RSS geometry and inertia (`rss_geometry`), its kinematics
(`rss_kinematics`) and statics (`rss_statics`), the Y mandrel (`mandrel`), the pose convention
(`poses`) and the built-in joint PID gains of the parallel robot (`builtin_pid`).

NumPy only: no Exudyn, no CasADi. The Exudyn plants (plant_exudyn/) and the CasADi nominal
models (controllers/) are two independent models built from these numbers; the tests that say
"the two models agree" compare them, so neither may borrow the other's code.
"""
