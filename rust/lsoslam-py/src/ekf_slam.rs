//! `EkfSlam`: joint-state EKF-SLAM, and `pcrb`, the posterior Cramér-Rao bound of the pose.

use lsoslam_core::bounds::{pcrb_interruptible, TrueRun};
use lsoslam_core::ekf_slam::{EkfAssociation, EkfSlam, EkfUpdateReport};
use lsoslam_core::fastslam::MaximumLikelihood;
use lsoslam_core::{Control, Noise2, Pose, VehicleModel, DEFAULT_NOISE_DT};
use nalgebra::{DMatrix, DVector};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::busy::Exclusive;
use crate::convert::{
    array1, controls, cov2_array, cov3_array, matrix, observation_log, observation_set,
    observations_with_lags, point_array, points, pose_array, rows, vector,
};
use crate::errors::{value_error, IntoPyResult};
use crate::interrupt::detach_interruptible;
use crate::params::Params;

/// The association, its parameters read through `p` with the core's defaults (Bailey's
/// gates); the gates are checked whichever association is chosen.
fn association(p: &mut Params<'_>) -> PyResult<EkfAssociation> {
    let d = MaximumLikelihood::default();
    let name: String = p.get(
        "data_association",
        "known".to_owned(),
        "\"known\" or \"ml\"",
    )?;
    let gate_reject = p.number("gate_reject", d.gate_reject)?;
    let gate_augment = p.number("gate_augment", d.gate_augment)?;
    MaximumLikelihood::new(gate_reject, gate_augment)
        .validate()
        .py_err()?;
    match name.as_str() {
        "known" => Ok(EkfAssociation::Known),
        "ml" => Ok(EkfAssociation::MaximumLikelihood {
            gate_reject,
            gate_augment,
        }),
        other => Err(value_error(format!(
            "data_association: expected \"known\" or \"ml\", got {other:?}"
        ))),
    }
}

/// The core's default parameters of EKF-SLAM (its association's), by name.
#[pyfunction]
pub fn ekf_slam_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let mut p = Params::defaults(py);
    association(&mut p)?;
    noise_dt(&mut p)?;
    Ok(p.values())
}

/// The period (s) the motion noise refers to (see `Noise2::covariance_over`).
fn noise_dt(p: &mut Params<'_>) -> PyResult<f64> {
    p.number("noise_dt", DEFAULT_NOISE_DT)
}

fn noise(name: &'static str, s: [f64; 2]) -> PyResult<Noise2> {
    Noise2::new(name, s[0], s[1]).py_err()
}

fn dmatrix_array<'py>(py: Python<'py>, p: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((p.nrows(), p.ncols()), |(i, j)| p[(i, j)]).into_pyarray(py)
}

fn ids_array<'py>(py: Python<'py>, ids: &[u64]) -> Bound<'py, PyArray1<i64>> {
    PyArray1::from_vec(py, ids.iter().map(|&i| i as i64).collect())
}

fn report_dict<'py>(py: Python<'py>, r: &EkfUpdateReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("n_updated", r.n_updated)?;
    d.set_item("n_new", r.n_new)?;
    d.set_item("n_discarded", r.n_discarded)?;
    d.set_item("n_skipped", r.n_skipped)?;
    Ok(d)
}

fn parse_ids(a: &PyReadonlyArray1<'_, i64>, name: &str) -> PyResult<Vec<u64>> {
    a.as_array()
        .iter()
        .enumerate()
        .map(|(k, &id)| {
            u64::try_from(id)
                .map_err(|_| value_error(format!("{name}: row {k}: expected an id >= 0, got {id}")))
        })
        .collect()
}

/// Joint-state EKF-SLAM. Every method validates all its input before changing any state.
#[pyclass(name = "EkfSlam", module = "lsoslam._core", frozen)]
pub struct PyEkfSlam {
    /// Held by `run` for the whole call; every other method refuses while it is.
    inner: Exclusive<EkfSlam<VehicleModel>>,
}

