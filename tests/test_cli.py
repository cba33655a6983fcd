"""The `lsoslam` command's run and bench subcommands (compare is in test_experiments.py)."""

import numpy as np
import pytest

import lsoslam
from lsoslam import cli


def test_run_prints_the_metrics_of_a_fastslam2_run(capsys):
    assert cli.main(["run", "--particles", "20", "--seed", "2"]) == 0
    out = capsys.readouterr().out
    log = lsoslam.Simulator(seed=2).run()
    expected = lsoslam.metrics.evaluate(log, lsoslam.FastSlam2(20, seed=2).run(log))
    assert "FastSLAM 2.0 (fastslam2), 20 particles" in out
    line = next(l for l in out.splitlines() if l.strip().startswith("mean_localization_error"))
    assert line.split()[-1] == "m" and float(line.split()[-2]) == round(expected["mean_localization_error"], 4)


def test_run_over_seeds_prints_intervals(capsys):
    assert cli.main(["run", "--particles", "10", "--seeds", "3", "--algorithm", "fastslam1"]) == 0
    out = capsys.readouterr().out
    assert "95% CI" in out and "seeds 1..3" in out


def test_run_takes_any_registry_algorithm_by_alias(capsys):
    assert cli.main(["run", "--particles", "5", "--algorithm", "GFA"]) == 0
    out = capsys.readouterr().out
    log = lsoslam.Simulator(seed=1).run()
    expected = lsoslam.metrics.evaluate(log, lsoslam.FastSlam2(5, seed=1, optimizer=lsoslam.GfaOptimizer(seed=1)).run(log))
    assert out.startswith("GFA-FastSLAM 2.0 (gfa-fastslam2), 5 particles")
    line = next(l for l in out.splitlines() if l.strip().startswith("mean_localization_error"))
    assert float(line.split()[-2]) == round(expected["mean_localization_error"], 4)
    with pytest.raises(SystemExit) as exc:
        cli.main(["run", "--algorithm", "ekf-slam2"])
    assert exc.value.code == 2 and "lso-fastslam2" in capsys.readouterr().err


def test_bench_prints_a_table(capsys):
    args = ["bench", "--particles", "10", "20", "--algorithms", "fastslam2", "--loops", "1", "--repeats", "1",
            "--threads", "1", "2", "--skip-extras"]
    assert cli.main(args) == 0
    out = capsys.readouterr().out
    assert "ns/particle-step" in out and "peak RSS MiB" in out
    rows = [l.split()[1:] for l in out.splitlines() if l.startswith("FastSLAM 2.0 ")]  # the label is two words
    assert [(r[1], r[2]) for r in rows] == [("10", "1"), ("10", "2"), ("20", "1"), ("20", "2")]
    # Two-thread rows carry a speed-up and the check that the bits did not change.
    assert all(r[-1] == "yes" and r[-2].endswith("x") for r in rows if r[2] == "2")


