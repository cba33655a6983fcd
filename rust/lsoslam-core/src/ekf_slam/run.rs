//! A whole log in one EKF-SLAM call, interruptible between steps.

use nalgebra::Matrix3;

use super::{validate_model_controls, EkfSlam, EkfUpdateReport};
use crate::cancel::{Cancel, Never};
use crate::error::{Error, Result};
use crate::fastslam::MapEstimate;
use crate::log::Observation;
use crate::math::angle::wrap_angle;
use crate::models::MotionModel;
use crate::validate::validate_run;
use crate::{Control, Measurement, Pose};

/// Everything [`EkfSlam::run`] records.
#[derive(Debug, Clone, PartialEq)]
pub struct EkfRunOutput {
    /// The pose estimate after each control step.
    pub estimates: Vec<Pose>,
    /// Its covariance (the pose block of the joint covariance) after each step.
    pub covariances: Vec<Matrix3<f64>>,
    /// The final map: ids (the log's ids with known association, slot numbers with ML),
    /// means and the 2x2 diagonal blocks of the joint covariance.
    pub map: MapEstimate,
    /// The normalised innovation squared of every update, in order.
    pub nis: Vec<f64>,
    /// The control step of each `nis` entry.
    pub nis_steps: Vec<usize>,
    /// Totals over the run.
    pub totals: EkfUpdateReport,
}

impl<M: MotionModel> EkfSlam<M> {
    /// Runs a whole log from the start pose: `controls[k]` for `dts[k]`, with the
    /// observations of step `k` applied at their own times (`lag` before the step's end).
    /// Resets first; on return the filter holds the final state.
    ///
    /// Errors (state untouched): as [`crate::ParticleFilter::run`].
    pub fn run(
        &mut self,
        controls: &[Control],
        dts: &[f64],
        observations: &[Observation],
    ) -> Result<EkfRunOutput> {
        self.run_interruptible(controls, dts, observations, &Never)
    }

    /// [`EkfSlam::run`], polling `cancel` before every step. When it asks to stop, the
    /// filter is reset (as at the start of a run) and the call returns
    /// [`Error::Interrupted`].
    pub fn run_interruptible(
        &mut self,
        controls: &[Control],
        dts: &[f64],
        observations: &[Observation],
        cancel: &dyn Cancel,
    ) -> Result<EkfRunOutput> {
        validate_run(controls, dts, observations)?;
        validate_model_controls(&self.motion, controls)?;
        self.reset();
        let steps = controls.len();
        let mut out = EkfRunOutput {
            estimates: Vec::with_capacity(steps),
            covariances: Vec::with_capacity(steps),
            map: MapEstimate {
                ids: Vec::new(),
                means: Vec::new(),
                covariances: Vec::new(),
            },
            nis: Vec::new(),
            nis_steps: Vec::new(),
            totals: EkfUpdateReport::default(),
        };
        let mut cursor = 0;
        let mut batch: Vec<(Measurement, u64)> = Vec::new();
        for (k, (control, &dt)) in controls.iter().zip(dts).enumerate() {
            if cancel.requested() {
                self.reset();
                return Err(Error::Interrupted {
                    call: "EkfSlam::run",
                });
            }
            // Predict to each detection time of the step (rows of equal `lag`), update, and
            // predict the rest of the step after the last one.
            let at_step = |i: usize| observations.get(i).filter(|o| o.step == k);
            let mut remaining = dt;
            while let Some(first) = at_step(cursor) {
                let lag = first.lag;
                self.predict_unchecked(control, remaining - lag);
                remaining = lag;
                batch.clear();
                while let Some(o) = at_step(cursor).filter(|o| o.lag == lag) {
                    batch.push((
                        Measurement::new(o.measurement[0], wrap_angle(o.measurement[1])),
                        o.id,
                    ));
                    cursor += 1;
                }
                let before = out.nis.len();
                let r = self.update_unchecked(&batch, &mut out.nis);
                out.nis_steps
                    .extend(std::iter::repeat_n(k, out.nis.len() - before));
                out.totals.n_updated += r.n_updated;
                out.totals.n_new += r.n_new;
                out.totals.n_discarded += r.n_discarded;
                out.totals.n_skipped += r.n_skipped;
            }
            if remaining > 0.0 {
                self.predict_unchecked(control, remaining);
            }
            out.estimates.push(self.pose());
            out.covariances.push(self.pose_covariance());
        }
        out.map = self.map();
        Ok(out)
    }
}
