//! Unit tests of the lion swarm (kept apart from `lso.rs` to hold it under the size limit).

use super::*;
use crate::rng::{stream, Domain};
use crate::swarm::{objectives, Minimum, Space};

/// Lion indices best first, ties by index; NaN ranks as -inf: [`rank_again`] from `0..n`.
fn rank_order(fitness: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..fitness.len()).collect();
    rank_again(fitness, &mut order, &mut Vec::new());
    order
}

#[test]
fn rank_order_is_the_total_order_best_first_ties_by_index() {
    let fitness = [
        1.0,
        f64::NAN,
        -0.0,
        0.0,
        f64::INFINITY,
        1.0,
        f64::NEG_INFINITY,
        -3.5,
        f64::MIN_POSITIVE,
        -f64::MIN_POSITIVE,
    ];
    let rank = |f: f64| if f.is_nan() { f64::NEG_INFINITY } else { f };
    let mut expected: Vec<usize> = (0..fitness.len()).collect();
    expected.sort_by(|&a, &b| {
        rank(fitness[b])
            .total_cmp(&rank(fitness[a]))
            .then(a.cmp(&b))
    });
    assert_eq!(rank_order(&fitness), expected);
    assert_eq!(expected[..3], [4, 0, 5]);
    // From any previous ranking, by insertion or (far from it) by the sort, the same order.
    let mut keys = Vec::new();
    let n = fitness.len();
    for start in [
        (0..n).rev().collect::<Vec<_>>(),
        expected.clone(),
        vec![3, 1, 4, 0, 5, 9, 2, 6, 8, 7],
    ] {
        let mut order = start;
        rank_again(&fitness, &mut order, &mut keys);
        assert_eq!(order, expected);
    }
}

/// A thousand lions with repeated values, re-ranked from orders near and far from the
/// answer (a few moves, which insertion handles, and a shuffle, which exhausts its budget).
#[test]
fn ranking_again_equals_a_fresh_sort() {
    let mut rng = stream(3, Domain::Optimizer);
    let n = 1000;
    let mut fitness: Vec<f64> = (0..n)
        .map(|_| (rng.random::<f64>() * 50.0).floor())
        .collect();
    fitness[17] = f64::NAN;
    let rank = |f: f64| if f.is_nan() { f64::NEG_INFINITY } else { f };
    let sorted = |fitness: &[f64]| {
        let mut expected: Vec<usize> = (0..n).collect();
        expected.sort_by(|&a, &b| {
            rank(fitness[b])
                .total_cmp(&rank(fitness[a]))
                .then(a.cmp(&b))
        });
        expected
    };
    let mut keys = Vec::new();
    let mut order: Vec<usize> = (0..n).collect();
    rank_again(&fitness, &mut order, &mut keys);
    assert_eq!(order, sorted(&fitness));
    // An iteration's greedy moves: some lions improve.
    for i in (0..n).step_by(7) {
        fitness[i] += 3.0;
    }
    rank_again(&fitness, &mut order, &mut keys);
    assert_eq!(order, sorted(&fitness));
    // A shuffled previous ranking.
    shuffle(&mut order, &mut rng);
    rank_again(&fitness, &mut order, &mut keys);
    assert_eq!(order, sorted(&fitness));
}

fn solve(
    name: &str,
    dims: usize,
    config: LsoConfig,
    half_width: f64,
    shift: f64,
) -> Result<Minimum> {
    let f = objectives::by_name(name)?;
    let opt = LsoOptimizer::new(config)?;
    let lower = vec![shift - half_width; dims];
    let upper = vec![shift + half_width; dims];
    let mut eval = |c: &[f64], out: &mut [f64]| {
        for (k, v) in out.iter_mut().enumerate() {
            let x: Vec<f64> = c[k * dims..(k + 1) * dims]
                .iter()
                .map(|v| v - shift)
                .collect();
            *v = f(&x);
        }
    };
    opt.minimize(&mut eval, &lower, &upper, None)
}

#[test]
fn paper_mode_solves_the_sphere() -> Result<()> {
    // Budget: 30 lions and 200 iterations per dimension.
    for dims in [2, 5, 10] {
        for variant in [LsoVariant::Invariant, LsoVariant::Faithful] {
            let cfg = LsoConfig {
                iterations: 200 * dims,
                n_lions: 30,
                seed: 7,
                variant,
                ..LsoConfig::default()
            };
            let m = solve("sphere", dims, cfg, 5.0, 0.0)?;
            assert!(m.fun < 1e-6, "{dims} dims, {variant:?}: {}", m.fun);
            assert_eq!(m.history.len(), 200 * dims);
        }
    }
    Ok(())
}

