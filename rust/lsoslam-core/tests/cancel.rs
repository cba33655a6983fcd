//! A cancel request stops every long call with `Error::Interrupted` and leaves the object
//! usable: the filters reset (a later run equals a fresh filter's), the simulator and the
//! optimisers hold no run state.

use std::sync::atomic::{AtomicUsize, Ordering};

use lsoslam_core::ekf_slam::{EkfAssociation, EkfSlam};
use lsoslam_core::swarm::gfa::{GfaConfig, GfaOptimizer};
use lsoslam_core::swarm::lso::{LsoConfig, LsoOptimizer};
use lsoslam_core::swarm::pso::{PsoConfig, PsoOptimizer};
use lsoslam_core::swarm::{minimize, minimize_interruptible, PopulationOptimizer};
use lsoslam_core::{
    Bicycle, Cancel, Error, FilterConfig, Log, ParticleFilter, Proposal, Result, Scenario,
    SimConfig, Simulator,
};

/// Cancels from its `after`-th poll on, counting the polls.
struct After {
    after: usize,
    polls: AtomicUsize,
}

impl After {
    fn new(after: usize) -> Self {
        Self {
            after,
            polls: AtomicUsize::new(0),
        }
    }

    fn polls(&self) -> usize {
        self.polls.load(Ordering::Relaxed)
    }
}

impl Cancel for After {
    fn requested(&self) -> bool {
        self.polls.fetch_add(1, Ordering::Relaxed) + 1 >= self.after
    }
}

fn log(steps: usize) -> Result<Log> {
    let mut log = Simulator::new(SimConfig::paper(), Scenario::webmap(), 3)?.run()?;
    log.dts.truncate(steps);
    log.times.truncate(steps);
    log.controls.truncate(steps);
    log.true_controls.truncate(steps);
    log.true_poses.truncate(steps);
    log.observations.retain(|o| o.step < steps);
    Ok(log)
}

fn filter(proposal: Proposal, threads: Option<usize>) -> Result<ParticleFilter<Bicycle>> {
    let config = FilterConfig::new(proposal)
        .with_n_particles(40)?
        .with_threads(threads)?
        .with_seed(5);
    ParticleFilter::new(config, Bicycle::new(4.0)?)
}

fn interrupted(err: &Error, call: &str) -> bool {
    matches!(err, Error::Interrupted { call: c } if *c == call)
}

#[test]
fn particle_filter_runs_stop_and_reset() -> Result<()> {
    let log = log(600)?;
    for proposal in [Proposal::Motion, Proposal::Optimal] {
        for threads in [Some(1), Some(2)] {
            let mut f = filter(proposal, threads)?;
            let full =
                filter(proposal, threads)?.run(&log.controls, &log.dts, &log.observations)?;
            let cancel = After::new(5);
            let err = f
                .run_interruptible(&log.controls, &log.dts, &log.observations, &cancel)
                .expect_err("cancelled");
            assert!(interrupted(&err, "ParticleFilter::run"), "{err}");
            assert_eq!(cancel.polls(), 5, "{proposal:?}: polls after the request");
            assert_eq!(err.to_string(), "ParticleFilter::run was interrupted");
            // Reset: the start pose, no landmarks, and a run equal to a fresh filter's.
            assert!(f.map().ids.is_empty());
            let again = f.run(&log.controls, &log.dts, &log.observations)?;
            assert_eq!(again, full, "{proposal:?} {threads:?}");
        }
    }
    Ok(())
}

#[test]
fn a_request_that_never_comes_changes_nothing() -> Result<()> {
    let log = log(300)?;
    let plain =
        filter(Proposal::Optimal, Some(1))?.run(&log.controls, &log.dts, &log.observations)?;
    let never = After::new(usize::MAX);
    let polled = filter(Proposal::Optimal, Some(1))?.run_interruptible(
        &log.controls,
        &log.dts,
        &log.observations,
        &never,
    )?;
    assert_eq!(plain, polled);
    assert_eq!(never.polls(), 300, "one poll per FastSLAM 2.0 step");
    Ok(())
}

