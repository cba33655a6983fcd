//! A whole log in one call: FastSLAM 1.0 predicts each stretch between updates in one pass,
//! FastSLAM 2.0 one O(1) step at a time; the run happens inside the filter's pool with its
//! other workers polling for work.

use super::config::Proposal;
use super::filter::ParticleFilter;
use super::results::{FilterStats, MapEstimate, RunOutput};
use crate::error::{Error, Result};
use crate::log::Observation;
use crate::math::angle::wrap_angle;
use crate::models::MotionModel;
use crate::parallel::{fork, MAX_SEGMENT, PARALLEL_MIN_PREDICT, PARALLEL_MIN_UPDATE};
use crate::validate::validate_run;
use crate::{Control, Measurement};

impl<M: MotionModel + Clone> ParticleFilter<M> {
    /// Runs a whole log from the start pose: `controls[k]` for `dts[k]`, with the
    /// observations of step `k` applied at their own times: predicted to `lag` before the
    /// step's end, updated, then predicted on (rows of equal `lag` are one update; with the
    /// control noise a rate, cutting a step so adds no variance). Resets the filter first; on return the filter holds
    /// the final state, so stepping can continue from it.
    ///
    /// Errors (state untouched): lengths that differ, a non-finite control, a `dt` <= 0,
    /// observations not ordered by step or past the last step, or an invalid observation.
    pub fn run(
        &mut self,
        controls: &[Control],
        dts: &[f64],
        observations: &[Observation],
    ) -> Result<RunOutput> {
        validate_run(controls, dts, observations)?;
        for (k, c) in controls.iter().enumerate() {
            self.motion.validate_control(c).map_err(|e| match e {
                Error::InvalidInput { name, reason } => {
                    Error::input(format!("{name} at step {k}"), reason)
                }
                other => other,
            })?;
        }
        self.reset();
        // The whole run inside the pool, with the other workers polling for work: the passes
        // then start from a pool thread, a fork to a worker that is awake rather than a
        // hand-off to sleeping workers at every step (see `fork`).
        let poll = self.parallel(PARALLEL_MIN_UPDATE.min(PARALLEL_MIN_PREDICT));
        match self.pool.clone() {
            Some(pool) if pool.current_num_threads() > 1 => pool.install(|| {
                let _polling = poll.then(|| fork::Polling::start(&pool));
                self.run_steps(controls, dts, observations)
            }),
            _ => self.run_steps(controls, dts, observations),
        }
    }

    fn run_steps(
        &mut self,
        controls: &[Control],
        dts: &[f64],
        observations: &[Observation],
    ) -> Result<RunOutput> {
        let steps = controls.len();
        let mut out = RunOutput {
            estimates: Vec::with_capacity(steps),
            covariances: Vec::with_capacity(steps),
            neff: Vec::new(),
            neff_steps: Vec::new(),
            resampled: Vec::new(),
            map: MapEstimate {
                ids: Vec::new(),
                means: Vec::new(),
                covariances: Vec::new(),
            },
            stats: FilterStats::default(),
            swarm: Vec::new(),
        };
        let mut cursor = 0;
        let mut batch: Vec<(Measurement, u64)> = Vec::new();
        let mut k = 0;
        while k < steps {
            // FastSLAM 1.0 predicts the steps up to the next update in one go (bounded, so
            // the per-step moments stay small); FastSLAM 2.0's prediction is O(1) per step.
            // A step with detections is predicted up to its first detection here; the rest
            // of it, between and after its detections, in `observe_step`.
            let until_first = |j: usize| match observations.get(cursor) {
                Some(o) if o.step == j => dts[j] - o.lag,
                _ => dts[j],
            };
            let (last, mut ahead) = match self.config.proposal() {
                Proposal::Motion => {
                    let next = observations.get(cursor).map_or(usize::MAX, |o| o.step);
                    let last = next.min(steps - 1).min(k + MAX_SEGMENT - 1);
                    let segment: Vec<(Control, f64)> = (k..=last)
                        .map(|j| (controls[j], if j == last { until_first(j) } else { dts[j] }))
                        .collect();
                    (last, self.advance_motion(&segment, true).into_iter())
                }
                Proposal::Optimal => {
                    self.predict_unchecked(&controls[k], until_first(k));
                    (k, Vec::new().into_iter())
                }
            };
            let last_control = controls[last];
            for j in k..=last {
                let estimate = ahead.next();
                let mut updated = false;
                if j == last {
                    updated = self.observe_step(
                        j,
                        &last_control,
                        observations,
                        &mut cursor,
                        &mut batch,
                        &mut out,
                    )?;
                }
                let (estimate, covariance) = match estimate {
                    Some(e) if !updated => e,
                    _ => self.estimate_with_covariance(),
                };
                out.covariances.push(covariance);
                out.estimates.push(estimate);
            }
            k = last + 1;
        }
        out.map = self.map();
        out.stats = self.stats;
        Ok(out)
    }

    /// The updates of step `k` in a run, one per detection time (rows of equal `lag`), each
    /// followed by the prediction with the step's `control` up to the next detection or the
    /// step's end. True when there was at least one update.
    fn observe_step(
        &mut self,
        k: usize,
        control: &Control,
        observations: &[Observation],
        cursor: &mut usize,
        batch: &mut Vec<(Measurement, u64)>,
        out: &mut RunOutput,
    ) -> Result<bool> {
        let at_step = |i: usize| observations.get(i).filter(|o| o.step == k);
        let mut updated = false;
        while let Some(first) = at_step(*cursor) {
            let lag = first.lag;
            batch.clear();
            while let Some(o) = at_step(*cursor).filter(|o| o.lag == lag) {
                batch.push((
                    Measurement::new(o.measurement[0], wrap_angle(o.measurement[1])),
                    o.id,
                ));
                *cursor += 1;
            }
            let report = self.update_unchecked(batch)?;
            updated = true;
            out.swarm.extend(self.swarm_history.iter().map(|s| (k, *s)));
            if let Some(neff) = report.neff {
                out.neff.push(neff);
                out.neff_steps.push(k);
                out.resampled.push(report.resampled);
            }
            let next_lag = at_step(*cursor).map_or(0.0, |o| o.lag);
            if lag > next_lag {
                self.predict_unchecked(control, lag - next_lag);
            }
        }
        Ok(updated)
    }
}