#[test]
fn greedy_history_never_worsens() -> Result<()> {
    for mode in [LsoMode::Paper, LsoMode::Original] {
        let cfg = LsoConfig {
            iterations: 50,
            mode,
            seed: 3,
            ..LsoConfig::default()
        };
        let m = solve("rastrigin", 4, cfg, 5.12, 0.0)?;
        for w in m.history.windows(2) {
            assert!(w[1].best_fitness >= w[0].best_fitness);
        }
    }
    Ok(())
}

#[test]
fn invariant_variant_does_not_depend_on_the_origin() -> Result<()> {
    for variant in [LsoVariant::Invariant, LsoVariant::Faithful] {
        let cfg = LsoConfig {
            iterations: 60,
            seed: 11,
            variant,
            ..LsoConfig::default()
        };
        let near = solve("sphere", 3, cfg.clone(), 5.0, 0.0)?.fun;
        let far = solve("sphere", 3, cfg, 5.0, 1000.0)?.fun;
        if variant == LsoVariant::Invariant {
            assert!(
                far < 1e-3 && near < 1e-3,
                "invariant: near {near}, far {far}"
            );
        } else {
            // 1000 m from the origin, c (1 + alpha gamma) scatters the cubs across
            // thousands of units and greedy selection rejects nearly every move.
            assert!(
                far > 100.0 * near.max(1e-12),
                "faithful: near {near}, far {far}"
            );
        }
    }
    Ok(())
}

/// A space without dimensions has nothing to move: no evaluation, and no panic from
/// walking rows of zero values.
#[test]
fn zero_dimensions_do_nothing() -> Result<()> {
    struct Counting(usize);
    impl Objective for Counting {
        fn evaluate(&mut self, _: &[f64], owners: &[usize], fitness: &mut [f64]) {
            self.0 += owners.len();
            fitness.iter_mut().for_each(|f| *f = 1.0);
        }
    }
    let opt = LsoOptimizer::new(LsoConfig::default())?;
    let mut fitness = vec![0.0, -1.0, -2.0];
    let mut objective = Counting(0);
    let mut history = crate::swarm::History::default();
    let population = Population {
        space: &Space::euclidean(0),
        positions: &mut [],
        fitness: &mut fitness,
        bounds: None,
        weights: None,
    };
    let evaluations = opt.optimize(
        population,
        &mut objective,
        &mut stream(1, Domain::Optimizer),
        Some(&mut history),
    );
    assert_eq!((evaluations, objective.0), (0, 0));
    assert_eq!(fitness, [0.0, -1.0, -2.0]);
    assert!(history.0.is_empty());
    assert_eq!(Space::euclidean(0).diversity(&[], 3), 0.0);
    Ok(())
}

/// Positions, fitness bits, evaluations and history of one paper-mode run of `run` with
/// the king's search evaluated `king_batch_values` coordinates at a time.
fn run_batched(
    space: &Space,
    bounded: bool,
    king_batch_values: usize,
) -> Result<(Vec<u64>, Vec<u64>, usize, crate::swarm::History)> {
    let (n, dims) = (11, space.dims());
    let opt = LsoOptimizer::new(LsoConfig {
        n_lions: n,
        iterations: 6,
        seed: 5,
        ..LsoConfig::default()
    })?;
    let mut rng = stream(9, Domain::Optimizer);
    let mut positions: Vec<f64> = (0..n * dims)
        .map(|_| rng.random::<f64>() * 4.0 - 2.0)
        .collect();
    // A bowl off the origin, so that the king's moves are accepted and rejected alike.
    let mut objective = |c: &[f64], out: &mut [f64]| {
        for (k, v) in out.iter_mut().enumerate() {
            *v = -c[k * dims..(k + 1) * dims]
                .iter()
                .enumerate()
                .map(|(d, x)| (x - 0.3 * d as f64).powi(2))
                .sum::<f64>();
        }
    };
    let mut fitness = vec![0.0; n];
    let owners: Vec<usize> = (0..n).collect();
    struct Plain<'a>(&'a mut dyn FnMut(&[f64], &mut [f64]));
    impl Objective for Plain<'_> {
        fn evaluate(&mut self, c: &[f64], _: &[usize], out: &mut [f64]) {
            (self.0)(c, out);
        }
    }
    let mut objective = Plain(&mut objective);
    objective.evaluate(&positions, &owners, &mut fitness);
    let (lower, upper) = (vec![-2.0; dims], vec![2.0; dims]);
    let mut history = crate::swarm::History::default();
    let population = Population {
        space,
        positions: &mut positions,
        fitness: &mut fitness,
        bounds: bounded.then_some((&lower[..], &upper[..])),
        weights: None,
    };
    let evaluations = opt.run(
        population,
        &mut objective,
        &mut stream(1, Domain::Optimizer),
        Some(&mut history),
        king_batch_values,
    );
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    Ok((bits(&positions), bits(&fitness), evaluations, history))
}