#[test]
fn ekf_slam_run_stops_and_resets() -> Result<()> {
    let log = log(500)?;
    let make = || {
        EkfSlam::new(
            Bicycle::new(log.wheelbase)?,
            log.motion_noise,
            log.observation_noise,
            log.start_pose,
            EkfAssociation::Known,
        )
    };
    let full = make()?.run(&log.controls, &log.dts, &log.observations)?;
    let mut f = make()?;
    let cancel = After::new(100);
    let err = f
        .run_interruptible(&log.controls, &log.dts, &log.observations, &cancel)
        .expect_err("cancelled");
    assert!(interrupted(&err, "EkfSlam::run"), "{err}");
    assert_eq!(f.n_landmarks(), 0, "reset after the interruption");
    assert_eq!(f.run(&log.controls, &log.dts, &log.observations)?, full);
    Ok(())
}

#[test]
fn simulator_run_stops() -> Result<()> {
    let sim = Simulator::new(SimConfig::paper(), Scenario::webmap(), 3)?;
    let cancel = After::new(3);
    let err = sim.run_interruptible(&cancel).expect_err("cancelled");
    assert!(interrupted(&err, "Simulator::run"), "{err}");
    assert_eq!(cancel.polls(), 3);
    assert_eq!(
        sim.run()?,
        Simulator::new(SimConfig::paper(), Scenario::webmap(), 3)?.run()?
    );
    Ok(())
}

#[test]
fn every_optimiser_stops_after_the_requested_iteration() -> Result<()> {
    let optimizers: Vec<Box<dyn PopulationOptimizer>> = vec![
        Box::new(LsoOptimizer::new(LsoConfig {
            iterations: 1000,
            ..LsoConfig::default()
        })?),
        Box::new(GfaOptimizer::new(GfaConfig {
            iterations: 1000,
            ..GfaConfig::default()
        })?),
        Box::new(PsoOptimizer::new(PsoConfig {
            iterations: 1000,
            ..PsoConfig::default()
        })?),
    ];
    let (lower, upper) = (vec![-5.0; 4], vec![5.0; 4]);
    let mut sphere = |c: &[f64], out: &mut [f64]| {
        for (k, v) in out.iter_mut().enumerate() {
            *v = c[4 * k..4 * k + 4].iter().map(|x| x * x).sum();
        }
    };
    for opt in &optimizers {
        let full = minimize(opt.as_ref(), &mut sphere, &lower, &upper, None)?;
        assert_eq!(full.history.len(), 1000, "{}", opt.name());
        // One poll before the first iteration, then one after each.
        let cancel = After::new(8);
        let err = minimize_interruptible(opt.as_ref(), &mut sphere, &lower, &upper, None, &cancel)
            .expect_err("cancelled");
        assert!(interrupted(&err, "minimize"), "{}: {err}", opt.name());
        assert_eq!(cancel.polls(), 8, "{}", opt.name());
        assert_eq!(
            minimize(opt.as_ref(), &mut sphere, &lower, &upper, None)?,
            full
        );
    }
    Ok(())
}

#[test]
fn pcrb_stops_on_request() -> Result<()> {
    use lsoslam_core::bounds::{pcrb, pcrb_interruptible, TrueRun};
    let log = log(1_000)?;
    let obs: Vec<(usize, u64)> = log.observations.iter().map(|o| (o.step, o.id)).collect();
    let ids: Vec<u64> = (0..log.landmarks.len() as u64).collect();
    let truth = TrueRun {
        start_pose: log.start_pose,
        poses: &log.true_poses,
        controls: &log.true_controls,
        dts: &log.dts,
        observations: &obs,
        landmark_ids: &ids,
        landmarks: &log.landmarks,
    };
    let model = Bicycle::new(log.wheelbase)?;
    let (q, r) = (log.motion_noise, log.observation_noise);
    let cancel = After::new(3);
    let err =
        pcrb_interruptible(&model, &truth, q, log.noise_dt, r, &cancel).expect_err("cancelled");
    assert!(interrupted(&err, "pcrb"), "{err}");
    assert_eq!(cancel.polls(), 3);
    // The third poll is before step 128: nothing later ran, and a plain call is unaffected.
    assert_eq!(pcrb(&model, &truth, q, log.noise_dt, r)?.len(), 1_000);
    Ok(())
}