def test_bench_rounds_interleave_configurations_and_pool_their_runs(monkeypatch):
    from lsoslam.studies import bench

    calls = []
    estimate = {}

    def fake(name, n, t, loops, repeats, seed, max_seconds, preset):
        calls.append((name, t))
        k = sum(1 for c in calls if c == (name, t))  # this configuration's round, from 1
        # One thread takes 4 s a run, two threads 1 s, GFA 10 s; runs get slower each round.
        base = {("fastslam2", 1): 4.0, ("fastslam2", 2): 1.0, ("gfa-fastslam2", 1): 10.0}[(name, t)]
        est = estimate.setdefault(name, np.arange(3.0))
        return {"times": [base * k] * repeats, "steps": 10, "estimates": est.copy(),
                "peak_rss_mib": 100.0 + 10 * k * t}

    monkeypatch.setattr(bench, "_time_config", fake)
    rows = bench.run_benchmark([10], ["fastslam2"], loops=1, repeats=2, threads=[2, 1], isolate=False, rounds=3,
                               extra=[("gfa", 10, 1), ("fastslam2", 10, 1), ("gfa", 10, 1)])
    # Each configuration once per round, the rounds one after the other, duplicates dropped.
    one_round = [("fastslam2", 2), ("fastslam2", 1), ("gfa-fastslam2", 1)]
    assert calls == one_round * 3
    # Rows in order of threads; every run of every round pooled; the largest RSS kept.
    assert [(r["algorithm"], r["threads"]) for r in rows] == [("fastslam2", 1), ("fastslam2", 2), ("gfa", 1)]
    assert [r["runs"] for r in rows] == [6, 6, 6]
    assert [(r["time_s"], r["best_s"]) for r in rows] == [(8.0, 4.0), (2.0, 1.0), (20.0, 10.0)]
    assert [r["peak_rss_mib"] for r in rows] == [130.0, 160.0, 130.0]
    # The speed-up is taken against the one-thread row, whatever order the threads came in.
    assert rows[0]["speedup"] is None and rows[2]["speedup"] is None
    assert rows[1]["speedup"] == 4.0 and rows[1]["identical"] is True
    for bad in ({"rounds": 0}, {"repeats": 0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            bench.run_benchmark([10], ["fastslam2"], loops=1, threads=[1], isolate=False, **bad)


def test_bench_warns_when_a_rows_median_is_far_from_its_best(monkeypatch, capsys):
    from lsoslam.studies import bench

    # One thread runs steadily; two threads meet a slow spell (1 s, then 2 s and 2 s).
    def fake(name, n, t, loops, repeats, seed, max_seconds, preset):
        times = [1.0, 1.05, 1.1] if t == 1 else [1.0, 2.0, 2.0]
        return {"times": times, "steps": 10, "estimates": np.zeros(3), "peak_rss_mib": 1.0}

    monkeypatch.setattr(bench, "_time_config", fake)
    args = ["bench", "--particles", "10", "--algorithms", "fastslam2", "--loops", "1", "--repeats", "3",
            "--threads", "1", "2", "--skip-extras", "--in-process", "--quiet"]
    assert cli.main(args) == 0
    warning = [l for l in capsys.readouterr().out.splitlines() if l.startswith("warning:")]
    assert len(warning) == 1
    assert "1.25x the best in 1 of 2 rows" in warning[0] and "FastSLAM 2.0 N=10 threads=2: 2.00x" in warning[0]
    assert "threads=1" not in warning[0]
    # At the limit nothing is said; a single run has no spread to judge.
    rows = bench.run_benchmark([10], ["fastslam2"], loops=1, repeats=3, threads=[1], isolate=False, progress=False)
    assert bench.format_spread(rows) == "" and bench.format_spread(rows, limit=1.04) != ""
    steady = dict(rows[0], time_s=1.25, best_s=1.0)
    assert bench.format_spread([steady]) == ""
    assert bench.format_spread([dict(steady, time_s=3.0, runs=1)]) == ""


def test_bench_bad_rounds_are_an_error_not_a_traceback(capsys):
    assert cli.main(["bench", "--rounds", "0", "--skip-extras"]) == 2
    assert "rounds" in capsys.readouterr().err


def test_bench_extras_compare_the_python_loop_and_map_sizes():
    from lsoslam.studies import bench

    loop = bench.python_loop_benchmark(n_particles=10, repeats=1)
    assert loop["identical"] and loop["steps"] == 8779
    assert loop["python_s"] > 0 and loop["rust_s"] > 0
    maps = bench.map_size_benchmark(sizes=(5, 300), n_particles=10, updates=20)
    assert [m["landmarks"] for m in maps] == [5, 300]
    assert maps[0]["ratio"] == 1.0 and maps[1]["us_per_update"] > 0


def test_bad_arguments_are_an_error_not_a_traceback(capsys):
    assert cli.main(["run", "--particles", "0"]) == 2
    assert "n_particles" in capsys.readouterr().err
