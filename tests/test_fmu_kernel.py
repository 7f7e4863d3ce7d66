"""The native FMU stepping kernel gives the Python path's results bit for bit.

Every test runs the same system twice, `GaussSeidel(native=True)` and `native=False` (the
Python path of every unit), and compares every output of every unit at every instant with
array_equal; it also checks the kernel really stepped (a run of the plan is native).
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from thirdparty_build import build

from cosim import native
from cosim.algorithms import native_runs
from cosim.algorithms.gauss_seidel import GaussSeidel
from cosim.errors import UnitError
from cosim.execution import Execution
from cosim.run import run_plan
from cosim.scenario.apply import plan_scenario
from cosim.system import SystemStructure
from cosim.units import fmu_kernel
from cosim.units.fmu import FmuUnit

sys.path.insert(0, str(Path(__file__).parent.parent / "bench"))
from bench_master_vs_libcosim import DT_NS, chain, chain_fmu  # noqa: E402

SCENARIOS = Path(__file__).parent.parent / "scenarios"
H = 62_500_000  # 1/16 s: exact in binary


class Everything:
    """Every output of every unit at every instant (typed, no CSV in between)."""

    def start(self, execution):
        self.rows, self.signals = [], []
        for name, entry in execution.system.units.items():
            self.signals += [(name, p.name) for p in entry.description.outputs]

    def observe(self, t_ns, execution):
        self.rows.append((t_ns, [execution.value(u, p) for u, p in self.signals]))

    def finish(self, execution, error):
        pass


def run_both(make_system, stop_ns: int) -> tuple[Everything, Everything, GaussSeidel]:
    seen = []
    for flag in (True, False):
        obs, algo = Everything(), GaussSeidel(native=flag)
        execution = Execution(make_system(), 0, stop_ns, [obs], algorithm=algo)
        execution.run()
        seen.append((obs, algo, execution.step_counts(), execution.terminated_by))
    (ours, algo, counts, stop), (python, _, counts_py, stop_py) = seen
    assert counts == counts_py and stop == stop_py
    return ours, python, algo


def assert_same_bits(a: Everything, b: Everything) -> None:
    assert [t for t, _ in a.rows] == [t for t, _ in b.rows]
    for (t, xs), (_, ys) in zip(a.rows, b.rows, strict=True):
        for signal, x, y in zip(a.signals, xs, ys, strict=True):
            assert x.dtype == y.dtype and np.array_equal(x, y), (t, signal, x, y)


def native_sizes(algo: GaussSeidel) -> list[int]:
    return [len(slots) for run, slots in algo._items if run is not None]


@pytest.mark.parametrize("delay", [True, False])
def test_the_pid_chain_steps_in_one_kernel_call_and_gives_the_same_bits(delay):
    """10 chained PID FMUs (the libcosim bench system): Jacobi through `delay` and plain
    Gauss-Seidel (each unit reads its predecessor's value AT t)."""
    path = chain_fmu()

    def system():
        s = chain(path, 10)
        if not delay:
            s.connections[:] = [replace(c, delay=False) for c in s.connections]
        return s

    ours, python, algo = run_both(system, 300 * DT_NS)
    assert native_sizes(algo) == [10]
    last = np.array([row[-1] for _, row in python.rows])
    assert np.ptp(last) > 0, "the chain's last output must move"
    assert_same_bits(ours, python)


def third_party_system(version: int) -> SystemStructure:
    """Direct and state ports (integrator: du, sum before doStep; x after), a Python-path FMU
    in between (bouncing: Int32 port), another period (statespace, FMI 3 arrays), element-wise
    inputs, a delayed read from a unit later in the order and a state port read after its
    unit stepped."""
    s = SystemStructure()
    for name, model, period in (
        ("d", "dahlquist", H), ("i1", "integrator", H), ("b", "bouncing", H),
        ("i2", "integrator", H), ("i4", "integrator", H), ("i5", "integrator", H),
        ("ss", "statespace", 2 * H), ("i3", "integrator", H),
    ):  # fmt: skip
        s.add(FmuUnit(name, build(model, version)), period)
    s.connect("d", "x", "i1", "u")
    s.connect("b", "h", "i2", "u")
    s.connect("i5", "sum", "i4", "u", delay=True)
    s.connect("i4", "x", "i5", "u")
    s.connect("i1", "sum", "ss", "u", dst_elements=(0,))
    s.connect("i2", "du", "ss", "u", dst_elements=(1,))
    s.connect("ss", "y", "i3", "u", src_elements=(0,))
    return s


@pytest.mark.parametrize("version", [2, 3])
def test_third_party_fmus_give_the_same_bits_at_every_instant(version, monkeypatch):
    calls: dict[int, int] = {}
    real = native_runs.NativeRun.step

    def counted(run, t_ns):
        calls[id(run)] = calls.get(id(run), 0) + 1
        return real(run, t_ns)

    monkeypatch.setattr(native_runs.NativeRun, "step", counted)
    ours, python, algo = run_both(lambda: third_party_system(version), 3_000_000_000)
    for run, slots in algo._items:  # every run stepped natively at each of its instants
        if run is not None:  # (but the stop instant, stepped from Python)
            assert calls[id(run)] >= slots[0].steps - 1 > 10
    sizes = native_sizes(algo)
    assert max(sizes) >= 2 and any(run is None for run, _ in algo._items)
    names = [s.name for run, slots in algo._items if run is None for s in slots]
    assert names == ["b"]
    assert_same_bits(ours, python)


def test_a_unit_that_is_not_eligible_says_why():
    units = [FmuUnit("b", build("bouncing", 2)), FmuUnit("i", build("integrator", 3))]
    try:
        assert fmu_kernel.ineligible(units[1]).startswith("not set up")
        for unit in units:
            unit.setup({}, 0)
        assert fmu_kernel.ineligible(units[0]) == "has ports other than Float64"
        assert fmu_kernel.ineligible(units[1]) is None
    finally:
        for unit in units:
            unit.end()


@pytest.mark.parametrize("name", ["serial_smc", "sensor_akf", "pbvs_base"])
def test_shipped_scenarios_csv_is_byte_identical_with_the_kernel(tmp_path, monkeypatch, name):
    """FMUs between Python units (signals, Exudyn plants, the sensor), at their own periods."""
    steps = []
    real = native_runs.NativeRun.step
    monkeypatch.setattr(native_runs.NativeRun, "step", lambda r, t: steps.append(t) or real(r, t))
    csv = []
    for flag in ("1", "0"):
        monkeypatch.setenv("AFP_COSIM_FMU_KERNEL", flag)
        plan = plan_scenario(SCENARIOS / f"{name}.yaml")
        result = run_plan(plan, tmp_path / flag, progress=False, stop_ns=300_000_000)
        csv.append(result.csv.read_bytes())
        if flag == "1":
            assert steps, "the kernel must have stepped"
            count = len(steps)
    assert len(steps) == count  # the Python path made no kernel steps
    assert csv[0] == csv[1] and len(csv[0].splitlines()) > 10


def failing_run(flag: bool) -> str:
    """d2 is stepped behind the master's back, so its next doStep fails in the FMU; d1,
    before it in the run, has stepped at that instant."""
    path = build("integrator", 2)
    s = SystemStructure()
    s.add(FmuUnit("d1", path), H, initial_inputs={"u": np.ones(1)})
    s.add(FmuUnit("d2", path), H)
    s.connect("d1", "x", "d2", "u")
    execution = Execution(s, 0, 2_000_000_000, algorithm=GaussSeidel(native=flag))
    try:
        execution.start()
        execution.advance_to(8 * H)
        s.units["d2"].unit.do_step(8 * H, H)
        before = execution.step_counts()
        with pytest.raises(UnitError) as err:
            execution.advance_to(10 * H)
        assert execution.step_counts() == {"d1": before["d1"] + 1, "d2": before["d2"]}
    finally:
        execution.close()
    return str(err.value)


def test_an_fmu_error_in_the_kernel_names_the_unit_time_call_and_log_as_python_does():
    text = failing_run(True)
    assert text == failing_run(False)
    assert text.startswith("unit 'd2' failed at t = 0.5 s: FmiCallError: fmi2DoStep returned")
    assert "communication point 0.5 is not the FMU's time 0.5625" in text  # the FMU's log


def test_save_and_restore_go_through_the_kernels_buffers():
    """A restored state steps on to the same bits as the first pass and the Python path."""
    path = chain_fmu()

    def values(flag: bool) -> list[np.ndarray]:
        execution = Execution(chain(path, 3), 0, 10**9, algorithm=GaussSeidel(native=flag))
        try:
            execution.start()
            execution.advance_to(50 * DT_NS)
            state = execution.save_state()
            execution.advance_to(90 * DT_NS)
            first = [execution.value(f"pid{i}", "u") for i in range(3)]
            execution.restore_state(state)
            execution.advance_to(90 * DT_NS)
            again = [execution.value(f"pid{i}", "u") for i in range(3)]
        finally:
            execution.close()
        assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
        return again

    assert all(np.array_equal(a, b) for a, b in zip(values(True), values(False), strict=True))


def test_without_a_c_compiler_there_is_no_kernel_and_the_python_path_steps(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv("AFP_COSIM_NATIVE_CACHE", str(tmp_path / "cache"))
    assert native.load(fmu_kernel.SOURCE) is None
    slots = [type("S", (), {"entry": None})()]
    assert native_runs.plan(slots, None) == [(None, slots)]


def test_a_wrapper_that_adds_a_duty_is_never_bypassed_by_the_kernel():
    """A served or event-wrapped unit forwards attribute reads to the unit it wraps; the
    kernel must not reach through it (its get_outputs hands values to other partitions)."""
    from cosim.units.forward import Forwarding

    inner = FmuUnit("i", build("integrator", 2))
    try:
        inner.setup({}, 0)
        assert fmu_kernel.fmu_of(inner) is inner
        assert fmu_kernel.fmu_of(Forwarding(inner)) is None
        assert fmu_kernel.ineligible(Forwarding(inner)) == "not an FMU"
    finally:
        inner.end()


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("t_end", [0.5, 0.3])
def test_an_fmus_stop_request_in_the_kernel_ends_the_run_as_on_the_python_path(version, t_end):
    """ramp asks to terminate at t_end (on the 1/16 s grid: after a whole step; off it: its
    step cut short) from the middle of a run: the integrator before it has stepped at that
    instant, the Dahlquist FMU after it (no feedthrough) is not stepped past the stop."""
    path = build("ramp", version)

    def system():
        s = SystemStructure()
        s.add(FmuUnit("ramp", path, start_values={"t_end": t_end}, logging_on=True), H)
        s.add(FmuUnit("i", build("integrator", version)), H)
        s.add(FmuUnit("d", build("dahlquist", version)), H)
        s.connect("ramp", "level", "i", "u")
        return s

    seen = []
    for flag in (True, False):
        obs, algo = Everything(), GaussSeidel(native=flag)
        execution = Execution(system(), 0, 2_000_000_000, [obs], algorithm=algo)
        execution.run()
        seen.append((obs, execution.terminated_by, execution.step_counts(), algo))
    (ours, stop, counts, algo), (python, stop_py, counts_py, _) = seen
    assert native_sizes(algo) == [3]
    assert [s.name for s in algo._items[0][1]] == ["i", "ramp", "d"]
    assert stop == stop_py and counts == counts_py
    assert stop is not None and stop.unit == "ramp" and "ramp at t_end" in stop.reason
    assert ours.rows[-1][0] <= round(t_end * 1e9) < ours.rows[-1][0] + H
    assert_same_bits(ours, python)
