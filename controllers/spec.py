"""A controller or estimator, written once: a CasADi step function plus its port layout.

    step(u, xi, p) -> (y, xi_next)

u is the concatenation of `inputs`, y of `outputs`, p of `parameters` (all dense column
vectors), xi the internal state (`initial_state`, its named parts `state`). The same object is
evaluated in Python by the tests and code-generated to C for the FMU (fmus/), so both run the
same arithmetic. Factories declare each vector once as a table (controllers/layout.py) and
build the StepFunction with `StepFunction.from_layouts`.

Conventions every StepFunction follows:
- parameters[0] is `dt` (s): the sample period. The law discretizes with it and the FMU wrapper
  fires one sample at every t_k = k * dt, k = 0, 1, ... (see fmus/).
- All I/O is dense (no structural zeros): CasADi stores sparse vectors as non-zeros only,
  which would break the index -> value-reference mapping.
- Names are C identifiers; sizes >= 1; units are SI symbols declared in the FMU ('rad', 'N.m').
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

from controllers.layout import Layout
from cosim.unit import Port


@dataclass(frozen=True)
class StepFunction:
    """A discrete-time law step(u, xi, p) -> (y, xi_next) and the named layout of u, y, p."""

    name: str
    description: str
    function: ca.Function
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]
    parameters: tuple[Port, ...]
    initial_state: tuple[float, ...]
    state: tuple[Port, ...] = ()  # named parts of xi (start = initial values); () = unnamed

    @classmethod
    def from_layouts(
        cls,
        name: str,
        description: str,
        function: ca.Function,
        *,
        inputs: Layout,
        outputs: Layout,
        parameters: Layout,
        state: Layout,
        values: Mapping[str, object],
        initial: Mapping[str, object] | None = None,
    ) -> StepFunction:
        """The StepFunction of one table per vector: `values` are the resolved parameter
        defaults (`parameters.resolve`), `initial` the state's start values (else its table
        defaults)."""
        return cls(
            name=name,
            description=description,
            function=function,
            inputs=inputs.ports(),
            outputs=outputs.ports(),
            parameters=parameters.ports(values),
            initial_state=tuple(float(v) for v in state.pack(initial or {})),
            state=state.ports(initial),
        )

    def __post_init__(self) -> None:
        f = self.function
        sizes = (_total(self.inputs), len(self.initial_state), _total(self.parameters))
        if f.n_in() != 3 or f.n_out() != 2:
            raise ValueError(f"{self.name}: step must be (u, xi, p) -> (y, xi_next)")
        for i, n in enumerate(sizes):
            if f.size1_in(i) != n or f.size2_in(i) != 1 or not f.sparsity_in(i).is_dense():
                raise ValueError(f"{self.name}: input {i} of step must be dense ({n}x1)")
        for i, n in enumerate((_total(self.outputs), len(self.initial_state))):
            if f.size1_out(i) != n or f.size2_out(i) != 1 or not f.sparsity_out(i).is_dense():
                raise ValueError(f"{self.name}: output {i} of step must be dense ({n}x1)")
        if self.state and _total(self.state) != len(self.initial_state):
            raise ValueError(f"{self.name}: the named state parts do not cover initial_state")
        if not self.parameters or self.parameters[0].name != "dt":
            raise ValueError(f"{self.name}: parameters[0] must be 'dt' (the sample period)")

    @property
    def n_u(self) -> int:
        return _total(self.inputs)

    @property
    def n_y(self) -> int:
        return _total(self.outputs)

    @property
    def n_p(self) -> int:
        return _total(self.parameters)

    @property
    def n_x(self) -> int:
        return len(self.initial_state)

    def default_parameters(self) -> np.ndarray:
        return pack(self.parameters, {})

    def evaluate(
        self, u: np.ndarray, xi: np.ndarray, p: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """One step in Python (CasADi's virtual machine): returns (y, xi_next) as 1-D arrays."""
        y, xn = self.function(u, xi, p)
        return np.asarray(y, dtype=float).ravel(), np.asarray(xn, dtype=float).ravel()


def _total(ports: tuple[Port, ...]) -> int:
    return sum(p.size for p in ports)


def pack(ports: tuple[Port, ...], values: dict[str, np.ndarray | float]) -> np.ndarray:
    """Concatenate named values in port order; ports missing from `values` use their start."""
    parts = []
    for p in ports:
        v = values.get(p.name)
        arr = p.start_value() if v is None else np.broadcast_to(np.asarray(v, float), (p.size,))
        parts.append(np.asarray(arr, dtype=float))
    return np.concatenate(parts) if parts else np.zeros(0)


def unpack(ports: tuple[Port, ...], vector: np.ndarray) -> dict[str, np.ndarray]:
    """Split a concatenated vector into named ports."""
    out, k = {}, 0
    for p in ports:
        out[p.name] = np.asarray(vector[k : k + p.size], dtype=float).copy()
        k += p.size
    return out
