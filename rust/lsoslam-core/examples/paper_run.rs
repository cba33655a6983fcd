//! FastSLAM 2.0 on the paper's scenario over a few seeds, from Rust:
//! `cargo run --release --example paper_run -- [particles] [seeds] [preset]`.

use std::time::Instant;

use lsoslam_core::{
    Bicycle, FilterConfig, ParticleFilter, Proposal, Scenario, SimConfig, Simulator,
};

fn main() -> lsoslam_core::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let particles: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(100);
    let seeds: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5);
    let preset = args.get(3).map(String::as_str).unwrap_or("paper");
    let proposal = if args.get(4).map(String::as_str) == Some("fs1") {
        Proposal::Motion
    } else {
        Proposal::Optimal
    };
    let mut total = 0.0;
    for seed in 1..=seeds {
        let log = Simulator::new(
            SimConfig::preset(preset)?.with_loops(1)?,
            Scenario::webmap(),
            seed,
        )?
        .run()?;
        let sigma_m = log.motion_noise.sigma();
        let sigma_o = log.observation_noise.sigma();
        let config = FilterConfig::new(proposal)
            .with_n_particles(particles)?
            .with_seed(seed)
            .with_motion_noise(sigma_m[0], sigma_m[1])?
            .with_observation_noise(sigma_o[0], sigma_o[1])?;
        let mut filter = ParticleFilter::new(config, Bicycle::new(log.wheelbase)?)?;
        let start = Instant::now();
        let out = filter.run(&log.controls, &log.dts, &log.observations)?;
        let elapsed = start.elapsed().as_secs_f64();
        let err: f64 = out
            .estimates
            .iter()
            .zip(&log.true_poses)
            .map(|(e, t)| (e.xy() - t.xy()).norm())
            .sum::<f64>()
            / log.len() as f64;
        let neff: f64 = out.neff.iter().sum::<f64>() / out.neff.len() as f64;
        total += err;
        println!(
            "seed {seed}: mean error {err:.3} m, mean Neff {neff:.1}, resamples {}, {elapsed:.4} s",
            out.stats.resamples
        );
    }
    println!("mean over {seeds} seeds: {:.3} m", total / seeds as f64);
    Ok(())
}
