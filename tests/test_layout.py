"""The layout table of a step-function vector: ports, symbols, packing and the errors that stop
a part from landing in another's slot (controllers/layout.py)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from controllers import registry
from controllers.layout import Field, Layout, LayoutError

LAYOUT = Layout(
    "demo parameter",
    (
        Field("dt", 1, "s", "sample period", 0.001),
        Field("a", 6, "N.m", "six values", 2.0),
        Field("b", 6, "rad", "six more", (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)),
        Field("k", 3, "", "computed by the factory", None),
    ),
)


def test_slices_follow_the_table_order():
    assert LAYOUT.size == 16
    assert LAYOUT.slices == {
        "dt": slice(0, 1),
        "a": slice(1, 7),
        "b": slice(7, 13),
        "k": slice(13, 16),
    }


def test_resolve_applies_computed_then_overrides_and_names_bad_ones():
    values = LAYOUT.resolve({"a": 5.0}, {"k": [7.0, 8.0, 9.0]})
    np.testing.assert_array_equal(values["a"], np.full(6, 5.0))
    np.testing.assert_array_equal(values["k"], [7.0, 8.0, 9.0])
    with pytest.raises(LayoutError, match=r"unknown demo parameter\(s\) \['c', 'z'\]"):
        LAYOUT.resolve({"z": 1.0, "c": 2.0}, {"k": 0.0})
    with pytest.raises(LayoutError, match="'b' needs 1 or 6 values, got 2"):
        LAYOUT.resolve({"b": [1.0, 2.0]}, {"k": 0.0})
    with pytest.raises(ValueError, match="no default computed for"):
        LAYOUT.resolve({})


def test_ports_pack_and_unpack_round_trip():
    values = LAYOUT.resolve({}, {"k": [1.0, 2.0, 3.0]})
    ports = LAYOUT.ports(values)
    assert [(p.name, p.size, p.unit) for p in ports] == [
        ("dt", 1, "s"),
        ("a", 6, "N.m"),
        ("b", 6, "rad"),
        ("k", 3, ""),
    ]
    vector = LAYOUT.pack(values)
    np.testing.assert_array_equal(vector, np.concatenate([p.start_value() for p in ports]))
    back = LAYOUT.unpack(vector)
    np.testing.assert_array_equal(back["b"], [1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    with pytest.raises(LayoutError, match="has 3 values, expected 16"):
        LAYOUT.unpack(np.zeros(3))


def test_split_is_the_hand_slicing_and_compose_checks_every_part():
    p = LAYOUT.symbol("p")
    parts = LAYOUT.split(p)
    assert ca.is_equal(parts["dt"], p[0]) and parts["dt"].shape == (1, 1)
    assert ca.is_equal(parts["b"], p[7:13])
    rebuilt = LAYOUT.compose(k=parts["k"], b=parts["b"], a=parts["a"], dt=parts["dt"])
    assert ca.is_equal(rebuilt, p, 1)
    with pytest.raises(LayoutError, match=r"missing parts \['k'\]"):
        LAYOUT.compose(dt=parts["dt"], a=parts["a"], b=parts["b"])
    with pytest.raises(LayoutError, match="'a' has 3 entries, expected 6"):
        LAYOUT.compose(dt=parts["dt"], a=parts["k"], b=parts["b"], k=parts["k"])


def test_every_controller_names_its_state_and_packs_its_defaults():
    for name, factory in registry.available().items():
        step = factory()
        assert step.state, name
        assert sum(p.size for p in step.state) == step.n_x, name
        np.testing.assert_array_equal(
            np.concatenate([p.start_value() for p in step.state]),
            np.asarray(step.initial_state),
            err_msg=name,
        )