#[test]
fn king_search_in_batches_is_bit_identical_to_one_batch() -> Result<()> {
    for (space, bounded) in [
        (Space::euclidean(5), true),
        (Space::euclidean(5), false),
        (Space::pose(), false),
    ] {
        let dims = space.dims();
        let whole = run_batched(&space, bounded, usize::MAX)?;
        // One candidate per batch, a batch size that does not divide the search, and the
        // production limit.
        for limit in [1, 7 * dims, KING_BATCH_VALUES] {
            let batched = run_batched(&space, bounded, limit)?;
            assert_eq!(batched.0, whole.0, "positions, limit {limit}");
            assert_eq!(batched.1, whole.1, "fitness, limit {limit}");
            assert_eq!(batched.2, whole.2, "evaluations, limit {limit}");
            assert_eq!(batched.3 .0, whole.3 .0, "history, limit {limit}");
        }
        // The run moved the pride: the comparison is not between two no-ops.
        let best: Vec<f64> = whole.3 .0.iter().map(|s| s.best_fitness).collect();
        assert!(best[best.len() - 1] > best[0], "{best:?}");
    }
    Ok(())
}

#[test]
fn minimize_refuses_a_king_search_past_its_budget_before_any_work() -> Result<()> {
    let opt = LsoOptimizer::new(LsoConfig {
        n_lions: 10,
        iterations: 5,
        ..LsoConfig::default()
    })?;
    let dims = 100_000;
    let mut calls = 0;
    let mut f = |_: &[f64], out: &mut [f64]| {
        calls += 1;
        out.fill(0.0);
    };
    let err = opt
        .minimize(&mut f, &vec![-1.0; dims], &vec![1.0; dims], None)
        .expect_err("10 lions in 1e5 dimensions exceed the king's budget");
    let text = err.to_string();
    assert!(
        text.contains("n_lions") && text.contains("D = 100000"),
        "{text}"
    );
    assert!(text.contains(&(10 * dims * dims).to_string()), "{text}");
    assert_eq!(calls, 0);
    // At the budget exactly, and in the original mode (n D per iteration), it runs.
    assert_eq!(LsoOptimizer::king_values(4, 5_000), Some(MAX_KING_VALUES));
    assert!(LsoOptimizer::king_values(10, 10_000) > Some(MAX_KING_VALUES));
    assert_eq!(LsoOptimizer::king_values(usize::MAX, usize::MAX), None);
    let original = LsoOptimizer::new(LsoConfig {
        n_lions: 2,
        iterations: 1,
        mode: LsoMode::Original,
        ..LsoConfig::default()
    })?;
    let mut g = |_: &[f64], out: &mut [f64]| out.fill(0.0);
    assert!(original
        .minimize(&mut g, &vec![-1.0; 50_000], &vec![1.0; 50_000], None)
        .is_ok());
    Ok(())
}

#[test]
fn rejects_bad_parameters() {
    assert!(LsoOptimizer::new(LsoConfig {
        n_lions: 1,
        ..LsoConfig::default()
    })
    .is_err());
    assert!(LsoOptimizer::new(LsoConfig {
        adult_fraction: 0.7,
        ..LsoConfig::default()
    })
    .is_err());
    assert!(LsoOptimizer::new(LsoConfig {
        crossover: 1.5,
        ..LsoConfig::default()
    })
    .is_err());
    assert!(LsoOptimizer::new(LsoConfig {
        king_step_max: 0.0,
        ..LsoConfig::default()
    })
    .is_err());
}
