"""State save/restore, serialization and reset of every chapter-6 controller FMU (FMI 2 and 3).

The chapter-6 controllers carry the most state of any FMU here (the integral, the fed-back
network output and every network parameter theta), so a restore that lost part of it would
show as a different continuation. Each test closes the generic feedback loop of
fmu_testlib.FeedbackPlant around the FMU through FmuUnit (h = the controller's period) and
compares with StepFunction.evaluate on the same inputs, bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest
from fmu_testlib import FeedbackPlant, reference_run

from controllers import registry
from controllers.spec import unpack
from cosim.units.fmu import FmuUnit

CHAPTER6_MODULES = ("controllers.asmc", "controllers.task_asmc")
CHAPTER6 = [n for n in registry.names() if registry.factory(n).__module__ in CHAPTER6_MODULES]
CASES = [(name, v) for name in CHAPTER6 for v in (2, 3)]
N = 120


def test_the_registry_has_the_six_chapter6_controllers():
    assert sorted(CHAPTER6) == sorted(
        f"{p}{k}_asmc" for p in ("", "task_") for k in ("drnn", "rnn", "rbf")
    )


@pytest.fixture
def unit(built, request):
    """(StepFunction, started FmuUnit, period in ns) of one chapter-6 controller."""
    name, version = request.param
    step, path = built(name, version)
    u = FmuUnit(name, path, feedthrough=True)  # our exported controllers: y after doStep
    u.setup({}, 0)
    u.start()
    yield step, u, round(float(step.default_parameters()[0]) * 1e9)
    u.end()


def _run(u: FmuUnit, step, dt_ns: int, k0: int, n: int, plant: FeedbackPlant) -> np.ndarray:
    ys = np.zeros((n, step.n_y))
    for i, k in enumerate(range(k0, k0 + n)):
        u.set_inputs(unpack(step.inputs, plant.inputs(k)))
        u.do_step(k * dt_ns, dt_ns)
        out = u.get_outputs()
        ys[i] = np.concatenate([out[p.name] for p in step.outputs])
        plant.advance(ys[i])
    return ys


def _theta_moved(step, n: int) -> bool:
    """True if the network parameters theta (a named part of the state) change along n
    reference steps, so the tests below exercise theta, not only the integral."""
    p, xi = step.default_parameters(), np.asarray(step.initial_state, float)
    theta0 = unpack(step.state, xi)["theta"]
    plant = FeedbackPlant(step, float(p[0]))
    for k in range(n):
        y, xi = step.evaluate(plant.inputs(k), xi, p)
        plant.advance(y)
    return bool(np.any(unpack(step.state, xi)["theta"] != theta0))


@pytest.mark.parametrize("unit", CASES, indirect=True, ids=[f"{n}-fmi{v}" for n, v in CASES])
def test_state_restore_continues_bit_identically(unit):
    step, u, dt_ns = unit
    assert _theta_moved(step, N)
    plant = FeedbackPlant(step, dt_ns / 1e9)
    _run(u, step, dt_ns, 0, N, plant)
    saved_y = plant.y.copy()
    state = u.save_state()
    first = _run(u, step, dt_ns, N, N, plant)
    u.restore_state(state)
    plant.y = saved_y.copy()
    again = _run(u, step, dt_ns, N, N, plant)
    assert np.array_equal(first, again)
    assert np.array_equal(first, reference_run(step, 2 * N)[N:])


@pytest.mark.parametrize("unit", CASES, indirect=True, ids=[f"{n}-fmi{v}" for n, v in CASES])
def test_serialized_state_moves_to_another_instance(unit):
    step, u, dt_ns = unit
    plant = FeedbackPlant(step, dt_ns / 1e9)
    _run(u, step, dt_ns, 0, N, plant)
    blob = u.serialize_state(u.save_state())
    other = FmuUnit("copy", u.path, feedthrough=True)
    try:
        other.setup({}, 0)
        other.start()
        other.restore_state(other.deserialize_state(blob))
        saved_y = plant.y.copy()
        a = _run(u, step, dt_ns, N, N, plant)
        plant.y = saved_y
        b = _run(other, step, dt_ns, N, N, plant)
    finally:
        other.end()
    assert np.array_equal(a, b)
    assert np.array_equal(a, reference_run(step, 2 * N)[N:])


@pytest.mark.parametrize("unit", CASES, indirect=True, ids=[f"{n}-fmi{v}" for n, v in CASES])
def test_reset_returns_to_the_initial_outputs_and_replays(unit):
    step, u, dt_ns = unit
    initial = u.get_outputs()
    first = _run(u, step, dt_ns, 0, N, FeedbackPlant(step, dt_ns / 1e9))
    assert any(np.any(u.get_outputs()[k] != v) for k, v in initial.items())
    u.reset()
    after = u.get_outputs()
    assert all(np.array_equal(after[k], v) for k, v in initial.items())
    assert np.array_equal(_run(u, step, dt_ns, 0, N, FeedbackPlant(step, dt_ns / 1e9)), first)
