//! `mwmr.RobotModel`: the nominal robot model of `mwmr_model` on NumPy arrays.

use mwmr_model::nalgebra::{Dim, Matrix, RawStorage, Vector3};
use mwmr_model::{
    Integrator, Plant, PlantSettings, RobotModel, RobotParams, State, UncertaintyMode, WheelSpeeds,
};
use numpy::PyArray1;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{array, float_vector, json_to_py, py_to_json};
use crate::errors::{Kind, model_err};

/// A matrix as a row-major NumPy array of its shape.
pub(crate) fn matrix<'py, R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    py: Python<'py>,
    m: &Matrix<f64, R, C, S>,
) -> PyResult<Bound<'py, PyAny>> {
    let (rows, cols) = m.shape();
    let mut data = Vec::with_capacity(rows * cols);
    for i in 0..rows {
        for j in 0..cols {
            data.push(m[(i, j)]);
        }
    }
    array(py, data, &[rows, cols])
}

/// The entries of a 1-D array-like of length `N`; `ModelError` naming `what` otherwise.
/// NaN and infinite entries are a `ModelError` too: the model would return NaN for them.
fn fixed<const N: usize>(value: &Arg<'_>, what: &str, layout: &str) -> PyResult<[f64; N]> {
    let values = float_vector(value, what)?;
    let values = <[f64; N]>::try_from(values.as_slice()).map_err(|_| {
        Kind::Model.err(format!(
            "`{what}` must have {N} entries ({layout}), found {}",
            values.len()
        ))
    })?;
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(Kind::Model.err(format!(
            "`{what}[{i}]` must be a finite number, found {}",
            values[i]
        )));
    }
    Ok(values)
}

/// A finite angle argument.
fn theta_arg(theta: f64) -> PyResult<f64> {
    if theta.is_finite() {
        Ok(theta)
    } else {
        Err(Kind::Model.err(format!("`theta` must be a finite number, found {theta}")))
    }
}

/// A result that overflowed (finite but huge inputs) is a `ModelError` naming the inputs, never
/// an array of NaN or infinities.
fn finite_out<'a>(values: &'a [f64], inputs: &str) -> PyResult<&'a [f64]> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(values)
    } else {
        Err(Kind::Model.err(format!(
            "the result is not finite: {inputs} too large for the model"
        )))
    }
}

/// An array-like argument, converted by [`fixed`] (which names it in errors).
type Arg<'py> = Bound<'py, PyAny>;

const STATE: &str = "x, y, theta, q1..q4 wheel speeds";
const WHEELS: &str = "one per wheel";
const BODY: &str = "v_x, v_y, omega";

fn state_arg(value: &Arg<'_>) -> PyResult<State> {
    Ok(State::from_array(fixed::<7>(value, "state", STATE)?))
}

fn wheels_arg(value: &Arg<'_>, what: &str) -> PyResult<WheelSpeeds> {
    Ok(WheelSpeeds::from(fixed::<4>(value, what, WHEELS)?))
}

fn body_arg(value: &Arg<'_>, what: &str) -> PyResult<Vector3<f64>> {
    Ok(Vector3::from(fixed::<3>(value, what, BODY)?))
}

fn state_out<'py>(py: Python<'py>, state: &State, inputs: &str) -> PyResult<Bound<'py, PyAny>> {
    vector_out(py, &state.to_array(), inputs)
}

fn vector_out<'py>(py: Python<'py>, v: &[f64], inputs: &str) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_slice(py, finite_out(v, inputs)?).into_any())
}

fn integrator(name: &str) -> PyResult<Integrator> {
    match name {
        "semi_implicit_euler" => Ok(Integrator::SemiImplicitEuler),
        "explicit_euler" => Ok(Integrator::ExplicitEuler),
        other => Err(Kind::Model.err(format!(
            "unknown integrator `{other}`: expected `semi_implicit_euler` or `explicit_euler`"
        ))),
    }
}

/// `RobotParams` from Table 1 with the entries of `params` overriding, read through serde so
/// that unknown names and wrong types are reported as in a scenario's `[robot]` section.
pub(crate) fn params_from(params: Option<&Bound<'_, PyDict>>) -> PyResult<RobotParams> {
    let Some(params) = params else {
        return Ok(RobotParams::default());
    };
    let json = py_to_json(params.as_any(), "params")?;
    serde_json::from_value::<RobotParams>(json).map_err(|e| {
        let message = format!("invalid robot parameters: {e}");
        if e.to_string().starts_with("invalid type") {
            PyTypeError::new_err(message)
        } else {
            Kind::Model.err(message)
        }
    })
}

