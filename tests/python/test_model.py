"""The robot model against an independent NumPy implementation of §2.1 with Table 1's values."""

from __future__ import annotations

import numpy as np
import pytest

import mwmr

# Table 1.
M, TS, RW, JZ, JW, A, B, LAM, MU, G = 5.0, 0.025, 0.05, 0.01875, 0.000625, 0.145, 0.145, 0.2, 0.1, 9.8
L = A + B


def rotation(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])  # (2)


J = np.array([[1, -1, -L], [1, 1, L], [1, 1, -L], [1, -1, L]]) / RW  # (4)
J_PINV = RW / 4 * np.array(
    [[1, 1, 1, 1], [-1, 1, 1, -1], [-1 / L, 1 / L, -1 / L, 1 / L]]
)  # (7)
JA = JZ * RW**2 / (16 * L**2)
JB = M * RW**2 / 8
D = JA + JB + JW
M_N = np.array(
    [
        [D, -JA, JA, JB - JA],
        [-JA, D, JB - JA, JA],
        [JA, JB - JA, D, -JA],
        [JB - JA, JA, -JA, D],
    ]
)  # (14)
H_N = LAM * np.eye(4)
M_W = 2 * JW / RW**2  # J_w = m_w R_w^2 / 2
F = MU * M_W * G  # f = mu m_w g


