//! Localisation mode: FastSLAM with a given landmark map.

use lsoslam_core::fastslam::map::GivenMap;
use lsoslam_core::fastslam::{FilterState, MaximumLikelihood};
use lsoslam_core::{
    Bicycle, FilterConfig, Log, ParticleFilter, Proposal, Result, RunOutput, Scenario, SimConfig,
    Simulator,
};

/// The first 3,000 steps of a paper run: short enough for a debug build, long enough for
/// SLAM's drift to show.
fn log() -> Result<Log> {
    let mut log = Simulator::new(SimConfig::paper(), Scenario::webmap(), 3)?.run()?;
    let steps = 3_000;
    log.dts.truncate(steps);
    log.times.truncate(steps);
    log.controls.truncate(steps);
    log.true_controls.truncate(steps);
    log.true_poses.truncate(steps);
    log.observations.retain(|o| o.step < steps);
    Ok(log)
}

fn config(log: &Log, proposal: Proposal, map: Option<GivenMap>) -> Result<FilterConfig> {
    let m = log.motion_noise.sigma();
    let o = log.observation_noise.sigma();
    Ok(FilterConfig::new(proposal)
        .with_n_particles(30)?
        .with_motion_noise(m[0], m[1])?
        .with_observation_noise(o[0], o[1])?
        .with_seed(4)
        .with_landmark_map(map))
}

fn true_map(log: &Log, variance: f64) -> Result<GivenMap> {
    let ids = (0..log.landmarks.len() as u64).collect();
    GivenMap::isotropic(ids, log.landmarks.clone(), variance)
}

fn run(log: &Log, config: FilterConfig) -> Result<RunOutput> {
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

/// With the true map at zero covariance, both filters keep every landmark exactly where it
/// was given, stay finite, and localise better than SLAM does on the same log.
#[test]
fn a_fixed_true_map_never_moves_and_localises_better_than_slam() -> Result<()> {
    let log = log()?;
    for proposal in [Proposal::Optimal, Proposal::Motion] {
        let slam = run(&log, config(&log, proposal, None)?)?;
        let local = run(&log, config(&log, proposal, Some(true_map(&log, 0.0)?))?)?;
        assert_eq!(
            local.map.ids,
            (0..log.landmarks.len() as u64).collect::<Vec<_>>()
        );
        assert_eq!(local.map.means, log.landmarks);
        assert!(local.map.covariances.iter().all(|c| c.amax() == 0.0));
        assert!(local
            .estimates
            .iter()
            .all(|p| p.iter().all(|v| v.is_finite())));
        assert_eq!(local.stats.degenerate_resets, 0);
        let (e_slam, e_local) = (mean_error(&log, &slam), mean_error(&log, &local));
        assert!(
            e_local < 0.5 * e_slam,
            "{proposal:?}: localisation {e_local} m, SLAM {e_slam} m"
        );
    }
    Ok(())
}

/// A positive covariance lets the given landmarks move; ids not in the given map are
/// mapped as new landmarks after the given ones.
#[test]
fn a_partial_uncertain_map_is_refined_and_extended() -> Result<()> {
    let log = log()?;
    let given = true_map(&log, 0.05)?;
    let half = log.landmarks.len() / 2;
    let partial = GivenMap::isotropic(
        given.ids()[..half].to_vec(),
        given.means()[..half].to_vec(),
        0.05,
    )?;
    let out = run(&log, config(&log, Proposal::Optimal, Some(partial))?)?;
    assert_eq!(out.map.ids[..half], given.ids()[..half]);
    assert!(out.map.ids.len() > half);
    assert!(out.map.ids[half..].iter().all(|&id| id >= half as u64));
    let moved = out.map.means[..half]
        .iter()
        .zip(&log.landmarks)
        .filter(|(a, b)| a != b)
        .count();
    assert!(moved > 0);
    assert!(out.map.covariances[..half].iter().all(|c| c[(0, 0)] < 0.05));
    Ok(())
}

/// A state taken mid-run and restored into a fresh filter continues bit for bit, the fixed
/// landmarks included; a reset starts from the given map again.
#[test]
fn a_localising_filter_restores_and_resets_to_its_map() -> Result<()> {
    let log = log()?;
    let config = config(&log, Proposal::Optimal, Some(true_map(&log, 0.0)?))?;
    let mut a = ParticleFilter::new(config.clone(), Bicycle::new(log.wheelbase)?)?;
    let mut b = ParticleFilter::new(config, Bicycle::new(log.wheelbase)?)?;
    let step = |f: &mut ParticleFilter, k: usize| -> Result<()> {
        f.predict(&log.controls[k], log.dts[k])?;
        let z: Vec<_> = log
            .observations
            .iter()
            .filter(|o| o.step == k)
            .map(|o| (o.measurement, o.id))
            .collect();
        f.update(&z)?;
        Ok(())
    };
    for k in 0..1_000 {
        step(&mut a, k)?;
    }
    b.set_state(a.state())?;
    for k in 1_000..1_500 {
        step(&mut a, k)?;
        step(&mut b, k)?;
    }
    let (sa, sb): (FilterState, FilterState) = (a.state(), b.state());
    assert_eq!(sa, sb);
    assert_eq!(a.map().means, log.landmarks);
    a.reset();
    assert_eq!(a.map().means, log.landmarks);
    assert!(a
        .particles()
        .iter()
        .all(|p| p.map.len() == log.landmarks.len()));
    Ok(())
}

/// With maximum-likelihood association the given landmarks are candidates from the first
/// observation, so the map does not grow past them on a clean log.
#[test]
fn maximum_likelihood_association_uses_the_given_map() -> Result<()> {
    let log = log()?;
    let config = config(&log, Proposal::Optimal, Some(true_map(&log, 0.0)?))?
        .with_ml_association(MaximumLikelihood::default())?;
    let out = run(&log, config)?;
    assert_eq!(out.map.means[..log.landmarks.len()], log.landmarks[..]);
    assert!(
        out.map.means.len() <= log.landmarks.len() + 2,
        "{} landmarks",
        out.map.means.len()
    );
    Ok(())
}
