"""Initial values: the exported FMUs report valid outputs from initialisation mode on, and the
master hands them to every reader, a plant without feedthrough included, before the first step.

An FMU whose outputs are placeholders until its first doStep (the FMUs before this behaviour)
fails each of these tests: it reports the outputs' start values (zeros) where the step
function gives y(u0, xi0).
"""

from __future__ import annotations

import numpy as np
import pytest
from mock_units import MockUnit

from cosim.execution import Execution
from cosim.system import SystemStructure
from cosim.units.fmu import FmuUnit

MS = 1_000_000


@pytest.mark.parametrize("version", [2, 3])
def test_outputs_are_computed_in_initialisation_mode_from_the_inputs_set(built, version):
    """In initialisation mode (after setup, before start) the outputs follow the inputs set;
    at its end they are y(u0, xi0); the state does not advance until the first doStep, which
    fires that same sample, and the second step continues from it."""
    step, path = built("test_pi", version)
    p, xi0 = step.default_parameters(), np.zeros(2)
    e_start, e0 = np.array([0.1, 0.2]), np.array([-0.3, 0.05])
    unit = FmuUnit("pi", path, feedthrough=True, start_values={"e": e_start})
    try:
        unit.setup({}, 0)
        assert np.array_equal(unit.get_outputs()["tau"], step.evaluate(e_start, xi0, p)[0])
        unit.set_inputs({"e": e0})  # changed in initialisation mode: the outputs follow
        y0, xi1 = step.evaluate(e0, xi0, p)
        assert np.array_equal(unit.get_outputs()["tau"], y0) and np.all(y0 != 0.0)
        unit.start()
        assert np.array_equal(unit.get_outputs()["tau"], y0)
        unit.do_step(0, MS)
        assert np.array_equal(unit.get_outputs()["tau"], y0)  # the sample at 0, once
        unit.do_step(MS, MS)
        assert np.array_equal(unit.get_outputs()["tau"], step.evaluate(e0, xi1, p)[0])
    finally:
        unit.end()


@pytest.mark.parametrize("version", [2, 3])
def test_a_plant_starts_from_the_controller_output_at_the_start_time(built, version):
    """
        source (e = [0.4, -0.2] + t) --> pi (FMU, feedthrough) --> plant (no feedthrough)

    The plant's start() sees the FMU's output at the start time, computed by the FMU from the
    source's start value, and its first step sees the same value."""
    step, path = built("test_pi", version)
    src = MockUnit("source", outputs={"e": 2}, fn=lambda t, u: {"e": np.array([0.4, -0.2]) + t})
    plant = MockUnit("plant", inputs={"tau": 2}, feedthrough=False)
    system = SystemStructure()
    for unit in (plant, FmuUnit("pi", path, feedthrough=True), src):
        system.add(unit, MS)
    system.connect("source", "e", "pi", "e")
    system.connect("pi", "tau", "plant", "tau")
    Execution(system, 0, 3 * MS).run()
    y0, _ = step.evaluate(np.array([0.4, -0.2]), np.zeros(2), step.default_parameters())
    assert plant.started_with is not None
    np.testing.assert_array_equal(plant.started_with["tau"], y0)
    np.testing.assert_array_equal(plant.log[0][2]["tau"], y0)