def derivative(state: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(8) and (13) solved for the wheel accelerations (wheel speeds non-zero)."""
    pose, q_dot = state[:3], state[3:]
    pose_dot = rotation(pose[2]) @ J_PINV @ q_dot
    q_ddot = np.linalg.solve(M_N, u - H_N @ q_dot * RW**2 - F * np.sign(q_dot) * RW)
    return np.concatenate([pose_dot, q_ddot])


def rk4(state: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    k1 = derivative(state, u)
    k2 = derivative(state + 0.5 * dt * k1, u)
    k3 = derivative(state + 0.5 * dt * k2, u)
    k4 = derivative(state + dt * k3, u)
    return state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


# Wheel speeds large enough that no wheel reverses within a sampling period (where the static
# friction's sign changes and the reference RK4 below would not apply).
STATE = np.array([0.3, -1.2, 0.7, 20.0, -15.0, 25.0, 18.0])
TORQUE = np.array([0.05, -0.02, 0.04, 0.01])


@pytest.fixture(scope="module")
def model() -> mwmr.RobotModel:
    return mwmr.RobotModel()


def test_matrices_are_the_papers(model: mwmr.RobotModel) -> None:
    np.testing.assert_allclose(model.jacobian, J, rtol=1e-14)
    np.testing.assert_allclose(model.jacobian_pinv, J_PINV, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(model.jacobian_pinv, np.linalg.pinv(J), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(model.jacobian_pinv @ model.jacobian, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(model.mass_matrix, M_N, rtol=1e-14)
    np.testing.assert_allclose(model.mass_matrix_inv, np.linalg.inv(M_N), rtol=1e-10)
    np.testing.assert_allclose(model.viscous_matrix, H_N, rtol=1e-14)
    assert model.j_a == pytest.approx(JA, rel=1e-14)
    assert model.j_b == pytest.approx(JB, rel=1e-14)
    assert model.wheel_mass == pytest.approx(M_W, rel=1e-14)
    assert model.friction_force == pytest.approx(F, rel=1e-14)
    assert model.sample_time == pytest.approx(TS)
    for m in (model.jacobian, model.jacobian_pinv, model.mass_matrix):
        assert m.dtype == np.float64


def test_params_are_table_1(model: mwmr.RobotModel) -> None:
    p = model.params
    assert p["mass"] == pytest.approx(M)
    assert p["wheel_radius"] == pytest.approx(RW)
    assert p["inertia_z"] == pytest.approx(JZ)
    assert p["half_length"] == pytest.approx(A)
    assert p["half_width"] == pytest.approx(B)


def test_derivative_is_eqs_8_and_13(model: mwmr.RobotModel) -> None:
    got = model.derivative(STATE, TORQUE)
    assert got.shape == (7,) and got.dtype == np.float64
    np.testing.assert_allclose(got, derivative(STATE, TORQUE), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(
        model.wheel_accelerations(STATE[3:], TORQUE), derivative(STATE, TORQUE)[3:], rtol=1e-12
    )
    np.testing.assert_allclose(
        model.world_velocity(STATE[2], STATE[3:]), rotation(STATE[2]) @ J_PINV @ STATE[3:]
    )


def test_kinematics_round_trip(model: mwmr.RobotModel) -> None:
    body = np.array([0.4, -0.2, 0.9])
    q = model.wheel_speeds_for_body_velocity(body)
    np.testing.assert_allclose(q, J @ body, rtol=1e-14)
    np.testing.assert_allclose(model.body_velocity(q), body, rtol=1e-12)
    world = np.array([0.1, 0.5, -0.3])
    q = model.wheel_speeds_for_world_velocity(1.1, world)
    np.testing.assert_allclose(model.world_velocity(1.1, q), world, rtol=1e-12, atol=1e-14)


def test_step_with_dt_is_one_rk4_step_of_the_nominal_plant(model: mwmr.RobotModel) -> None:
    dt = 1e-3
    np.testing.assert_allclose(model.step(STATE, TORQUE, dt), rk4(STATE, TORQUE, dt), rtol=1e-12)


def test_step_without_dt_is_one_prediction_period(model: mwmr.RobotModel) -> None:
    explicit = model.step(STATE, TORQUE, integrator="explicit_euler")
    # Explicit Euler: the pose moves with the wheel speeds at the start of the period.
    expected_pose = STATE[:3] + TS * rotation(STATE[2]) @ J_PINV @ STATE[3:]
    np.testing.assert_allclose(explicit[:3], expected_pose, rtol=1e-12)
    semi = model.step(STATE, TORQUE)
    np.testing.assert_allclose(semi[3:], explicit[3:], rtol=1e-14)
    # One period of the fine RK4 plant agrees with the prediction to first order in t_s.
    fine = STATE
    for _ in range(100):
        fine = rk4(fine, TORQUE, TS / 100)
    np.testing.assert_allclose(semi, fine, atol=5e-2)


def test_torque_is_saturated_in_step(model: mwmr.RobotModel) -> None:
    big = np.array([50.0, -50.0, 50.0, -50.0])
    limit = model.params["torque_max"]
    np.testing.assert_allclose(model.saturate(big), np.clip(big, -limit, limit))
    np.testing.assert_allclose(
        model.step(STATE, big, 1e-3), model.step(STATE, model.saturate(big), 1e-3)
    )


def test_params_override_table_1() -> None:
    heavy = mwmr.RobotModel({"mass": 10.0})
    assert heavy.params["mass"] == 10.0
    assert heavy.j_b == pytest.approx(10.0 * RW**2 / 8)


def test_bad_parameters_and_arguments_raise(model: mwmr.RobotModel) -> None:
    with pytest.raises(mwmr.ModelError, match="mass"):
        mwmr.RobotModel({"mass": -1.0})
    with pytest.raises(mwmr.ModelError, match="unknown field"):
        mwmr.RobotModel({"weight": 1.0})
    with pytest.raises(TypeError):
        mwmr.RobotModel({"mass": "heavy"})  # type: ignore[dict-item]
    with pytest.raises(mwmr.ModelError, match="state") as info:
        model.derivative(np.zeros(6), TORQUE)
    assert isinstance(info.value, ValueError)
    with pytest.raises(mwmr.ModelError, match="torque"):
        model.step(STATE, np.zeros(3))
    with pytest.raises(mwmr.ModelError, match="dt"):
        model.step(STATE, TORQUE, -1.0)
    with pytest.raises(mwmr.ModelError, match="integrator"):
        model.step(STATE, TORQUE, integrator="leapfrog")
    with pytest.raises(TypeError):
        model.derivative("state", TORQUE)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        model.step(STATE, np.zeros((2, 4)))