#[pymethods]
impl PyEkfSlam {
    /// EKF-SLAM over the named vehicle model with the models in force and `params`
    /// (`data_association`, `gate_reject`, `gate_augment`; missing ones take the defaults).
    #[new]
    #[pyo3(signature = (motion_noise, observation_noise, wheelbase, start_pose, motion_model, motion_params, params))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        motion_noise: [f64; 2],
        observation_noise: [f64; 2],
        wheelbase: f64,
        start_pose: [f64; 3],
        motion_model: &str,
        motion_params: Option<&Bound<'_, PyDict>>,
        params: Bound<'_, PyDict>,
    ) -> PyResult<Self> {
        let mut p = Params::reading(params);
        let association = association(&mut p)?;
        let noise_dt = noise_dt(&mut p)?;
        p.finish("EkfSlam")?;
        let model = crate::models::vehicle_model(motion_model, wheelbase, motion_params)?;
        let inner = EkfSlam::new(
            model,
            noise("motion_noise", motion_noise)?,
            noise("observation_noise", observation_noise)?,
            Pose::new(start_pose[0], start_pose[1], start_pose[2]),
            association,
        )
        .and_then(|f| f.with_noise_dt(noise_dt))
        .py_err()?;
        Ok(Self {
            inner: Exclusive::new("EkfSlam", inner),
        })
    }

    /// Predicts through one control step of `dt` seconds.
    fn predict(&self, control: PyReadonlyArray1<'_, f64>, dt: f64) -> PyResult<()> {
        let [v, g] = vector::<2>(&control, "control")?;
        self.inner.lock()?.predict(&Control::new(v, g), dt).py_err()
    }

    /// Incorporates observations `(K, 3)` rows `[range, bearing, id]`; returns a report.
    fn update<'py>(
        &self,
        py: Python<'py>,
        observations: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let set = observation_set(&observations, "observations")?;
        let report = self.inner.lock()?.update(&set).py_err()?;
        report_dict(py, &report)
    }

    /// Runs a whole log (resets first); returns the per-step outputs as a dict. Runs without
    /// the GIL; a signal whose handler raises (Ctrl-C) stops it between steps and leaves the
    /// filter reset. Meanwhile every other method refuses (the filter is busy).
    #[pyo3(signature = (controls_, dts, observations, observation_lags=None))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        controls_: PyReadonlyArray2<'py, f64>,
        dts: PyReadonlyArray1<'py, f64>,
        observations: PyReadonlyArray2<'py, f64>,
        observation_lags: Option<PyReadonlyArray1<'py, f64>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let controls = controls(&controls_, "controls")?;
        let dts: Vec<f64> = dts.as_array().to_vec();
        let observations = observations_with_lags(&observations, observation_lags.as_ref())?;
        let mut inner = self.inner.lock()?;
        let inner = &mut *inner;
        let out = detach_interruptible(py, |cancel| {
            inner.run_interruptible(&controls, &dts, &observations, cancel)
        })?;
        let d = PyDict::new(py);
        d.set_item("estimates", pose_array(py, &out.estimates)?)?;
        d.set_item("covariances", cov3_array(py, &out.covariances)?)?;
        d.set_item("landmark_ids", ids_array(py, &out.map.ids))?;
        d.set_item("landmarks", point_array(py, &out.map.means)?)?;
        d.set_item(
            "landmark_covariances",
            cov2_array(py, &out.map.covariances)?,
        )?;
        d.set_item("nis", array1(py, out.nis))?;
        d.set_item(
            "nis_steps",
            PyArray1::from_vec(py, out.nis_steps.iter().map(|&s| s as i64).collect()),
        )?;
        d.set_item("totals", report_dict(py, &out.totals)?)?;
        Ok(d)
    }

    /// Back to the start pose with zero covariance and an empty map.
    fn reset(&self) -> PyResult<()> {
        self.inner.lock()?.reset();
        Ok(())
    }

    /// Raises the busy error if a `run()` on another thread holds the filter (for the
    /// Python wrapper's calls that replace the core object rather than mutate it).
    fn check_idle(&self) -> PyResult<()> {
        self.inner.lock().map(drop)
    }

    /// Replaces the joint state: `state (3 + 2L,)`, `cov (3 + 2L, 3 + 2L)`, `ids (L,)`.
    fn set_state(
        &self,
        state: PyReadonlyArray1<'_, f64>,
        cov: PyReadonlyArray2<'_, f64>,
        ids: PyReadonlyArray1<'_, i64>,
    ) -> PyResult<()> {
        let x = DVector::from_iterator(state.as_array().len(), state.as_array().iter().copied());
        let c = cov.as_array();
        let p = DMatrix::from_fn(c.nrows(), c.ncols(), |i, j| c[(i, j)]);
        let ids = parse_ids(&ids, "ids")?;
        self.inner.lock()?.set_state(x, p, ids).py_err()
    }

    /// The pose estimate (3,).
    #[getter]
    fn estimate<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(array1(py, self.inner.lock()?.pose().as_slice().to_vec()))
    }

    /// The pose covariance (3, 3).
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix(py, &self.inner.lock()?.pose_covariance())
    }

    /// The joint state (3 + 2L,).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(array1(py, self.inner.lock()?.state().as_slice().to_vec()))
    }

    /// The joint covariance (3 + 2L, 3 + 2L).
    #[getter]
    fn state_covariance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(dmatrix_array(py, self.inner.lock()?.covariance()))
    }

    /// The map as `(ids (L,), means (L, 2), covariances (L, 2, 2))`.
    #[allow(clippy::type_complexity)]
    fn map<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(
        Bound<'py, PyArray1<i64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray3<f64>>,
    )> {
        let m = self.inner.lock()?.map();
        Ok((
            ids_array(py, &m.ids),
            point_array(py, &m.means)?,
            cov2_array(py, &m.covariances)?,
        ))
    }
}

