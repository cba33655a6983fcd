//! Criterion benchmarks: the EKF kernels and whole runs of the paper's scenario.
//! `cargo bench -p lsoslam-core` (add `-- --quick` for a short pass).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use lsoslam_core::filter::{ekf, Landmark};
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

fn filter(proposal: Proposal, n: usize, log: &Log) -> ParticleFilter {
    let m = log.motion_noise.sigma();
    let o = log.observation_noise.sigma();
    let built = FilterConfig::new(proposal)
        .with_n_particles(n)
        .and_then(|c| c.with_motion_noise(m[0], m[1]))
        .and_then(|c| c.with_observation_noise(o[0], o[1]))
        .and_then(|c| c.with_threads(Some(1)))
        .and_then(|c| ParticleFilter::new(c.with_seed(1), Bicycle::new(log.wheelbase)?));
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
            ekf::update_landmark(&RangeBearing, &mut l, black_box(&pose), black_box(&z), &r)
        })
    });
    c.bench_function("pose_proposal_update", |b| {
        b.iter(|| {
            let (mut x, mut p) = (pose, Matrix3::identity() * 0.01);
            ekf::update_pose_proposal(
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
    let log = paper_log(1);
    let mut group = c.benchmark_group("paper_one_loop");
    group.sample_size(10);
    for (name, proposal, counts) in [
        ("fastslam2", Proposal::Optimal, [20usize, 100, 1000]),
        ("fastslam1", Proposal::Motion, [20, 100, 1000]),
    ] {
        for n in counts {
            let mut f = filter(proposal, n, &log);
            group.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
                b.iter(|| {
                    f.run(black_box(&log.controls), &log.dts, &log.observations)
                        .map(|o| o.estimates.len())
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, kernels, whole_runs);
criterion_main!(benches);