/// The nominal model of one mecanum-wheeled robot (§2.1, eqs (2)–(15), Table 1).
///
/// The state is ``(x, y, theta, q1, q2, q3, q4)``: the world-frame pose (m, m, rad) and the four
/// wheel speeds (rad/s); torques are ``(u1, u2, u3, u4)`` (N·m). ``params`` overrides entries of
/// Table 1 by name (see :attr:`params` for the names).
#[pyclass(module = "mwmr", name = "RobotModel", frozen)]
#[derive(Debug)]
pub(crate) struct PyRobotModel {
    model: RobotModel,
    /// The nominal plant (no uncertainty, no disturbance), for `step` with a `dt`.
    plant: Plant,
}

#[pymethods]
impl PyRobotModel {
    #[new]
    #[pyo3(signature = (params = None))]
    fn new(params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let params = params_from(params)?;
        let model = RobotModel::new(params).map_err(|e| model_err(&e))?;
        let mut settings = PlantSettings {
            substeps: 1,
            ..PlantSettings::default()
        };
        settings.uncertainty.mode = UncertaintyMode::None;
        let plant = Plant::new(model.clone(), &settings, 0).map_err(|e| model_err(&e))?;
        Ok(Self { model, plant })
    }

    /// The parameters (Table 1 names and values, SI units) as a dict.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let json = serde_json::to_value(self.model.params())
            .map_err(|e| Kind::Model.err(format!("cannot write the parameters: {e}")))?;
        json_to_py(py, &json)
    }

    /// Sampling period ``t_s`` (s): the length of one :meth:`step` without ``dt``.
    #[getter]
    fn sample_time(&self) -> f64 {
        self.model.params().sample_time
    }

    /// Inverse kinematics ``J`` (4, 3) of eq (4): wheel speeds from the body velocity.
    #[getter]
    fn jacobian<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        matrix(py, self.model.jacobian())
    }

    /// ``J⁺`` (3, 4) of eqs (5)/(7): body velocity from the wheel speeds.
    #[getter]
    fn jacobian_pinv<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        matrix(py, self.model.jacobian_pinv())
    }

    /// Inertia matrix ``M_n`` (4, 4) of eq (14).
    #[getter]
    fn mass_matrix<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        matrix(py, self.model.mass_matrix())
    }

    /// ``M_n⁻¹`` (4, 4).
    #[getter]
    fn mass_matrix_inv<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        matrix(py, self.model.mass_matrix_inv())
    }

    /// Viscous friction ``H_n`` (4, 4) of eq (10).
    #[getter]
    fn viscous_matrix<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        matrix(py, self.model.viscous_matrix())
    }

    /// ``J_A = J_z R_w² / (16 (a + b)²)`` of eq (14).
    #[getter]
    fn j_a(&self) -> f64 {
        self.model.j_a()
    }

    /// ``J_B = m R_w² / 8`` of eq (14).
    #[getter]
    fn j_b(&self) -> f64 {
        self.model.j_b()
    }

    /// Wheel mass ``m_w = 2 J_w / R_w²`` (kg).
    #[getter]
    fn wheel_mass(&self) -> f64 {
        self.model.wheel_mass()
    }

    /// Maximum static friction ``f = μ m_w g`` (N).
    #[getter]
    fn friction_force(&self) -> f64 {
        self.model.friction_force()
    }

    /// Time derivative of ``state`` under ``torque`` (used as given, not saturated):
    /// ``(ẋ, ẏ, θ̇) = T(θ) J⁺ q̇`` (8) and ``q̈ = M_n⁻¹ (u − H_n R_w² q̇ − F(q̇) R_w)`` (13).
    fn derivative<'py>(
        &self,
        py: Python<'py>,
        state: Arg<'py>,
        torque: Arg<'py>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let s = state_arg(&state)?;
        let u = wheels_arg(&torque, "torque")?;
        state_out(py, &self.model.derivative(&s, &u), "`state` or `torque`")
    }

    /// The state after one step under ``torque`` (saturated to the torque limits first).
    ///
    /// With ``dt=None``: one sampling period ``t_s`` of the prediction model ``f(·)`` of the
    /// DMPC problem (25)/(27), integrated by ``integrator`` (``"semi_implicit_euler"``, the
    /// default, or ``"explicit_euler"``). With ``dt`` (s): one classical Runge–Kutta (RK4) step
    /// of length ``dt`` of the nominal plant, the integrator of the simulation without model
    /// uncertainty or disturbance (``integrator`` is not used then).
    #[pyo3(signature = (state, torque, dt = None, *, integrator = "semi_implicit_euler"))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        state: Arg<'py>,
        torque: Arg<'py>,
        dt: Option<f64>,
        integrator: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let s = state_arg(&state)?;
        let u = wheels_arg(&torque, "torque")?;
        let method = self::integrator(integrator)?;
        let next = match dt {
            None => self.model.predict(&s, &u, method),
            Some(dt) if dt.is_finite() && dt > 0.0 => self.plant.advance(&s, &u, 0.0, dt),
            Some(dt) => {
                return Err(
                    Kind::Model.err(format!("`dt` must be a finite number > 0, found {dt}"))
                );
            }
        };
        state_out(py, &next, "`state`, `torque` or `dt`")
    }

    /// Body-frame velocity ``(v_x, v_y, ω) = J⁺ q̇`` (6) of the wheel speeds ``q_dot`` (4,).
    fn body_velocity<'py>(&self, py: Python<'py>, q_dot: Arg<'py>) -> PyResult<Bound<'py, PyAny>> {
        let q = wheels_arg(&q_dot, "q_dot")?;
        vector_out(py, self.model.body_velocity(&q).as_slice(), "`q_dot`")
    }

    /// World-frame velocity ``T(θ) J⁺ q̇`` (8).
    fn world_velocity<'py>(
        &self,
        py: Python<'py>,
        theta: f64,
        q_dot: Arg<'py>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let theta = theta_arg(theta)?;
        let q = wheels_arg(&q_dot, "q_dot")?;
        vector_out(
            py,
            self.model.world_velocity(theta, &q).as_slice(),
            "`q_dot`",
        )
    }

    /// Wheel speeds ``J ẋ_b`` (3) for a body-frame velocity (3,).
    fn wheel_speeds_for_body_velocity<'py>(
        &self,
        py: Python<'py>,
        velocity: Arg<'py>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let v = body_arg(&velocity, "velocity")?;
        let w = self.model.wheel_speeds_for_body_velocity(&v);
        vector_out(py, w.as_slice(), "`velocity`")
    }

    /// Wheel speeds for a world-frame velocity (3,) at heading ``theta``.
    fn wheel_speeds_for_world_velocity<'py>(
        &self,
        py: Python<'py>,
        theta: f64,
        velocity: Arg<'py>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let theta = theta_arg(theta)?;
        let v = body_arg(&velocity, "velocity")?;
        let w = self.model.wheel_speeds_for_world_velocity(theta, &v);
        vector_out(py, w.as_slice(), "`velocity`")
    }

    /// Wheel accelerations ``q̈`` of eq (13) for wheel speeds and torque (not saturated).
    fn wheel_accelerations<'py>(
        &self,
        py: Python<'py>,
        q_dot: Arg<'py>,
        torque: Arg<'py>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let q = wheels_arg(&q_dot, "q_dot")?;
        let u = wheels_arg(&torque, "torque")?;
        let a = self.model.wheel_accelerations(&q, &u);
        vector_out(py, a.as_slice(), "`q_dot` or `torque`")
    }

    /// The torque clamped to ``[torque_min, torque_max]``.
    fn saturate<'py>(&self, py: Python<'py>, torque: Arg<'py>) -> PyResult<Bound<'py, PyAny>> {
        let u = wheels_arg(&torque, "torque")?;
        vector_out(py, self.model.saturate(&u).as_slice(), "`torque`")
    }

    /// Kinetic energy (9) of ``state`` (J).
    fn kinetic_energy(&self, state: Arg<'_>) -> PyResult<f64> {
        let e = self.model.kinetic_energy(&state_arg(&state)?);
        Ok(finite_out(&[e], "`state`")?[0])
    }

    fn __repr__(&self) -> String {
        let p = self.model.params();
        format!(
            "RobotModel(mass={:?}, wheel_radius={:?}, half_length={:?}, half_width={:?}, sample_time={:?})",
            p.mass, p.wheel_radius, p.half_length, p.half_width, p.sample_time
        )
    }
}
