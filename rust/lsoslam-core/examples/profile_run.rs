//! One configuration of the paper scenario (two loops), timed as the best of five runs: the
//! target for `perf record` when profiling.
//! `cargo run --release --example profile_run -- [fs2|lso|gfa|fs1] [particles] [threads] [runs]`
//! (runs: default 5; 1 for an instruction count under callgrind).

use lsoslam_core::fastslam::SwarmStep;
use lsoslam_core::swarm::gfa::{GfaConfig, GfaOptimizer};
use lsoslam_core::swarm::lso::{LsoConfig, LsoOptimizer};
use lsoslam_core::{
    Bicycle, FilterConfig, ParticleFilter, Proposal, Scenario, SimConfig, Simulator,
};
use std::time::Instant;
fn main() -> lsoslam_core::Result<()> {
    let log = Simulator::new(SimConfig::paper().with_loops(2)?, Scenario::webmap(), 1)?.run()?;
    let lso = SwarmStep::new(LsoOptimizer::new(LsoConfig {
        iterations: 10,
        ..LsoConfig::default()
    })?);
    let gfa = SwarmStep::new(GfaOptimizer::new(GfaConfig::default())?);
    let particles = |default: usize| {
        std::env::args()
            .nth(2)
            .and_then(|t| t.parse().ok())
            .unwrap_or(default)
    };
    for (name, proposal, n, opt) in [
        ("fs2", Proposal::Optimal, particles(100), None),
        ("lso", Proposal::Optimal, particles(100), Some(lso)),
        ("gfa", Proposal::Optimal, particles(100), Some(gfa)),
        ("fs1", Proposal::Motion, particles(1000), None),
    ]
    .into_iter()
    .filter(|c| std::env::args().nth(1).is_none_or(|w| w == c.0))
    {
        let s = log.motion_noise.sigma();
        let o = log.observation_noise.sigma();
        let config = FilterConfig::new(proposal)
            .with_n_particles(n)?
            .with_seed(1)
            .with_motion_noise(s[0], s[1])?
            .with_observation_noise(o[0], o[1])?
            .with_threads(Some(
                std::env::args()
                    .nth(3)
                    .and_then(|t| t.parse().ok())
                    .unwrap_or(1),
            ))?
            .with_optimizer(opt);
        let mut f = ParticleFilter::new(config, Bicycle::new(log.wheelbase)?)?;
        let reps = std::env::args()
            .nth(4)
            .and_then(|r| r.parse().ok())
            .unwrap_or(5);
        let mut best = f64::INFINITY;
        for _ in 0..reps {
            let t = Instant::now();
            let out = f.run(&log.controls, &log.dts, &log.observations)?;
            best = best.min(t.elapsed().as_secs_f64());
            std::hint::black_box(out);
        }
        println!("{name} n={n} steps={} best {best:.4} s", log.len());
    }
    Ok(())
}
