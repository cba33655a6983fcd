//! `ParticleFilter`: FastSLAM 1.0 / 2.0 over the bicycle model.

use lsoslam_core::fastslam::map::GivenMap;
use lsoslam_core::fastslam::{
    FeatureManagement, FilterState, FilterStats, Landmark, MaximumLikelihood, OnDegenerate,
    Particle, UpdateReport, Weighting,
};
use lsoslam_core::{
    Control, FilterConfig, ParticleFilter, Pose, Proposal, ResamplingScheme, VehicleModel,
};
use numpy::{PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::busy::Exclusive;
use crate::convert::{
    array1, controls, cov2_array, cov3_array, matrix, observation_set, observations_with_lags,
    point_array, pose_array, vector,
};
use crate::errors::{value_error, IntoPyResult};
use crate::interrupt::detach_interruptible;
use crate::params::{Params, Recorded};

fn proposal(name: &str) -> PyResult<Proposal> {
    match name {
        "fastslam1" => Ok(Proposal::Motion),
        "fastslam2" => Ok(Proposal::Optimal),
        other => Err(value_error(format!(
            "algorithm: expected \"fastslam1\" or \"fastslam2\", got {other:?}"
        ))),
    }
}

/// A particle filter. Every method validates all its input before changing any state.
#[pyclass(name = "ParticleFilter", module = "lsoslam._core", frozen)]
pub struct PyParticleFilter {
    /// Held by `run` for the whole call; every other method refuses while it is.
    inner: Exclusive<ParticleFilter<VehicleModel>>,
    parameters: Recorded,
}

/// The filter's configuration, every parameter read through `p` with the core's default.
fn filter_config(
    proposal: Proposal,
    p: &mut Params<'_>,
    max_range: f64,
    field_of_view: f64,
) -> PyResult<FilterConfig> {
    let d = FilterConfig::new(proposal);
    let ml = MaximumLikelihood::default();
    let sigma = |n: &lsoslam_core::Noise2| [n.sigma()[0], n.sigma()[1]];
    let start = d.start_pose();
    let n_particles = p.int("n_particles", d.n_particles())?;
    let seed = p.seed(d.seed())?;
    let resampling: ResamplingScheme = p.choice("resampling", d.resampling())?;
    let neff_threshold = p.number("neff_threshold", d.neff_threshold())?;
    let motion_noise = p.numbers("motion_noise", sigma(&d.motion_noise()))?;
    let noise_dt = p.number("noise_dt", d.noise_dt())?;
    let observation_noise = p.numbers("observation_noise", sigma(&d.observation_noise()))?;
    let start_pose = p.numbers("start_pose", [start[0], start[1], start[2]])?;
    let threads: Option<usize> = p.get("n_threads", d.threads(), "an integer >= 1 or None")?;
    let weighting: Weighting = p.choice("weighting", d.weighting())?;
    let optimizer = p
        .object("optimizer")?
        .map(|o| crate::optimizer::swarm_step(&o))
        .transpose()?;
    let swarm_fitness = p.choice("swarm_fitness", d.swarm_fitness())?;
    let association: String = p.get("data_association", "known".to_owned(), "a string")?;
    let gate_reject = p.number("gate_reject", ml.gate_reject)?;
    let gate_augment = p.number("gate_augment", ml.gate_augment)?;
    let new_landmark_log_likelihood: Option<f64> = p.get(
        "new_landmark_log_likelihood",
        ml.new_landmark_log_likelihood,
        "a real number or None",
    )?;
    let search_radius = p.number("search_radius", ml.search_radius)?;
    let management = feature_management(p, max_range, field_of_view)?;
    let on_degenerate: OnDegenerate = p.choice("on_degenerate", d.on_degenerate())?;
    let landmark_map = given_map(p)?;
    let config = d
        .with_n_particles(n_particles)
        .and_then(|c| c.with_neff_threshold(neff_threshold))
        .and_then(|c| c.with_motion_noise(motion_noise[0], motion_noise[1]))
        .and_then(|c| c.with_noise_dt(noise_dt))
        .and_then(|c| c.with_observation_noise(observation_noise[0], observation_noise[1]))
        .and_then(|c| c.with_start_pose(Pose::new(start_pose[0], start_pose[1], start_pose[2])))
        .and_then(|c| c.with_threads(threads))
        .py_err()?
        .with_seed(seed)
        .with_resampling(resampling)
        .with_weighting(weighting)
        .with_optimizer(optimizer)
        .with_swarm_fitness(swarm_fitness)
        .with_on_degenerate(on_degenerate)
        .with_landmark_map(landmark_map);
    // The association's parameters are checked whichever association is chosen, so a wrong
    // value is never silently ignored.
    let ml = MaximumLikelihood {
        new_landmark_log_likelihood,
        search_radius,
        ..MaximumLikelihood::new(gate_reject, gate_augment)
    };
    ml.validate().py_err()?;
    let config = match association.as_str() {
        "known" => config,
        "ml" => config.with_ml_association(ml).py_err()?,
        other => {
            return Err(value_error(format!(
                "data_association: expected \"known\" or \"ml\", got {other:?}"
            )))
        }
    };
    config.with_feature_management(management).py_err()
}

/// `landmark_map`: None, or `(ids (M,) int64, positions (M, 2))`; `landmark_map_covariance`:
/// a variance (m^2) for every landmark (default 0: fixed) or `(M, 2, 2)` covariances. The
/// core validates the values ([`GivenMap::new`]); shapes are checked here.
fn given_map(p: &mut Params<'_>) -> PyResult<Option<GivenMap>> {
    let map = p.object("landmark_map")?;
    let cov = p.object("landmark_map_covariance")?;
    if cov.is_none() {
        p.record("landmark_map_covariance", 0.0)?;
    }
    let Some(map) = map else {
        let zero = cov
            .as_ref()
            .is_none_or(|c| c.extract::<f64>().is_ok_and(|v| v == 0.0));
        if !zero {
            return Err(value_error(
                "landmark_map_covariance: applies only with a landmark_map, got one without",
            ));
        }
        return Ok(None);
    };
    let expected = "landmark_map: expected (ids (M,) of integers >= 0, positions (M, 2))";
    let shown = || map.repr().map(|r| r.to_string()).unwrap_or_default();
    let (ids, positions): (PyReadonlyArray1<'_, i64>, PyReadonlyArray2<'_, f64>) = map
        .extract()
        .map_err(|_| value_error(format!("{expected}, got {}", shown())))?;
    let ids = ids
        .as_array()
        .iter()
        .enumerate()
        .map(|(k, &id)| {
            u64::try_from(id).map_err(|_| {
                value_error(format!(
                    "landmark_map: row {k}: expected an id >= 0, got {id}"
                ))
            })
        })
        .collect::<PyResult<Vec<u64>>>()?;
    let means = crate::convert::points(&positions, "landmark_map positions")?;
    let given = match cov {
        None => GivenMap::isotropic(ids, means, 0.0),
        Some(c) => match c.extract::<f64>() {
            Ok(variance) => GivenMap::isotropic(ids, means, variance),
            Err(_) => {
                let covs: numpy::PyReadonlyArray3<'_, f64> = c.extract().map_err(|_| {
                    value_error(
                        "landmark_map_covariance: expected a variance (m^2) or an (M, 2, 2)                          array",
                    )
                })?;
                let a = covs.as_array();
                if a.shape() != [means.len(), 2, 2] {
                    return Err(value_error(format!(
                        "landmark_map_covariance: expected shape ({}, 2, 2), got {:?}",
                        means.len(),
                        a.shape()
                    )));
                }
                let covs = (0..means.len())
                    .map(|k| nalgebra::Matrix2::from_fn(|r, c| a[[k, r, c]]))
                    .collect();
                GivenMap::new(ids, means, covs)
            }
        },
    };
    given.py_err().map(Some)
}

