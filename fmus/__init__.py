"""The FMI export toolchain: controllers as FMI 2.0 / 3.0 co-simulation FMUs without Python.

    from fmus import build_fmu
    path = build_fmu(step, fmi_version=2)       # <cache>/<key>/<name>.fmu (FMI 3: <name>_fmi3.fmu)

A StepFunction `step(u, xi, p) -> (y, xi_next)` (controllers.spec) is code-generated to C by
CasADi and compiled with ONE generic, model-independent wrapper per FMI version (fmus/src:
`afp_core.c` + `fmi2_cs.c` / `fmi3_cs.c`); only a small generated header (`afp_model.h`)
carries the model's sizes, names, start values, initial state and GUID. modelDescription.xml
is written by `fmus.model_description`; built FMUs are cached (`fmus.build`).

Sampling semantics of every exported FMU:
- dt = p[0] (parameter `dt`, variability fixed). Samples fire at t_k = k * dt, k = 0, 1, 2, ...
- doStep(t, h) fires every sample with t <= t_k < t + h (compared with a tolerance of
  1e-9 * dt, so float rounding of k * dt neither skips nor repeats a sample); each sample
  evaluates (y, xi) = step(u, xi, p) with the inputs currently set.
- Outputs hold between samples. With h == dt every doStep fires exactly one sample, computed
  from the inputs at t: an output read after doStep(t, dt) is the controller's value AT t
  (the FmuUnit's `feedthrough=True`).
- A communication point t that differs from the FMU's own time, or a non-finite output or
  state, gives fmi2Error / fmi3Error with the reason logged.
- The FMU state (get/set/serialize) holds u, y, p, xi, time and k; serialized blobs carry a
  header (magic, format, GUID hash, size), so a blob of another model is rejected.
"""

from __future__ import annotations

__all__ = ["build_fmu"]


def __getattr__(name: str):
    # lazy: importing `fmus` (e.g. for the source path) does not import CasADi and fmpy
    if name == "build_fmu":
        from fmus.build import build_fmu

        return build_fmu
    raise AttributeError(f"module 'fmus' has no attribute {name!r}")
