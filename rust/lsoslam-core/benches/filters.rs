//! Criterion benchmarks: the kernels (EKF steps, trigonometry), whole runs of the paper's
//! scenario (two loops, 17,382 steps) per algorithm, particle count and thread count, and an
//! observation update against maps of 35 and 10,000 landmarks.
//! `cargo bench -p lsoslam-core --bench filters` (add `-- --quick` for a short pass).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use lsoslam_core::fastslam::{landmark_ekf, Landmark, SwarmStep};
use lsoslam_core::swarm::gfa::{GfaConfig, GfaOptimizer};
use lsoslam_core::swarm::lso::{LsoConfig, LsoOptimizer};
use lsoslam_core::{
    Bicycle, FilterConfig, Log, Measurement, ParticleFilter, Point, Pose, Proposal, RangeBearing,
    Scenario, SimConfig, Simulator,
};
use nalgebra::{Matrix2, Matrix3};

fn paper_log(loops: usize) -> Log {
    let config = SimConfig::paper()
        .with_loops(loops)
        .unwrap_or_else(|_| SimConfig::paper());
    match Simulator::new(config, Scenario::webmap(), 1).and_then(|s| s.run()) {
        Ok(log) => log,
        Err(e) => panic!("the paper scenario must simulate: {e}"),
    }
}

fn filter_with(
    proposal: Proposal,
    n: usize,
    log: &Log,
    threads: usize,
    optimizer: Option<SwarmStep>,
) -> ParticleFilter {
    let m = log.motion_noise.sigma();
    let o = log.observation_noise.sigma();
    let built = FilterConfig::new(proposal)
        .with_n_particles(n)
        .and_then(|c| c.with_motion_noise(m[0], m[1]))
        .and_then(|c| c.with_observation_noise(o[0], o[1]))
        .and_then(|c| c.with_threads(Some(threads)))
        .and_then(|c| {
            ParticleFilter::new(
                c.with_seed(1).with_optimizer(optimizer),
                Bicycle::new(log.wheelbase)?,
            )
        });
    match built {
        Ok(f) => f,
        Err(e) => panic!("valid filter configuration: {e}"),
    }
}

fn kernels(c: &mut Criterion) {
    let r = Matrix2::from_diagonal(&nalgebra::Vector2::new(0.01, 0.0003));
    let pose = Pose::new(1.0, 2.0, 0.3);
    let z = Measurement::new(10.0, 0.2);
    let lm = Landmark::new(Point::new(10.5, 4.0), Matrix2::identity() * 0.2);
    c.bench_function("landmark_update", |b| {
        b.iter(|| {
            let mut l = lm;
            landmark_ekf::update_landmark(
                &RangeBearing,
                &mut l,
                black_box(&pose),
                black_box(&z),
                &r,
            )
        })
    });
    c.bench_function("pose_proposal_update", |b| {
        b.iter(|| {
            let (mut x, mut p) = (pose, Matrix3::identity() * 0.01);
            landmark_ekf::update_pose_proposal(
                &RangeBearing,
                &mut x,
                &mut p,
                black_box(&lm),
                black_box(&z),
                &r,
            )
        })
    });
}

fn whole_runs(c: &mut Criterion) {
    let log = paper_log(2);
    let mut group = c.benchmark_group("paper_two_loops");
    group.sample_size(10);
    let swarm = |name: &str| -> Option<SwarmStep> {
        match name {
            "lso" => LsoOptimizer::new(LsoConfig::default())
                .ok()
                .map(SwarmStep::new),
            "gfa" => GfaOptimizer::new(GfaConfig::default())
                .ok()
                .map(SwarmStep::new),
            _ => None,
        }
    };
    let configs: [(&str, Proposal, usize, usize); 10] = [
        ("fastslam2", Proposal::Optimal, 100, 1),
        ("fastslam2", Proposal::Optimal, 1000, 1),
        ("fastslam2", Proposal::Optimal, 1000, 2),
        ("fastslam1", Proposal::Motion, 100, 1),
        ("fastslam1", Proposal::Motion, 1000, 1),
        ("fastslam1", Proposal::Motion, 1000, 2),
        ("lso", Proposal::Optimal, 100, 1),
        ("gfa", Proposal::Optimal, 100, 1),
        ("fastslam2", Proposal::Optimal, 10_000, 2),
        ("fastslam1", Proposal::Motion, 10_000, 2),
    ];
    for (name, proposal, n, threads) in configs {
        let mut f = filter_with(proposal, n, &log, threads, swarm(name));
        let id = BenchmarkId::new(format!("{name}/threads={threads}"), n);
        group.bench_with_input(id, &n, |b, _| {
            b.iter(|| {
                f.run(black_box(&log.controls), &log.dts, &log.observations)
                    .map(|o| o.estimates.len())
            })
        });
    }
    group.finish();
}

/// One observation update (two mapped landmarks, resampling every time) against a map of
/// `m` landmarks shared by 100 particles.
fn map_size(c: &mut Criterion) {
    let mut group = c.benchmark_group("update_vs_map_size");
    for m in [35usize, 10_000] {
        let config = FilterConfig::new(Proposal::Optimal)
            .with_n_particles(100)
            .and_then(|c| c.with_neff_threshold(1.0))
            .and_then(|c| c.with_threads(Some(1)));
        let mut f = match config.and_then(|c| ParticleFilter::new(c, Bicycle::new(4.0)?)) {
            Ok(f) => f,
            Err(e) => panic!("valid filter configuration: {e}"),
        };
        let ring = |k: usize| {
            let t = k as f64 * 0.618_034;
            Measurement::new(5.0 + 20.0 * t.fract(), (t * 7.0).sin() * 3.0)
        };
        let all: Vec<(Measurement, u64)> = (0..m).map(|k| (ring(k), k as u64)).collect();
        if let Err(e) = f.update(&all) {
            panic!("mapping the landmarks: {e}");
        }
        let mut k = 0usize;
        group.bench_with_input(BenchmarkId::from_parameter(m), &m, |b, _| {
            b.iter(|| {
                k += 1;
                let (a, b2) = ((7 * k) % m, (7 * k + 3) % m);
                let _ = f.predict(&lsoslam_core::Control::new(0.0, 0.0), 0.025);
                f.update(black_box(&[(ring(a), a as u64), (ring(b2), b2 as u64)]))
                    .map(|r| r.resampled)
            })
        });
    }
    group.finish();
}

fn trigonometry(c: &mut Criterion) {
    let xs: Vec<f64> = (0..1024).map(|k| (k as f64 * 0.377).sin() * 3.0).collect();
    c.bench_function("sin_cos/lsoslam x1024", |b| {
        b.iter(|| {
            xs.iter()
                .map(|&x| lsoslam_core::math::trig::sin_cos(black_box(x)).0)
                .sum::<f64>()
        })
    });
    c.bench_function("sin_cos/libm x1024", |b| {
        b.iter(|| xs.iter().map(|&x| black_box(x).sin_cos().0).sum::<f64>())
    });
    c.bench_function("atan2/lsoslam x1024", |b| {
        b.iter(|| {
            xs.windows(2)
                .map(|w| lsoslam_core::math::trig::atan2(black_box(w[0]), w[1]))
                .sum::<f64>()
        })
    });
    c.bench_function("atan2/libm x1024", |b| {
        b.iter(|| {
            xs.windows(2)
                .map(|w| black_box(w[0]).atan2(w[1]))
                .sum::<f64>()
        })
    });
}

criterion_group!(benches, kernels, trigonometry, map_size, whole_runs);
criterion_main!(benches);
