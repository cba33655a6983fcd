"""lsoslam.algorithms: the one registry every command and study names algorithms through."""

import inspect
import math

import numpy as np
import pytest

import lsoslam
from lsoslam import algorithms, cli

CANONICAL = {
    "fastslam1": "FastSLAM 1.0",
    "fastslam2": "FastSLAM 2.0",
    "lso-fastslam2": "LSO-FastSLAM 2.0",
    "gfa-fastslam2": "GFA-FastSLAM 2.0",
    "pso-fastslam2": "PSO-FastSLAM 2.0",
    "firefly-fastslam2": "Firefly-FastSLAM 2.0",
    "ekf-slam": "EKF-SLAM",
}


# -- names -----------------------------------------------------------------------------------


def test_canonical_names_and_labels_in_registry_order():
    assert algorithms.names() == tuple(CANONICAL)
    assert {e.name: e.label for e in algorithms.entries()} == CANONICAL
    for name, label in CANONICAL.items():
        assert algorithms.get(name).name == name and algorithms.label(name) == label


@pytest.mark.parametrize(
    "alias,name",
    [("lso", "lso-fastslam2"), ("LSO", "lso-fastslam2"), ("gfa", "gfa-fastslam2"), ("pso", "pso-fastslam2"), ("firefly", "firefly-fastslam2"), ("Firefly-FastSLAM 2.0", "firefly-fastslam2"),
     ("FastSLAM2.0", "fastslam2"), ("fastslam 2.0", "fastslam2"), ("FastSLAM 1.0", "fastslam1"),
     ("lso_fastslam2", "lso-fastslam2"), ("LSO-FastSLAM 2.0", "lso-fastslam2"), ("GFA-FastSLAM2.0", "gfa-fastslam2"),
     (" Fastslam2 ", "fastslam2")],
)
def test_aliases_resolve_whatever_the_case_and_separators(alias, name):
    assert algorithms.resolve(alias) == name
    assert algorithms.get(alias) is algorithms.get(name)


@pytest.mark.parametrize("bad", ["ekf-slam2", "fastslam", "fastslam3", "lso-fastslam1", "", 7])
def test_an_unknown_name_raises_value_error_listing_the_valid_names(bad):
    with pytest.raises(ValueError) as info:
        algorithms.get(bad)
    assert all(name in str(info.value) for name in CANONICAL)


def test_label_of_a_name_outside_the_registry_is_the_name():
    assert algorithms.label("pcrb") == "pcrb" and algorithms.label("ekf-slam") == "EKF-SLAM"


def test_no_two_entries_share_a_name():
    with pytest.raises(ValueError, match="names both"):
        algorithms._index((algorithms.Algorithm("a-b", "A", "a"), algorithms.Algorithm("ab", "B", "b")))


def test_cli_name_is_an_argparse_type():
    import argparse

    assert algorithms.cli_name("gfa") == "gfa-fastslam2"
    with pytest.raises(argparse.ArgumentTypeError, match="fastslam1"):
        algorithms.cli_name("nope")


# -- parameters and factory (LSO, GFA and the plain filters) ---------------------------------


def test_parameters_are_the_optimisers_signature_defaults():
    lso = algorithms.get("lso")
    sig = inspect.signature(lsoslam.LsoOptimizer).parameters
    assert dict(lso.parameters) == {k: p.default for k, p in sig.items() if k not in ("seed", "n_lions")}
    assert lso.parameters["iterations"] == 10 and lso.parameters["step_fraction"] == 0.1
    assert math.isinf(lso.parameters["king_step_max"])
    assert dict(algorithms.get("gfa").parameters) == {"iterations": 5, "attraction": 0.5, "rotation": 0.2, "min_radius": 0.01}
    assert dict(algorithms.get("fastslam2").parameters) == {} and algorithms.get("fastslam1").optimizer_class is None
    with pytest.raises(TypeError):
        lso.parameters["iterations"] = 3  # read-only: the default lives in the optimiser


@pytest.mark.parametrize("name", ["fastslam1", "fastslam2", "lso-fastslam2", "gfa-fastslam2"])
def test_make_builds_the_named_algorithm_seeded_like_the_filter(name):
    slam = algorithms.get(name).make(12, 4, n_threads=1)
    assert slam.algorithm == name and slam.n_particles == 12 and slam.seed == 4 and slam.n_threads == 1
    if slam.optimizer is not None:
        assert slam.optimizer.seed == 4


def test_make_routes_optimiser_parameters_and_matches_a_direct_build():
    slam = algorithms.get("lso").make(10, 2, iterations=3, step_fraction=0.05, neff_threshold=0.5)
    assert slam.optimizer.iterations == 3 and slam.optimizer.step_fraction == 0.05 and slam.neff_threshold == 0.5
    log = lsoslam.Simulator(seed=2).run()
    direct = lsoslam.FastSlam2(10, seed=2, neff_threshold=0.5,
                               optimizer=lsoslam.LsoOptimizer(iterations=3, step_fraction=0.05, seed=2)).run(log)
    np.testing.assert_array_equal(slam.run(log).estimates, direct.estimates)


