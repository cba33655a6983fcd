"""lsoslam.studies.tradeoff: accuracy against time per (algorithm, N), and the pick per time budget."""

import csv
import json
import math
import statistics

import numpy as np
import pytest
from scipy import stats as scipy_stats

import lsoslam
from lsoslam import cli
from lsoslam.studies.tradeoff import TradeoffResult, make_filter, run_tradeoff


@pytest.fixture(scope="module")
def small():
    """Two algorithms (one by its alias), N given out of order, two seeds: well under a second."""
    return run_tradeoff(("fastslam2", "gfa"), particles=(30, 10), seeds=2)


def test_one_row_per_algorithm_and_particle_count(small):
    assert small.algorithms == ("fastslam2", "gfa-fastslam2")
    assert small.particles == (10, 30) and small.seeds == (1, 2)
    cells = small.cells()
    assert [(c["algorithm"], c["particles"], c["runs"]) for c in cells] == [
        ("fastslam2", 10, 2), ("fastslam2", 30, 2), ("gfa-fastslam2", 10, 2), ("gfa-fastslam2", 30, 2)]
    assert sorted((r["algorithm"], r["particles"], r["seed"]) for r in small.runs) == sorted(
        (a, n, s) for a in small.algorithms for n in (10, 30) for s in (1, 2))
    assert small.skipped == {"fastslam2": [], "gfa-fastslam2": []}
    assert small.settings["steps"] == len(lsoslam.Simulator(preset="paper", seed=1, loops=1).run())


def test_errors_are_those_of_direct_runs_and_intervals_are_student_t(small):
    log = lsoslam.Simulator(preset="paper", seed=2, loops=1).run()
    direct = {
        "fastslam2": lsoslam.FastSlam2(30, seed=2).run(log),
        "gfa-fastslam2": lsoslam.FastSlam2(30, seed=2, optimizer=lsoslam.GfaOptimizer(seed=2)).run(log),
    }
    for alg, res in direct.items():
        row = next(r for r in small.runs if (r["algorithm"], r["particles"], r["seed"]) == (alg, 30, 2))
        assert row["mean_localization_error"] == lsoslam.metrics.evaluate(log, res)["mean_localization_error"]
    for c in small.cells():
        errors = [r["mean_localization_error"] for r in small.runs if (r["algorithm"], r["particles"]) == (c["algorithm"], c["particles"])]
        assert c["mean_localization_error"] == pytest.approx(np.mean(errors), rel=1e-12)
        half = scipy_stats.t.ppf(0.975, len(errors) - 1) * np.std(errors, ddof=1) / math.sqrt(len(errors))
        assert c["ci95"] == pytest.approx(half, rel=1e-3)
        assert c["ci_low"] < c["mean_localization_error"] < c["ci_high"]


def test_times_are_positive_and_the_median_of_the_runs(small):
    assert all(r["time_s"] > 0 for r in small.runs)
    for c in small.cells():
        times = [r["time_s"] for r in small.runs if (r["algorithm"], r["particles"]) == (c["algorithm"], c["particles"])]
        assert c["time_median_s"] == statistics.median(times) > 0
        assert c["time_min_s"] <= c["time_median_s"] <= c["time_max_s"]


def test_budget_picks_fit_the_budget_and_are_the_largest_that_do(small):
    cells = small.cells()
    tight = min(c["time_median_s"] for c in cells)
    rows = small.budget_table([1e-7, tight, 1e6])
    assert [r["budget_s"] for r in rows] == [1e-7, tight, 1e6]
    assert all(c is None for c in rows[0]["picks"].values()) and rows[0]["best"] is None
    assert sum(c is not None for c in rows[1]["picks"].values()) >= 1
    assert {a: c["particles"] for a, c in rows[2]["picks"].items()} == {"fastslam2": 30, "gfa-fastslam2": 30}
    for row in rows:
        for alg, pick in row["picks"].items():
            own = [c for c in cells if c["algorithm"] == alg]
            fitting = [c["particles"] for c in own if c["time_median_s"] <= row["budget_s"]]
            assert (pick is None) == (not fitting)
            if pick is not None:
                assert pick["time_median_s"] <= row["budget_s"] and pick["particles"] == max(fitting)
        picked = {a: c for a, c in row["picks"].items() if c is not None}
        if picked:
            assert row["best"] == min(picked, key=lambda a: picked[a]["mean_localization_error"])


