"""The generic swarm on Python callables."""

from __future__ import annotations

import numpy as np
import pytest

import mwmr

SHIFT = np.array([1.5, -2.0, 0.5])


def sphere(x: np.ndarray) -> float:
    return float(np.sum((x - SHIFT) ** 2))


def sphere_batch(xs: np.ndarray) -> np.ndarray:
    return np.sum((xs - SHIFT) ** 2, axis=1)


def test_finds_the_shifted_sphere_optimum() -> None:
    r = mwmr.pso_minimize(sphere, [-5.0] * 3, [5.0] * 3, seed=1)
    np.testing.assert_allclose(r.x, SHIFT, atol=1e-3)
    assert r.fun == pytest.approx(0.0, abs=1e-6)
    assert r.fun == pytest.approx(sphere(r.x))
    assert r.evaluations == 50 * 100
    assert r.history.shape == (100,)
    assert np.all(np.diff(r.history) <= 0.0)
    assert r.status == "max_iterations"
    assert r["x"] is not None and r["fun"] == r.fun


def test_batch_form_finds_it_too_and_sees_whole_swarms() -> None:
    shapes: list[tuple[int, ...]] = []

    def fun(xs: np.ndarray) -> np.ndarray:
        shapes.append(xs.shape)
        return sphere_batch(xs)

    r = mwmr.pso_minimize(fun, [-5.0] * 3, [5.0] * 3, particles=30, iterations=80, batch=True)
    np.testing.assert_allclose(r.x, SHIFT, atol=1e-2)
    assert shapes[0] == (30, 3)
    assert r.evaluations == 30 * 80


def test_both_forms_agree_and_are_reproducible() -> None:
    a = mwmr.pso_minimize(sphere, [-5.0] * 3, [5.0] * 3, seed=4, iterations=20)
    b = mwmr.pso_minimize(sphere_batch, [-5.0] * 3, [5.0] * 3, seed=4, iterations=20, batch=True)
    np.testing.assert_array_equal(a.x, b.x)
    c = mwmr.pso_minimize(sphere, [-5.0] * 3, [5.0] * 3, seed=5, iterations=20)
    assert not np.array_equal(a.x, c.x)


def test_options_and_warm_starts() -> None:
    r = mwmr.pso_minimize(
        sphere,
        [-5.0] * 3,
        [5.0] * 3,
        particles=10,
        iterations=2,
        x0=SHIFT,
        w_max=0.7,
        gbest_update="sequential",
    )
    assert r.fun == pytest.approx(0.0, abs=1e-12)
    assert np.all((r.x >= -5.0) & (r.x <= 5.0))


def test_an_exception_in_fun_propagates_unchanged() -> None:
    calls = 0

    class Boom(Exception):
        pass

    def fun(x: np.ndarray) -> float:
        nonlocal calls
        calls += 1
        if calls == 7:
            raise Boom("seventh")
        return sphere(x)

    with pytest.raises(Boom, match="seventh"):
        mwmr.pso_minimize(fun, [-1.0], [1.0])
    assert calls == 7  # no call after the failure
    with pytest.raises(ZeroDivisionError):
        mwmr.pso_minimize(lambda xs: 1 / 0, [-1.0], [1.0], batch=True)


def test_bad_costs_from_fun() -> None:
    with pytest.raises(TypeError):
        mwmr.pso_minimize(lambda x: "cheap", [-1.0], [1.0])
    with pytest.raises(ValueError, match="returned 1 costs"):
        mwmr.pso_minimize(lambda xs: np.zeros(1), [-1.0] * 2, [1.0] * 2, batch=True)
    r = mwmr.pso_minimize(lambda x: float("nan"), [-1.0], [1.0], iterations=3)
    assert r.status == "no_finite_cost"
    assert r.fun == float("inf")


def test_bad_bounds_and_options_raise_pso_error() -> None:
    for lower, upper, match in [
        ([1.0], [-1.0], "lower"),
        ([0.0, 0.0], [1.0], "upper"),
        ([], [], "empty"),
        ([float("nan")], [1.0], "finite"),
    ]:
        with pytest.raises(mwmr.PsoError, match=match) as info:
            mwmr.pso_minimize(sphere, lower, upper)
        assert isinstance(info.value, ValueError) and isinstance(info.value, mwmr.MwmrError)
    with pytest.raises(mwmr.PsoError, match="particles"):
        mwmr.pso_minimize(sphere, [0.0], [1.0], particles=0)
    with pytest.raises(mwmr.PsoError, match="unknown field"):
        mwmr.pso_minimize(sphere, [0.0], [1.0], inertia=3)
    with pytest.raises(mwmr.PsoError, match="parallel"):
        mwmr.pso_minimize(sphere, [0.0], [1.0], parallel=True)
    with pytest.raises(TypeError):
        mwmr.pso_minimize(42, [0.0], [1.0])  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        mwmr.pso_minimize(sphere, "low", [1.0])  # type: ignore[arg-type]


def test_huge_budgets_are_refused_not_allocated() -> None:
    with pytest.raises(mwmr.PsoError, match="iterations"):
        mwmr.pso_minimize(sphere, [-5.0] * 3, [5.0] * 3, iterations=10**12)
    with pytest.raises(mwmr.PsoError, match="particles"):
        mwmr.pso_minimize(sphere, [-5.0] * 3, [5.0] * 3, particles=10**11)
