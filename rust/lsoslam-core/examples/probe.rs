use lsoslam_core::{
    Bicycle, FilterConfig, ParticleFilter, Proposal, Scenario, SimConfig, Simulator,
};
use std::time::Instant;
fn main() -> lsoslam_core::Result<()> {
    let log = Simulator::new(SimConfig::paper().with_loops(2)?, Scenario::webmap(), 1)?.run()?;
    for (name, proposal, n) in [
        ("fs2", Proposal::Optimal, 100usize),
        ("fs1", Proposal::Motion, 1000),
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
            .with_threads(Some(1))?;
        let mut f = ParticleFilter::new(config, Bicycle::new(log.wheelbase)?)?;
        let reps = 5;
        let mut best = f64::INFINITY;
        let mut best_np = f64::INFINITY;
        for _ in 0..reps {
            let t = Instant::now();
            let out = f.run(&log.controls, &log.dts, &log.observations)?;
            best = best.min(t.elapsed().as_secs_f64());
            std::hint::black_box(out);
            let t = Instant::now();
            let out = f.run(&log.controls, &log.dts, &[])?;
            best_np = best_np.min(t.elapsed().as_secs_f64());
            std::hint::black_box(out);
        }
        println!(
            "{name} n={n} steps={} full {best:.4} s  predict-only {best_np:.4} s  updates {:.4} s",
            log.len(),
            best - best_np
        );
    }
    Ok(())
}