def _synthetic(cells):
    """A TradeoffResult from {(algorithm, N): [(time, error) per seed]}."""
    runs = [{"algorithm": a, "particles": n, "seed": s, "time_s": t, "mean_localization_error": e}
            for (a, n), per_seed in cells.items() for s, (t, e) in enumerate(per_seed, 1)]
    algorithms = tuple(dict.fromkeys(a for a, _ in cells))
    particles = tuple(sorted({n for _, n in cells}))
    seeds = tuple(range(1, 1 + len(next(iter(cells.values())))))
    return TradeoffResult(runs=runs, algorithms=algorithms, particles=particles, seeds=seeds)


def test_budget_verdicts_on_known_numbers():
    res = _synthetic({
        ("fastslam2", 10): [(0.1, 1.0), (0.1, 1.1), (0.1, 0.9)],
        ("fastslam2", 100): [(1.0, 0.5), (1.0, 0.55), (1.0, 0.45)],
        ("lso-fastslam2", 10): [(0.05, 2.0), (0.05, 2.1), (0.05, 1.9)],
        ("lso-fastslam2", 100): [(0.3, 0.8), (0.5, 1.6), (0.9, 0.3)],
    })
    lso100 = next(c for c in res.cells() if (c["algorithm"], c["particles"]) == ("lso-fastslam2", 100))
    assert (lso100["time_median_s"], lso100["time_min_s"], lso100["time_max_s"]) == (0.5, 0.3, 0.9)
    by_budget = {r["budget_s"]: r for r in res.budget_table([0.01, 0.07, 0.2, 0.4, 0.7, 2.0])}
    # The median decides: one run of LSO at N=100 fits 0.4 s, its median does not.
    assert by_budget[0.4]["picks"]["lso-fastslam2"]["particles"] == 10
    assert by_budget[0.01]["best"] is None
    # One algorithm fits: nothing to compare.
    only = by_budget[0.07]
    assert only["best"] == "lso-fastslam2" and only["runner_up"] is None and only["beyond_intervals"] is None
    # 1.0 +- 0.25 against 2.0 +- 0.25, the same difference on every seed: clear, paired lead 1.0 +- 0.
    clear = by_budget[0.2]
    assert clear["best"] == "fastslam2" and clear["runner_up"] == "lso-fastslam2"
    assert clear["beyond_intervals"] is True and clear["overlapping"] == []
    assert clear["paired_difference"] == pytest.approx(1.0) and clear["paired_ci95"] == pytest.approx(0.0, abs=1e-12)
    # LSO at N=100 (mean 0.9, wide) against FastSLAM 2.0 at N=10 (mean 1.0): better but overlapping.
    close = by_budget[0.7]
    assert close["picks"]["lso-fastslam2"]["particles"] == 100 and close["picks"]["fastslam2"]["particles"] == 10
    assert close["best"] == "lso-fastslam2" and close["beyond_intervals"] is False and close["overlapping"] == ["fastslam2"]
    assert by_budget[2.0]["best"] == "fastslam2" and by_budget[2.0]["picks"]["fastslam2"]["particles"] == 100
    text = res.format_tables([0.01, 0.07, 0.2, 0.7, 2.0])
    assert "overlaps FastSLAM 2.0" in text and "beyond intervals" in text


def test_one_seed_leaves_the_verdict_undefined():
    res = _synthetic({("fastslam2", 10): [(0.1, 1.0)], ("fastslam1", 10): [(0.1, 2.0)]})
    row = res.budget_table([1.0])[0]
    assert row["best"] == "fastslam2" and row["beyond_intervals"] is None and row["overlapping"] == []
    assert math.isnan(res.cells()[0]["ci95"])


def test_a_run_over_max_seconds_skips_the_larger_counts():
    seen = []
    res = run_tradeoff(("fastslam1",), particles=(10, 30, 100), seeds=2, max_seconds=1e-9, progress=seen.append)
    assert [(c["particles"], c["runs"]) for c in res.cells()] == [(10, 2)]
    assert res.skipped == {"fastslam1": [30, 100]}
    assert seen == res.runs and len(seen) == 2


