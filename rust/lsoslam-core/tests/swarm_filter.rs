//! LSO- and GFA-FastSLAM 2.0 against plain FastSLAM 2.0 on the paper's scenario.

use lsoslam_core::fastslam::{SwarmStep, Weighting};
use lsoslam_core::swarm::gfa::{GfaConfig, GfaOptimizer};
use lsoslam_core::swarm::lso::{LsoConfig, LsoOptimizer};
use lsoslam_core::swarm::pso::{PsoConfig, PsoOptimizer};
use lsoslam_core::{
    Bicycle, FilterConfig, Log, ParticleFilter, Proposal, Result, RunOutput, Scenario, SimConfig,
    Simulator,
};

/// The first 2,500 steps of a paper run (a quarter loop, about 280 updates): enough to
/// exercise the swarm step, short enough for a debug build.
fn log() -> Result<Log> {
    let mut log = Simulator::new(SimConfig::paper(), Scenario::webmap(), 4)?.run()?;
    let steps = 2_500;
    log.dts.truncate(steps);
    log.times.truncate(steps);
    log.controls.truncate(steps);
    log.true_controls.truncate(steps);
    log.true_poses.truncate(steps);
    log.observations.retain(|o| o.step < steps);
    Ok(log)
}

fn run(log: &Log, optimizer: Option<SwarmStep>, weighting: Weighting) -> Result<RunOutput> {
    let m = log.motion_noise.sigma();
    let o = log.observation_noise.sigma();
    let config = FilterConfig::new(Proposal::Optimal)
        .with_n_particles(50)?
        .with_motion_noise(m[0], m[1])?
        .with_observation_noise(o[0], o[1])?
        .with_seed(9)
        .with_weighting(weighting)
        .with_optimizer(optimizer);
    ParticleFilter::new(config, Bicycle::new(log.wheelbase)?)?.run(
        &log.controls,
        &log.dts,
        &log.observations,
    )
}

fn mean_error(log: &Log, out: &RunOutput) -> f64 {
    out.estimates
        .iter()
        .zip(&log.true_poses)
        .map(|(e, t)| (e.xy() - t.xy()).norm())
        .sum::<f64>()
        / log.len() as f64
}

#[test]
fn zero_iterations_is_fastslam2_bit_for_bit() -> Result<()> {
    let log = log()?;
    for weighting in [Weighting::Sample, Weighting::Marginal] {
        let plain = run(&log, None, weighting)?;
        let lso = LsoOptimizer::new(LsoConfig {
            iterations: 0,
            ..LsoConfig::default()
        })?;
        assert_eq!(plain, run(&log, Some(SwarmStep::new(lso)), weighting)?);
        let gfa = GfaOptimizer::new(GfaConfig {
            iterations: 0,
            ..GfaConfig::default()
        })?;
        assert_eq!(plain, run(&log, Some(SwarmStep::new(gfa)), weighting)?);
        let pso = PsoOptimizer::new(PsoConfig {
            iterations: 0,
            ..PsoConfig::default()
        })?;
        assert_eq!(plain, run(&log, Some(SwarmStep::new(pso)), weighting)?);
    }
    Ok(())
}

#[test]
fn swarm_steps_change_the_run_and_stay_finite() -> Result<()> {
    let log = log()?;
    let plain = run(&log, None, Weighting::Sample)?;
    for step in [
        SwarmStep::new(LsoOptimizer::new(LsoConfig {
            iterations: 3,
            ..LsoConfig::default()
        })?),
        SwarmStep::new(GfaOptimizer::new(GfaConfig {
            iterations: 3,
            ..GfaConfig::default()
        })?),
        SwarmStep::new(PsoOptimizer::new(PsoConfig {
            iterations: 3,
            ..PsoConfig::default()
        })?),
    ] {
        let out = run(&log, Some(step.clone()), Weighting::Sample)?;
        assert_ne!(out.estimates, plain.estimates, "{step:?}");
        assert!(out
            .estimates
            .iter()
            .all(|p| p.iter().all(|v| v.is_finite())));
        let err = mean_error(&log, &out);
        assert!(err < 20.0, "{step:?}: mean error {err}");
        assert_eq!(
            out,
            run(&log, Some(step), Weighting::Sample)?,
            "same seed, same numbers"
        );
    }
    Ok(())
}
