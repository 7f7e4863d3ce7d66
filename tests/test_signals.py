"""Reference sources: values against closed forms, derivatives against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.units.signals import Constant, FourierSeries, Sinusoid, Table


def central(unit, key, t, h=1e-5):
    return (unit.compute(t + h)[key] - unit.compute(t - h)[key]) / (2 * h)


def test_sinusoid_closed_form_and_derivatives():
    u = Sinusoid("s", size=3)
    u.setup({"amplitude": [1.0, 2.0, 3.0], "omega": 0.5, "phase": [0, 1, 2], "offset": 0.1}, 0)
    t = 1.7
    out = u.compute(t)
    np.testing.assert_allclose(out["y"], 0.1 + np.array([1, 2, 3]) * np.sin(0.5 * t + np.arange(3)))
    np.testing.assert_allclose(out["y_dot"], central(u, "y", t), rtol=1e-8)
    np.testing.assert_allclose(out["y_ddot"], central(u, "y_dot", t), rtol=1e-8)


def test_fourier_series_is_eq_5_47():
    rng = np.random.default_rng(0)
    s, c, x0 = rng.normal(size=(2, 3)), rng.normal(size=(2, 3)), rng.normal(size=2)
    u = FourierSeries("f", size=2, harmonics=3)
    u.setup({"omega0": 0.12, "s": s.ravel(), "c": c.ravel(), "x0": x0}, 0)
    t, w = 4.2, 0.12 * np.arange(1, 4)
    expected = (s * np.sin(w * t) / w).sum(1) - (c * np.cos(w * t) / w).sum(1) + x0
    out = u.compute(t)
    np.testing.assert_allclose(out["y"], expected, rtol=1e-13)
    np.testing.assert_allclose(out["y_dot"], central(u, "y", t), rtol=1e-7)
    np.testing.assert_allclose(out["y_ddot"], central(u, "y_dot", t), rtol=1e-6)


def test_table_interpolates_holds_and_rejects_bad_files(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("time,a,b\n0,0,10\n1,2,10\n3,2,4\n")
    u = Table("t", path)
    u.setup({}, 0)
    assert u.compute(0.5)["y"].tolist() == [1.0, 10.0]
    assert u.compute(2.0)["y"].tolist() == [2.0, 7.0]
    assert u.compute(2.0)["y_dot"].tolist() == [0.0, -3.0]
    assert u.compute(-1.0)["y"].tolist() == [0.0, 10.0] and u.compute(9.0)["y"].tolist() == [2, 4]
    path.write_text("time,a\n0,1\n0,2\n1,3\n")
    with pytest.raises(ValueError, match="increase strictly"):
        Table("t", path)
    with pytest.raises(ValueError, match="no column"):
        path.write_text("time,a\n0,1\n1,2\n")
        Table("t", path, columns=["b"])


def test_constant():
    u = Constant("c", size=2)
    u.setup({"value": [1.5, -2.0]}, 0)
    u.do_step(0, 1)
    assert u.get_outputs()["y"].tolist() == [1.5, -2.0]