/// `feature_management`: False or None (off), True (the defaults for this sensor) or a dict
/// overriding some of `max_range`, `field_of_view`, `initial`, `seen`, `missed`,
/// `delete_below`.
fn feature_management(
    p: &mut Params<'_>,
    max_range: f64,
    field_of_view: f64,
) -> PyResult<Option<FeatureManagement>> {
    let expected = "feature_management: expected True, False or a dict with keys among \
                    max_range, field_of_view, initial, seen, missed, delete_below";
    let Some(value) = p.object("feature_management")? else {
        return Ok(None);
    };
    let mut fm = FeatureManagement::new(max_range, field_of_view);
    if let Ok(flag) = value.cast::<pyo3::types::PyBool>() {
        let on = flag.is_true();
        p.record("feature_management", on)?;
        return Ok(on.then_some(fm));
    }
    let dict = value.cast::<PyDict>().map_err(|_| {
        value_error(format!(
            "{expected}, got {}",
            crate::errors::shown_repr(&value)
        ))
    })?;
    let mut q = Params::reading(dict.clone());
    fm.max_range = q.number("max_range", fm.max_range)?;
    fm.field_of_view = q.number("field_of_view", fm.field_of_view)?;
    fm.initial = q.number("initial", fm.initial)?;
    fm.seen = q.number("seen", fm.seen)?;
    fm.missed = q.number("missed", fm.missed)?;
    fm.delete_below = q.number("delete_below", fm.delete_below)?;
    q.finish("feature_management")?;
    p.record("feature_management", q.values())?;
    Ok(Some(fm))
}

