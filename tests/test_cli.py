"""The `lsoslam` command's run and bench subcommands (compare is in test_experiments.py)."""

import pytest

import lsoslam
from lsoslam import cli


def test_run_prints_the_metrics_of_a_fastslam2_run(capsys):
    assert cli.main(["run", "--particles", "20", "--seed", "2"]) == 0
    out = capsys.readouterr().out
    log = lsoslam.Simulator(seed=2).run()
    expected = lsoslam.metrics.evaluate(log, lsoslam.FastSlam2(20, seed=2).run(log))
    assert "fastslam2, 20 particles" in out
    line = next(l for l in out.splitlines() if l.strip().startswith("mean_localization_error"))
    assert float(line.split()[-1]) == round(expected["mean_localization_error"], 4)


def test_run_over_seeds_prints_intervals(capsys):
    assert cli.main(["run", "--particles", "10", "--seeds", "3", "--algorithm", "fastslam1"]) == 0
    out = capsys.readouterr().out
    assert "95% CI" in out and "seeds 1..3" in out


def test_bench_prints_a_table(capsys):
    args = ["bench", "--particles", "10", "20", "--algorithms", "fastslam2", "--loops", "1", "--repeats", "1",
            "--threads", "1", "2", "--skip-extras"]
    assert cli.main(args) == 0
    out = capsys.readouterr().out
    assert "ns/particle-step" in out and "peak RSS MiB" in out
    rows = [l.split() for l in out.splitlines() if l.startswith("fastslam2")]
    assert [(r[1], r[2]) for r in rows] == [("10", "1"), ("10", "2"), ("20", "1"), ("20", "2")]
    # Two-thread rows carry a speed-up and the check that the bits did not change.
    assert all(r[-1] == "yes" and r[-2].endswith("x") for r in rows if r[2] == "2")


def test_bench_rounds_interleave_configurations_and_pool_their_runs():
    from lsoslam import bench

    rows = bench.run_benchmark([10], ["fastslam2"], loops=1, repeats=2, threads=[1, 2], isolate=False, rounds=3,
                               extra=[("gfa", 10, 1), ("fastslam2", 10, 1)])
    # The duplicate extra is timed once; every configuration ran in each of the three rounds.
    assert [(r["algorithm"], r["threads"]) for r in rows] == [("fastslam2", 1), ("fastslam2", 2), ("gfa", 1)]
    assert [r["runs"] for r in rows] == [6, 6, 6]
    assert all(0 < r["best_s"] <= r["time_s"] for r in rows)
    assert rows[1]["identical"] is True and rows[1]["speedup"] > 0
    assert rows[2]["speedup"] is None
    with pytest.raises(ValueError, match="rounds"):
        bench.run_benchmark([10], ["fastslam2"], loops=1, repeats=1, threads=[1], isolate=False, rounds=0)


def test_bench_extras_compare_the_python_loop_and_map_sizes():
    from lsoslam import bench

    loop = bench.python_loop_benchmark(n_particles=10, repeats=1)
    assert loop["identical"] and loop["steps"] == 8779
    assert loop["python_s"] > 0 and loop["rust_s"] > 0
    maps = bench.map_size_benchmark(sizes=(5, 300), n_particles=10, updates=20)
    assert [m["landmarks"] for m in maps] == [5, 300]
    assert maps[0]["ratio"] == 1.0 and maps[1]["us_per_update"] > 0


def test_bad_arguments_are_an_error_not_a_traceback(capsys):
    assert cli.main(["run", "--particles", "0"]) == 2
    assert "n_particles" in capsys.readouterr().err