@pytest.mark.parametrize(
    "name,params,word",
    [("fastslam2", {"iterations": 3}, "iterations"), ("lso", {"n_lions": 5}, "n_lions"),
     ("gfa", {"optimizer": None}, "optimizer"), ("lso", {"iterations": -1}, "iterations"),
     ("fastslam1", {"weighting": "marginal"}, "weighting")],
)
def test_make_rejects_what_the_algorithm_does_not_take(name, params, word):
    with pytest.raises(ValueError, match=word):
        algorithms.get(name).make(5, 1, **params)


def test_check_params_canonicalises_drops_the_seed_and_fails_early():
    assert algorithms.check_params({"LSO": {"iterations": 2, "seed": 9}}) == {"lso-fastslam2": {"iterations": 2}}
    assert algorithms.check_params(None) == {}
    with pytest.raises(ValueError, match="twice"):
        algorithms.check_params({"lso": {}, "lso-fastslam2": {}})
    with pytest.raises(ValueError, match="attraction"):
        algorithms.check_params({"gfa": {"attraction": 2.0}})


def test_a_missing_optimiser_class_fails_with_import_error_for_its_entry_only():
    ghost = algorithms.Algorithm("ghost-fastslam2", "Ghost", "ghost", optimizer_name="NoSuchOptimizer")
    with pytest.raises(ImportError, match="NoSuchOptimizer"):
        ghost.make(5, 1)
    assert algorithms.get("lso").make(5, 1).algorithm == "lso-fastslam2"


def test_every_command_accepts_every_registry_name(monkeypatch):
    # The parsers take any registry name or alias (no hand-kept choices list); parsing only,
    # so this holds whether or not the optimiser class is built.
    import argparse

    real = argparse.ArgumentParser.parse_args
    seen = []

    def parse(self, *args, **kwargs):
        ns = real(self, *args, **kwargs)
        seen.append(ns)
        ns.func = lambda _: 0
        return ns

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", parse)
    for argv in (["run", "--algorithm", "pso"], ["compare", "--algorithms", "pso", "LSO"],
                 ["sweep", "--algorithm", "pso", "--parameter", "iterations", "--values", "1"], ["bench", "--algorithms", "pso"],
                 ["tradeoff", "--algorithms", "pso-fastslam2"], ["dataset", "freiburg", ".", "--algorithm", "pso"]):
        assert cli.main(argv) == 0
        got = getattr(seen[-1], "algorithm", None) or seen[-1].algorithms
        assert "pso-fastslam2" in ([got] if isinstance(got, str) else got), argv
    assert seen[1].algorithms == ["pso-fastslam2", "lso-fastslam2"]


# -- PSO-FastSLAM 2.0 -------------------------------------------------------------------------
# These need lsoslam.PsoOptimizer (the lead's branch); they fail until it is merged.

PSO_DEFAULTS = {"iterations": 10, "inertia": 0.7298, "cognitive": 1.49618, "social": 1.49618, "velocity_fraction": 0.2}


def test_pso_entry_resolves_lsoslam_pso_optimizer():
    entry = algorithms.get("pso")
    assert entry.optimizer_class is lsoslam.PsoOptimizer
    # The population size applies to minimize only; the rest are swept, defaults from the class.
    assert dict(entry.parameters) == PSO_DEFAULTS


def test_pso_make_builds_pso_fastslam2():
    slam = algorithms.get("PSO").make(10, 3, iterations=2, n_threads=1)
    assert slam.algorithm == "pso-fastslam2"
    assert isinstance(slam.optimizer, lsoslam.PsoOptimizer) and slam.optimizer.seed == 3 and slam.optimizer.iterations == 2
    log = lsoslam.Simulator(seed=3).run()
    res = slam.run(log)
    assert res.algorithm == "pso-fastslam2" and np.isfinite(res.estimates).all()


def test_pso_zero_iterations_is_fastslam2():
    log = lsoslam.Simulator(seed=1).run()
    pso = algorithms.get("pso").make(10, 1, iterations=0).run(log)
    plain = algorithms.get("fastslam2").make(10, 1).run(log)
    np.testing.assert_array_equal(pso.estimates, plain.estimates)


def test_pso_in_compare_and_sweep(tmp_path, capsys):
    from lsoslam.studies.experiments import run_experiment
    from lsoslam.studies.sweep import run_sweep

    res = run_experiment(particles=(5,), runs=2, algorithms=("fastslam2", "pso"), params={"pso": {"iterations": 2}},
                         progress=False, references=())
    assert res.algorithms == ("fastslam2", "pso-fastslam2")
    assert {r["algorithm"] for r in res.runs} == {"fastslam2", "pso-fastslam2"}
    assert res.settings["params"]["pso-fastslam2"] == {**PSO_DEFAULTS, "iterations": 2}
    assert "PSO-FastSLAM 2.0" in res.format_tables()
    rows = run_sweep("inertia", [0.5], algorithm="pso", particles=(5,), runs=2, progress=False)
    assert rows[0]["parameter"] == "inertia" and np.isfinite(rows[0]["mean_localization_error"])
    out = tmp_path / "cmp"
    assert cli.main(["compare", "--algorithms", "pso", "--particles", "5", "--runs", "1", "--pso-iterations", "1",
                     "--out", str(out), "--quiet"]) == 0
    assert "PSO-FastSLAM 2.0" in capsys.readouterr().out