/// The core's default parameters of the particle filter `algorithm`, by name.
#[pyfunction]
pub fn filter_defaults<'py>(py: Python<'py>, algorithm: &str) -> PyResult<Bound<'py, PyDict>> {
    let mut p = Params::defaults(py);
    filter_config(
        proposal(algorithm)?,
        &mut p,
        f64::INFINITY,
        std::f64::consts::TAU,
    )?;
    Ok(p.values())
}

/// `state[key]` as a `T`; a missing key or another type is a one-line `ValueError` naming
/// the key, what was expected and what was got.
fn field<'py, T: pyo3::conversion::FromPyObjectOwned<'py>>(
    state: &Bound<'py, PyDict>,
    key: &str,
    expected: &str,
) -> PyResult<T> {
    let value = state
        .get_item(key)?
        .ok_or_else(|| value_error(format!("state: missing {key:?}")))?;
    value.extract().map_err(|_| {
        value_error(format!(
            "state.{key}: expected {expected}, got {}",
            shown(&value)
        ))
    })
}

/// A value as a state error shows it: an array's dtype and shape, else its type and (short)
/// repr.
fn shown(value: &Bound<'_, PyAny>) -> String {
    if let Ok(a) = value.cast::<numpy::PyUntypedArray>() {
        use numpy::PyUntypedArrayMethods;
        let dtype = a.dtype().str().map(|s| s.to_string()).unwrap_or_default();
        return format!("an array of dtype {dtype} and shape {:?}", a.shape());
    }
    let repr = crate::errors::shown_repr(value);
    format!(
        "{} {repr}",
        value
            .get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_default()
    )
}

fn report_dict<'py>(py: Python<'py>, report: &UpdateReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("n_known", report.n_known)?;
    d.set_item("n_new", report.n_new)?;
    d.set_item("neff", report.neff)?;
    d.set_item("resampled", report.resampled)?;
    d.set_item("degenerate", report.degenerate)?;
    Ok(d)
}