def test_save_writes_csv_json_and_png_that_parse(small, tmp_path):
    budgets = [0.01, 0.1, 1.0]
    paths = small.save(tmp_path / "out", budgets)
    assert sorted(p.name for p in paths) == sorted(
        ["tradeoff_runs.csv", "tradeoff.csv", "tradeoff_budgets.csv", "tradeoff.json", "tradeoff.png"])
    with (tmp_path / "out" / "tradeoff_runs.csv").open() as fh:
        runs = list(csv.DictReader(fh))
    assert len(runs) == 8 and all(float(r["time_s"]) > 0 for r in runs)
    with (tmp_path / "out" / "tradeoff.csv").open() as fh:
        cells = list(csv.DictReader(fh))
    assert [(r["algorithm"], int(r["particles"])) for r in cells] == [(c["algorithm"], c["particles"]) for c in small.cells()]
    with (tmp_path / "out" / "tradeoff_budgets.csv").open() as fh:
        picks = list(csv.DictReader(fh))
    expected = sum(c is not None for b in small.budget_table(budgets) for c in b["picks"].values())
    assert len(picks) == expected and all(float(p["time_median_s"]) <= float(p["budget_s"]) for p in picks)

    def no_nan(name):
        raise AssertionError(f"non-standard JSON constant {name}")

    summary = json.loads((tmp_path / "out" / "tradeoff.json").read_text(), parse_constant=no_nan)
    assert summary["settings"]["algorithms"] == ["fastslam2", "gfa-fastslam2"] and summary["settings"]["budgets_s"] == budgets
    assert len(summary["cells"]) == 4 and len(summary["runs"]) == 8 and len(summary["budgets"]) == 3
    png = tmp_path / "out" / "tradeoff.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.image

    image = matplotlib.image.imread(png)
    assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] > 100


def test_the_plot_has_one_line_per_algorithm_on_a_log_axis(small):
    ax = small.plot(budgets=[0.02])
    assert ax.get_xscale() == "log"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["FastSLAM 2.0", "GFA-FastSLAM 2.0"]
    assert sorted(t.get_text() for t in ax.texts) == ["10", "10", "30", "30"]


def test_filters_are_single_threaded_and_aliases_resolve():
    lso = make_filter("lso", 20, 3)
    assert lso.algorithm == "lso-fastslam2" and lso.n_threads == 1 and lso.optimizer.seed == 3
    assert make_filter("gfa", 20, 3).algorithm == "gfa-fastslam2"
    fs1 = make_filter("fastslam1", 20, 3)
    assert isinstance(fs1, lsoslam.FastSlam1) and fs1.n_threads == 1


@pytest.mark.parametrize(
    "kwargs,word",
    [({"algorithms": ("ekf-slam2",)}, "algorithm"), ({"algorithms": ("lso", "lso-fastslam2")}, "algorithms"),
     ({"particles": (0, 10)}, "particles"), ({"particles": (10, 10)}, "particles"), ({"seeds": 0}, "seeds"),
     ({"max_seconds": 0.0}, "max_seconds"), ({"params": {"lso": {"iterations": -1}}}, "iterations")],
)
def test_bad_arguments_are_rejected(kwargs, word):
    args = {"algorithms": ("fastslam2",), "particles": (10,), "seeds": 1, **kwargs}
    with pytest.raises(ValueError, match=word):
        run_tradeoff(**args)


def test_cli_tradeoff(tmp_path, capsys):
    out = tmp_path / "cli"
    argv = ["tradeoff", "--algorithms", "fastslam1", "lso", "--particles", "10", "--seeds", "2", "--budgets", "0.001", "10",
            "--out", str(out), "--quiet"]
    assert cli.main(argv) == 0
    text = capsys.readouterr().out
    assert "FastSLAM 1.0" in text and "LSO-FastSLAM 2.0" in text and f"saved to {out}" in text
    budget_lines = [line for line in text.splitlines() if line.split()[:1] in (["0.001"], ["10"])]
    assert len(budget_lines) == 2
    summary = json.loads((out / "tradeoff.json").read_text())
    assert summary["settings"]["algorithms"] == ["fastslam1", "lso-fastslam2"] and len(summary["runs"]) == 4
    assert (out / "tradeoff.png").stat().st_size > 0


def test_cli_bad_budget_is_an_error_not_a_traceback(tmp_path, capsys):
    assert cli.main(["tradeoff", "--budgets", "0", "--out", str(tmp_path), "--quiet"]) == 2
    assert "budgets" in capsys.readouterr().err
