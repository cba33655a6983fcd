"""The `lsoslam` command's run and bench subcommands (compare is in test_experiments.py)."""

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
    assert cli.main(["bench", "--particles", "10", "20", "--repeats", "1"]) == 0
    out = capsys.readouterr().out
    assert "ns/particle-step" in out
    assert sum(1 for l in out.splitlines() if l.startswith("fastslam2")) == 2


def test_bad_arguments_are_an_error_not_a_traceback(capsys):
    assert cli.main(["run", "--particles", "0"]) == 2
    assert "n_particles" in capsys.readouterr().err
