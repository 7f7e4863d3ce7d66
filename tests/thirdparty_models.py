"""The test FMUs of third-party kind, as data: each model's variables (one spec gives the
modelDescription.xml of FMI 2 and FMI 3, the C variable table and the start values).

The C equations are in thirdparty_fmus/<name>.c; thirdparty_build.py turns a spec and its C
file into an FMU. Models (after the FMI standard's reference set):

    dahlquist    der(x) = -k x                        stateful ODE, no inputs
    bouncing     a ball with events (logged)          states with initial="exact": h, v
    stair        Int32 counter, asks to stop at 9 s   terminate request
    feedthrough  every variable type in = out         outputs depend on their inputs
    integrator   der(x) = gain u; du = gain u,        x: no dependency, du and sum:
                 sum = x + u                          feedthrough; gain from resources
    statespace   der(x) = A x + B u, y = C x          FMI 3 arrays (FMI 2: scalars x[1] ..)
    clocked      a periodic input clock (FMI 3)       time-based clock (event mode)
    stepper      x = its own time, pieces = doSteps   Discard, fmi2Pending, early return
    texts        String (and FMI 3 Binary) ports      text in, text out, a text state
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Var:
    """One model variable. `dims` makes an FMI 3 array (an int or the name of a structural
    parameter per dimension; FMI 2 gets structured scalars `A[1,2]`); `depends` lists the
    variables an output depends on (None: the attribute is left out, i.e. all inputs)."""

    name: str
    type: str  # FMI 3 type name: Float64, Float32, Int8 .. UInt64, Boolean, Enumeration, ...
    causality: str
    variability: str | None = None
    initial: str | None = None
    start: Any = None
    dims: tuple[int | str, ...] = ()
    depends: tuple[str, ...] | None = None
    unit: str = ""
    description: str = ""
    clocks: str | None = None  # name of the clock a clocked variable belongs to
    interval: float | None = None  # Clock: periodic interval (intervalVariability constant)
    fmi: tuple[int, ...] = (2, 3)  # the FMI versions that have this variable


@dataclass(frozen=True)
class Model:
    name: str
    description: str
    variables: tuple[Var, ...]
    stop: float = 1.0
    step: float = 0.125  # binary fractions: fmpy's steps (differences of n h) are then exact
    resources: dict[str, str] = field(default_factory=dict)
    fmi: tuple[int, ...] = (2, 3)
    capabilities: dict[int, dict[str, str]] = field(default_factory=dict)  # CoSimulation flags


_FEED = [
    ("f64", "Float64", 1.5, (2, 3)),
    ("f32", "Float32", 0.25, (3,)),
    ("i8", "Int8", -7, (3,)),
    ("u8", "UInt8", 200, (3,)),
    ("i16", "Int16", -300, (3,)),
    ("u16", "UInt16", 60000, (3,)),
    ("i32", "Int32", -100000, (2, 3)),
    ("u32", "UInt32", 4000000000, (3,)),
    ("i64", "Int64", 9007199254740993, (3,)),  # 2**53 + 1: not representable as a float64
    ("u64", "UInt64", 18446744073709551557, (3,)),
    ("bool", "Boolean", True, (2, 3)),
]


def _feedthrough_vars() -> tuple[Var, ...]:
    out: list[Var] = []
    for key, typ, start, versions in _FEED:
        discrete = None if typ.startswith("Float") else "discrete"
        zero: Any = False if typ == "Boolean" else 0
        out += [
            Var(f"{key}_in", typ, "input", discrete, None, zero, fmi=versions),
            Var(f"{key}_par", typ, "parameter", "tunable", "exact", start, fmi=versions),
            Var(f"{key}_out", typ, "output", discrete, "calculated",
                depends=(f"{key}_in",), fmi=versions),
        ]  # fmt: skip
    out += [
        Var("enum_in", "Enumeration", "input", "discrete", None, 2),
        Var("enum_out", "Enumeration", "output", "discrete", "calculated", depends=("enum_in",)),
        Var("str_par", "String", "parameter", "fixed", "exact", "hello"),
        Var("bin_par", "Binary", "parameter", "fixed", "exact", b"\x01\x02\x03", fmi=(3,)),
        Var("str_len", "Int32", "output", "discrete", "calculated", depends=()),
        Var("bin_len", "Int32", "output", "discrete", "calculated", depends=(), fmi=(3,)),
    ]
    return tuple(out)


MODELS = {
    m.name: m
    for m in (
        Model(
            "dahlquist",
            "Dahlquist test equation der(x) = -k x (explicit Euler)",
            (
                Var("x", "Float64", "output", "continuous", "exact", 1.0, depends=()),
                Var("der_x", "Float64", "local", "continuous", "calculated"),
                Var("k", "Float64", "parameter", "fixed", "exact", 1.0),
            ),
            stop=10.0,
            step=0.125,
        ),
        Model(
            "bouncing",
            "a bouncing ball with events",
            (
                Var("h", "Float64", "output", "continuous", "exact", 1.0, depends=(), unit="m"),
                Var("v", "Float64", "output", "continuous", "exact", 0.0, depends=(), unit="m/s"),
                Var("g", "Float64", "parameter", "fixed", "exact", 9.81, unit="m/s2"),
                Var("e", "Float64", "parameter", "tunable", "exact", 0.7),
                Var("v_min", "Float64", "local", "constant", "exact", 0.1, unit="m/s"),
                Var("der_v", "Float64", "local", "continuous", "calculated", unit="m/s2"),
                Var("bounces", "Int32", "output", "discrete", "exact", 0, depends=()),
            ),
            stop=3.0,
            step=1 / 64,
        ),
        Model(
            "stair",
            "an Int32 counter that asks to terminate at t_end",
            (
                Var("counter", "Int32", "output", "discrete", "exact", 1, depends=()),
                Var("t_end", "Float64", "parameter", "fixed", "exact", 9.0, unit="s"),
            ),
            stop=10.0,
            step=0.2,
        ),
        Model(
            "ramp",
            "a Float64 ramp that asks to terminate at t_end",
            (
                Var("level", "Float64", "output", "continuous", "exact", 0.0, depends=()),
                Var("t_end", "Float64", "parameter", "fixed", "exact", 0.5, unit="s"),
            ),
            stop=1.0,
            step=0.0625,
        ),
        Model("feedthrough", "every variable type, out = in + par", _feedthrough_vars()),
        Model(
            "integrator",
            "der(x) = gain u, du = gain u; gain from resources/gain.txt",
            (
                Var("u", "Float64", "input", "continuous", None, 0.0),
                Var("x", "Float64", "output", "continuous", "exact", 0.0, depends=()),
                Var("du", "Float64", "output", "continuous", "calculated", depends=("u",)),
                Var("sum", "Float64", "output", "continuous", "calculated", depends=("u", "x")),
                Var("gain", "Float64", "local", "fixed", "calculated"),
            ),
            resources={"gain.txt": "2.5\n"},
        ),
        Model(
            "statespace",
            "der(x) = A x + B u, y = C x with array variables",
            (
                Var("n", "UInt64", "structuralParameter", "fixed", "exact", 3, fmi=(3,)),
                Var(
                    "A",
                    "Float64",
                    "parameter",
                    "fixed",
                    "exact",
                    (-1.0, 0.5, 0.0, 0.0, -2.0, 1.0, 0.25, 0.0, -0.5),
                    dims=("n", "n"),
                ),
                Var(
                    "B",
                    "Float64",
                    "parameter",
                    "fixed",
                    "exact",
                    (1.0, 0.0, 0.0, 1.0, 0.5, 0.5),
                    dims=("n", 2),
                ),
                Var(
                    "C",
                    "Float64",
                    "parameter",
                    "fixed",
                    "exact",
                    (1.0, 0.0, 0.0, 0.0, 1.0, 1.0),
                    dims=(2, "n"),
                ),
                Var("x0", "Float64", "parameter", "fixed", "exact", (1.0, 2.0, 3.0), dims=("n",)),
                Var("u", "Float64", "input", "continuous", None, (0.0, 0.0), dims=(2,)),
                Var("x", "Float64", "local", "continuous", "calculated", dims=("n",)),
                Var("y", "Float64", "output", "continuous", "calculated", dims=(2,), depends=()),
            ),  # fmt: skip
            stop=2.0,
            step=0.0625,
        ),
        Model(
            "clocked",
            "a time-based periodic input clock counting its ticks",
            (
                Var("tick", "Clock", "input", "discrete", None, interval=0.5),
                Var("ticks", "Int32", "output", "discrete", "exact", 0, depends=(), clocks="tick"),
            ),
            fmi=(3,),
        ),
        Model(
            "stepper",
            "x = its own time; refuses long steps, pending FMI 2 steps, early FMI 3 returns",
            (
                Var("x", "Float64", "output", "continuous", "exact", 0.0, depends=()),
                Var("pieces", "Int32", "output", "discrete", "exact", 0, depends=()),
                Var("h_max", "Float64", "parameter", "fixed", "exact", 1.0),
                Var("pending_polls", "Int32", "parameter", "fixed", "exact", 0),
                Var("early_every", "Float64", "parameter", "fixed", "exact", 0.0),
                Var("ignore_allowed", "Boolean", "parameter", "fixed", "exact", False),
            ),
            capabilities={
                2: {"canRunAsynchronuously": "true"},
                3: {"mightReturnEarlyFromDoStep": "true"},
            },
        ),
        Model(
            "texts",
            "String and Binary ports: text in and out, a text state",
            (
                Var("str_in", "String", "input", "discrete", None, "a"),
                Var("str_par", "String", "parameter", "fixed", "exact", "-b"),
                Var("str_out", "String", "output", "discrete", "calculated", depends=("str_in",)),
                Var("label", "String", "output", "discrete", "exact", "step 0", depends=()),
                Var("bin_in", "Binary", "input", "discrete", None, b"\x01\x02", fmi=(3,)),
                Var(
                    "bin_out",
                    "Binary",
                    "output",
                    "discrete",
                    "calculated",
                    depends=("bin_in",),
                    fmi=(3,),
                ),
            ),  # fmt: skip
        ),
    )
}