#[pymethods]
impl PyParticleFilter {
    /// A filter of `algorithm` (`"fastslam1"` or `"fastslam2"`) with `params` (missing ones
    /// take the core's defaults), over the named vehicle model; `max_range` and
    /// `field_of_view` are the sensor's, the defaults of feature management.
    #[new]
    #[pyo3(signature = (algorithm, params, motion_model, wheelbase, motion_params=None, max_range=f64::INFINITY, field_of_view=std::f64::consts::TAU))]
    fn new(
        algorithm: &str,
        params: Bound<'_, PyDict>,
        motion_model: &str,
        wheelbase: f64,
        motion_params: Option<&Bound<'_, PyDict>>,
        max_range: f64,
        field_of_view: f64,
    ) -> PyResult<Self> {
        let mut p = Params::reading(params);
        let config = filter_config(proposal(algorithm)?, &mut p, max_range, field_of_view)?;
        p.finish("the particle filters")?;
        let model = crate::models::vehicle_model(motion_model, wheelbase, motion_params)?;
        let inner = ParticleFilter::new(config, model).py_err()?;
        Ok(Self {
            inner: Exclusive::new("ParticleFilter", inner),
            parameters: Recorded::of(&p),
        })
    }

    /// Every parameter as the core read it (defaults filled in).
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.parameters.copy(py)
    }

    /// Predicts through one control step `[speed, steer]` of `dt` seconds.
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
        d.set_item("neff", array1(py, out.neff))?;
        d.set_item(
            "neff_steps",
            PyArray1::from_vec(py, out.neff_steps.iter().map(|&s| s as i64).collect()),
        )?;
        d.set_item("resampled", PyArray1::from_vec(py, out.resampled))?;
        d.set_item(
            "landmark_ids",
            PyArray1::from_vec(py, out.map.ids.iter().map(|&i| i as i64).collect()),
        )?;
        d.set_item("landmarks", point_array(py, &out.map.means)?)?;
        d.set_item(
            "landmark_covariances",
            cov2_array(py, &out.map.covariances)?,
        )?;
        d.set_item(
            "swarm_history",
            crate::convert::matrix_rows(
                py,
                out.swarm.iter().map(|(k, s)| {
                    [
                        *k as f64,
                        s.iteration as f64,
                        s.best_fitness,
                        s.mean_fitness,
                        s.diversity,
                    ]
                }),
                out.swarm.len(),
            )?,
        )?;
        d.set_item("resamples", out.stats.resamples)?;
        d.set_item("degenerate_resets", out.stats.degenerate_resets)?;
        d.set_item("skipped_ekf_steps", out.stats.skipped_ekf_steps)?;
        Ok(d)
    }

    /// The filter's mutable state as a dict of arrays (for pickling), with its format
    /// `version`. FastSLAM 2.0 applies its pending prediction first (see the core's
    /// `ParticleFilter::state`).
    fn get_state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let st = self.inner.lock()?.state();
        let d = PyDict::new(py);
        d.set_item("version", st.version)?;
        let poses: Vec<Pose> = st.particles.iter().map(|p| p.pose).collect();
        d.set_item("poses", pose_array(py, &poses)?)?;
        d.set_item(
            "pose_covs",
            cov3_array(
                py,
                &st.particles.iter().map(|p| p.pose_cov).collect::<Vec<_>>(),
            )?,
        )?;
        d.set_item(
            "map_sizes",
            PyArray1::from_vec(
                py,
                st.particles.iter().map(|p| p.map.len() as i64).collect(),
            ),
        )?;
        let landmarks: Vec<&Landmark> = st.particles.iter().flat_map(|p| p.map.iter()).collect();
        d.set_item(
            "landmark_means",
            point_array(py, &landmarks.iter().map(|l| l.mean).collect::<Vec<_>>())?,
        )?;
        d.set_item(
            "landmark_covs",
            cov2_array(py, &landmarks.iter().map(|l| l.cov).collect::<Vec<_>>())?,
        )?;
        d.set_item(
            "landmark_evidence",
            array1(py, landmarks.iter().map(|l| l.evidence).collect()),
        )?;
        d.set_item("log_weights", array1(py, st.log_weights.clone()))?;
        d.set_item(
            "association_ids",
            PyArray1::from_vec(py, st.association_ids.clone()),
        )?;
        d.set_item("draws", st.draws)?;
        d.set_item("resample_draws", st.resample_draws)?;
        let s = st.stats;
        d.set_item(
            "stats",
            (
                s.weighted_updates,
                s.resamples,
                s.degenerate_resets,
                s.skipped_ekf_steps,
            ),
        )?;
        Ok(d)
    }

    /// Restores a state dict from [`get_state`]. The format version is checked first (a dict
    /// without one is version 1, from before versioning), so a state of another version
    /// fails with both versions named whatever its other keys. Then the particle count
    /// (the configuration's) and the shapes, before any allocation; the core checks the
    /// values (finite, covariances symmetric positive semi-definite, finite evidence) and
    /// names the field and particle of the first bad one.
    fn set_state(&self, state: &Bound<'_, PyDict>) -> PyResult<()> {
        let mut inner = self.inner.lock()?;
        let version: u32 = match state.get_item("version")? {
            Some(v) => v.extract().map_err(|_| {
                value_error(format!(
                    "state.version: expected an integer >= 1, got {}",
                    shown(&v)
                ))
            })?,
            None => 1,
        };
        FilterState::check_version(version).py_err()?;
        let poses: PyReadonlyArray2<'_, f64> = field(state, "poses", "a float64 array (N, 3)")?;
        let pose_covs: numpy::PyReadonlyArray3<'_, f64> =
            field(state, "pose_covs", "a float64 array (N, 3, 3)")?;
        let map_sizes: PyReadonlyArray1<'_, i64> =
            field(state, "map_sizes", "an int64 array (N,)")?;
        let landmark_means: PyReadonlyArray2<'_, f64> =
            field(state, "landmark_means", "a float64 array (L, 2)")?;
        let landmark_covs: numpy::PyReadonlyArray3<'_, f64> =
            field(state, "landmark_covs", "a float64 array (L, 2, 2)")?;
        let landmark_evidence: PyReadonlyArray1<'_, f64> =
            field(state, "landmark_evidence", "a float64 array (L,)")?;
        let log_weights: PyReadonlyArray1<'_, f64> =
            field(state, "log_weights", "a float64 array (N,)")?;
        let association_ids: PyReadonlyArray1<'_, u64> =
            field(state, "association_ids", "a uint64 array")?;
        let draws: u64 = field(state, "draws", "an integer in [0, 2**64)")?;
        let resample_draws: u64 = field(state, "resample_draws", "an integer in [0, 2**64)")?;
        let stats: (u64, u64, u64, u64) = field(state, "stats", "four integers in [0, 2**64)")?;
        // Sizes first, from the arrays' shapes and before any allocation: a tampered state
        // (a broadcast array of 1e9 rows, map sizes summing past 2**63) must fail here, not
        // abort the process in an allocation.
        let configured = inner.config().n_particles();
        let n = poses.as_array().nrows();
        if n != configured || n > lsoslam_core::fastslam::MAX_PARTICLES {
            return Err(value_error(format!(
                "state.poses: expected {configured} particles (the filter's n_particles), got {n}"
            )));
        }
        let rows = landmark_means.as_array().nrows();
        let total = map_sizes.as_array().iter().try_fold(0usize, |sum, &s| {
            usize::try_from(s)
                .ok()
                .and_then(|s| sum.checked_add(s))
                .filter(|&t| t <= rows)
        });
        if total != Some(rows) {
            return Err(value_error(format!(
                "state: expected non-negative map_sizes summing to the {rows} rows of \
                 landmark_means"
            )));
        }
        let (weights, ids) = (
            log_weights.as_array().len(),
            association_ids.as_array().len(),
        );
        if weights != n || ids > rows {
            return Err(value_error(format!(
                "state: expected {n} log_weights and at most {rows} association_ids, got \
                 {weights} and {ids}"
            )));
        }
        let poses = crate::convert::rows::<3>(&poses, "poses")?;
        let covs = pose_covs.as_array();
        let sizes = map_sizes.as_array();
        let means = crate::convert::rows::<2>(&landmark_means, "landmark_means")?;
        let lcovs = landmark_covs.as_array();
        let evidence = landmark_evidence.as_array();
        if covs.shape() != [n, 3, 3]
            || sizes.len() != n
            || lcovs.shape() != [means.len(), 2, 2]
            || evidence.len() != means.len()
        {
            return Err(value_error("state: inconsistent array shapes"));
        }
        let mut particles = Vec::with_capacity(n);
        let mut k = 0usize;
        for (i, [x, y, h]) in poses.into_iter().enumerate() {
            let mut p = Particle::new(Pose::new(x, y, h));
            p.pose_cov = nalgebra::Matrix3::from_fn(|r, c| covs[[i, r, c]]);
            let map: Vec<Landmark> = (k..k + sizes[i] as usize)
                .map(|j| Landmark {
                    mean: lsoslam_core::Point::new(means[j][0], means[j][1]),
                    cov: nalgebra::Matrix2::from_fn(|r, c| lcovs[[j, r, c]]),
                    evidence: evidence[j],
                })
                .collect();
            k += sizes[i] as usize;
            p.map = map.into();
            particles.push(p);
        }
        let state = FilterState {
            version,
            particles,
            log_weights: log_weights.as_array().to_vec(),
            association_ids: association_ids.as_array().to_vec(),
            draws,
            resample_draws,
            stats: FilterStats {
                weighted_updates: stats.0,
                resamples: stats.1,
                degenerate_resets: stats.2,
                skipped_ekf_steps: stats.3,
            },
        };
        inner.set_state(state).py_err()
    }

    /// Back to the start pose with empty maps and restarted random streams.
    fn reset(&self) -> PyResult<()> {
        self.inner.lock()?.reset();
        Ok(())
    }

    /// Raises the busy error if a `run()` on another thread holds the filter (for the
    /// Python wrapper's calls that replace the core object rather than mutate it).
    fn check_idle(&self) -> PyResult<()> {
        self.inner.lock().map(drop)
    }

    /// The pose estimate (3,).
    #[getter]
    fn estimate<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(array1(
            py,
            self.inner.lock()?.estimate().as_slice().to_vec(),
        ))
    }

    /// The estimate's covariance (3, 3).
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix(py, &self.inner.lock()?.covariance())
    }

    /// Particle poses (N, 3).
    #[getter]
    fn particles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let poses: Vec<Pose> = self
            .inner
            .lock()?
            .particles()
            .iter()
            .map(|p| p.pose)
            .collect();
        pose_array(py, &poses)
    }

    /// Normalised weights (N,).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(array1(py, self.inner.lock()?.weights().to_vec()))
    }

    /// Log weights (N,), up to a constant.
    #[getter]
    fn log_weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(array1(py, self.inner.lock()?.log_weights().to_vec()))
    }

    /// Effective sample size.
    #[getter]
    fn neff(&self) -> PyResult<f64> {
        Ok(self.inner.lock()?.neff())
    }

    /// The map estimate as `(ids (L,), means (L, 2), covariances (L, 2, 2))`.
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
            PyArray1::from_vec(py, m.ids.iter().map(|&i| i as i64).collect()),
            point_array(py, &m.means)?,
            cov2_array(py, &m.covariances)?,
        ))
    }

    /// Counters since the last reset.
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.lock()?.stats();
        let d = PyDict::new(py);
        d.set_item("weighted_updates", s.weighted_updates)?;
        d.set_item("resamples", s.resamples)?;
        d.set_item("degenerate_resets", s.degenerate_resets)?;
        d.set_item("skipped_ekf_steps", s.skipped_ekf_steps)?;
        Ok(d)
    }
}