/// The posterior Cramér-Rao bound of the pose after every step, `(T, 3, 3)`.
#[pyfunction]
#[pyo3(signature = (motion_model, wheelbase, motion_params, start_pose, true_poses, true_controls, dts, observations, landmark_ids, landmarks, motion_noise, observation_noise, noise_dt=DEFAULT_NOISE_DT))]
#[allow(clippy::too_many_arguments)]
pub fn pcrb<'py>(
    py: Python<'py>,
    motion_model: &str,
    wheelbase: f64,
    motion_params: Option<&Bound<'py, PyDict>>,
    start_pose: [f64; 3],
    true_poses: PyReadonlyArray2<'py, f64>,
    true_controls: PyReadonlyArray2<'py, f64>,
    dts: PyReadonlyArray1<'py, f64>,
    observations: PyReadonlyArray2<'py, f64>,
    landmark_ids: PyReadonlyArray1<'py, i64>,
    landmarks: PyReadonlyArray2<'py, f64>,
    motion_noise: [f64; 2],
    observation_noise: [f64; 2],
    noise_dt: f64,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let model = crate::models::vehicle_model(motion_model, wheelbase, motion_params)?;
    let poses: Vec<Pose> = rows::<3>(&true_poses, "true_poses")?
        .into_iter()
        .map(|[x, y, h]| Pose::new(x, y, h))
        .collect();
    let controls = controls(&true_controls, "true_controls")?;
    let dts: Vec<f64> = dts.as_array().to_vec();
    let obs: Vec<(usize, u64)> = observation_log(&observations, "observations")?
        .into_iter()
        .map(|o| (o.step, o.id))
        .collect();
    let ids = parse_ids(&landmark_ids, "landmark_ids")?;
    let lms = points(&landmarks, "landmarks")?;
    let q = noise("motion_noise", motion_noise)?;
    let r = noise("observation_noise", observation_noise)?;
    let truth = TrueRun {
        start_pose: Pose::new(start_pose[0], start_pose[1], start_pose[2]),
        poses: &poses,
        controls: &controls,
        dts: &dts,
        observations: &obs,
        landmark_ids: &ids,
        landmarks: &lms,
    };
    let bound = detach_interruptible(py, |cancel| {
        pcrb_interruptible(&model, &truth, q, noise_dt, r, cancel)
    })?;
    cov3_array(py, &bound)
}
