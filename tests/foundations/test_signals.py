"""Tests of pwaopt.signals: the thesis's excitation and reference signals."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pwaopt import signals as sg


def test_uniform_range_shape_and_seed():
    u = sg.uniform(1000, -2.0, 2.0, random_state=0)
    assert u.shape == (1000,)
    assert u.min() >= -2.0 and u.max() < 2.0
    np.testing.assert_array_equal(u, sg.uniform(1000, -2.0, 2.0, random_state=0))
    assert not np.array_equal(u, sg.uniform(1000, -2.0, 2.0, random_state=1))
    assert sg.uniform(10, 0, 1, n_inputs=2, random_state=0).shape == (10, 2)
    rng = np.random.default_rng(3)
    assert sg.uniform(5, 0, 1, random_state=rng).shape == (5,)
    with pytest.raises(ValueError, match="high must be >= low"):
        sg.uniform(5, 1.0, 0.0)
    with pytest.raises(TypeError, match="n must be an integer"):
        sg.uniform(5.5, 0.0, 1.0)
    with pytest.raises(ValueError, match="n must be >= 0"):
        sg.uniform(-1, 0.0, 1.0)


def test_sinusoidal_test_inputs():
    t = np.arange(50)
    np.testing.assert_allclose(sg.input_3_23(50), 7 * (np.sin(np.pi * t / 10) + np.sin(np.pi * t / 20)))
    np.testing.assert_allclose(sg.input_3_26(50), np.sin(2 * np.pi * t / 10) + np.sin(2 * np.pi * t / 25))
    np.testing.assert_allclose(sg.input_3_26(10, start=40), sg.input_3_26(50)[40:])


def test_chapter4_references():
    t = np.arange(200)
    np.testing.assert_allclose(sg.reference_4_15(200), 4 * np.sin(2 * np.pi * t / 10) + 4 * np.sin(2 * np.pi * t / 25))
    np.testing.assert_allclose(sg.reference_4_21(200), np.sin(2 * np.pi * t / 10) + np.sin(2 * np.pi * t / 50))
    np.testing.assert_allclose(sg.reference_4_27(200), np.sin(2 * np.pi * t / 20) + np.sin(2 * np.pi * t / 100))
    s = 0.1 * t  # arm references: t in seconds at 10 Hz
    np.testing.assert_allclose(sg.reference_4_28(200), 1.5 * np.sin(2 * np.pi * 0.05 * s) + np.pi)
    np.testing.assert_allclose(
        sg.reference_4_29(200), np.sin(2 * np.pi * 0.03 * s) + 0.8 * np.sin(2 * np.pi * 0.1 * s + np.pi / 3) + np.pi
    )


def test_arm_references_chapter3():
    s = 0.1 * np.arange(1000)
    np.testing.assert_allclose(
        sg.reference_3_51(1000), 0.7 * np.sin(2 * np.pi * 0.02 * s) + 0.8 * np.sin(2 * np.pi * 0.2 * s) + np.pi
    )
    r = sg.reference_3_49(4000, random_state=0)
    base = (
        0.6 * np.sin(2 * np.pi * 0.01 * 0.1 * np.arange(4000))
        + 0.5 * np.sin(2 * np.pi * 0.1 * 0.1 * np.arange(4000))
        + 0.3 * np.sin(2 * np.pi * 0.4 * 0.1 * np.arange(4000) + np.pi / 3)
        + np.pi
    )
    eps = r - base
    assert eps.min() >= -0.4 and eps.max() <= 0.4 and eps.std() > 0.2
    np.testing.assert_array_equal(r, sg.reference_3_49(4000, random_state=0))


def test_motor_signals():
    u = sg.motor_chirp()
    assert u.shape == (4000,)  # 8 frequencies x 10 s x 50 Hz
    assert np.max(np.abs(u)) <= 5.0 and np.max(np.abs(u)) > 4.9
    seg = u[:500]  # 0.1 Hz for 10 s: one period
    np.testing.assert_allclose(seg, 5 * np.sin(2 * np.pi * 0.1 * 0.02 * np.arange(500)))
    st = sg.motor_stairs()
    np.testing.assert_allclose(np.unique(st), 0.5 * np.arange(1, 11))
    assert st.shape == (2000,) and np.all(np.diff(st) >= 0)
    ss = sg.motor_sine_stairs()
    assert ss.shape == (1500,)
    np.testing.assert_allclose(ss[:500], np.sin(2 * np.pi * 0.02 * np.arange(500)), atol=1e-12)
    np.testing.assert_allclose(ss[1000:].mean(), 4.0, atol=1e-9)


def test_square_wave():
    w = sg.square_wave(40)
    np.testing.assert_array_equal(w[:10], 1.0)
    np.testing.assert_array_equal(w[10:20], -1.0)
    np.testing.assert_array_equal(w[20:], np.r_[np.ones(10), -np.ones(10)])
    w2 = sg.square_wave(8, period=4, low=0.0, high=2.0)
    np.testing.assert_array_equal(w2, [2, 2, 0, 0, 2, 2, 0, 0])
    with pytest.raises(ValueError, match="period"):
        sg.square_wave(8, period=1)


def test_signals_are_fresh_arrays():
    a = sg.input_3_26(5)
    a[:] = 0
    assert np.any(sg.input_3_26(5) != 0)
    assert sg.reference_4_15(0).shape == (0,)


# --------------------------------------------------------------------------- reference specifications
@pytest.mark.parametrize("name", sg.NAMED_REFERENCES)
def test_parse_reference_by_equation_number(name):
    func = getattr(sg, "reference_" + name.replace(".", "_"))
    if name == "3.49":  # random (its eps(t) is drawn unseeded): only the length is fixed
        assert sg.parse_reference(name, 30).shape == (30,)
    else:
        np.testing.assert_allclose(sg.parse_reference(f" {name} ", 50), func(50))


def test_parse_reference_generated_waves():
    sq = sg.parse_reference("square:2:10", 20)
    assert set(sq) == {-2.0, 2.0} and sq[0] == 2.0 and sq[5] == -2.0
    np.testing.assert_array_equal(sq, sg.square_wave(20, period=10, low=-2.0, high=2.0))
    np.testing.assert_allclose(sg.parse_reference("sine:1:4", 4), [0, 1, 0, -1], atol=1e-12)
    np.testing.assert_allclose(sg.parse_reference("const:0.5", 3), 0.5)


@pytest.mark.parametrize("bad", ["4.99", "square:1", "square:a:b", "sine:1:1", "wave:1:2", "x.csv",
                                 "square:1:2.5", "const:nan", "const:1_000", "sine:0x10:4", ""])
def test_parse_reference_refuses_malformed_specs(bad):
    with pytest.raises(ValueError):
        sg.parse_reference(bad, 10)


def test_parse_reference_checks_steps():
    with pytest.raises(ValueError, match="steps must be >= 2"):
        sg.parse_reference("4.21", 1)
    with pytest.raises(TypeError, match="steps must be an integer"):
        sg.parse_reference("4.21", 2.5)


def test_parse_reference_reads_a_csv_column(tmp_path):
    path = tmp_path / "ref.csv"
    path.write_text("t,r\n0,1.5\n1,-0.5\n2,2\n")
    assert sg.reference_file(f"{path}:r") == path and sg.reference_file("4.21") is None
    np.testing.assert_array_equal(sg.parse_reference(f"{path}:r", 99), [1.5, -0.5, 2.0])
    with pytest.raises(ValueError, match="FILE.csv:COLUMN"):
        sg.parse_reference(str(path), 10)
    with pytest.raises(ValueError, match="nope"):
        sg.parse_reference(f"{path}:nope", 10)
    with pytest.raises(FileNotFoundError):
        sg.parse_reference(f"{tmp_path / 'missing.csv'}:r", 10)


@given(st.floats(0.01, 100), st.integers(2, 50), st.integers(2, 200))
def test_parse_reference_sine_amplitude_and_period(amp, period, steps):
    r = sg.parse_reference(f"sine:{amp!r}:{period}", steps)
    assert r.shape == (steps,) and np.all(np.abs(r) <= amp * (1 + 1e-12))
    if steps > period:
        np.testing.assert_allclose(r[period:], r[:-period], atol=1e-9 * amp)


def test_motor_inputs_refuse_bad_levels_and_frequencies():
    from pwaopt.exceptions import DataError

    with pytest.raises(DataError, match="levels holds 1 NaN"):
        sg.motor_stairs(levels=[np.nan, 1.0])
    with pytest.raises(DataError, match="levels must be 1-D"):
        sg.motor_stairs(levels=[[1.0, 2.0], [3.0, 4.0]])
    with pytest.raises(DataError, match="levels needs at least one level"):
        sg.motor_stairs(levels=[])
    with pytest.raises(DataError, match="frequencies needs at least one frequency"):
        sg.motor_chirp(frequencies=())
