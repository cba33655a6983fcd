"""A new user's first hour (issue 19): one set of algorithm names on every subcommand, progress
bars that stay out of the way, known association refused where the log has no identities,
short reprs, and the small things (--version, defaults in --help, the licence)."""

from __future__ import annotations

import dataclasses
import io
import json
import os
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

import lsoslam
from lsoslam import _progress, algorithms, cli
from lsoslam.result import UpdateReport
from _ref import truncate_log
from _data import needs

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(os.environ.get("LSOSLAM_DATA", ROOT.parent / "shared" / "data"))


# -- 3: one spelling per algorithm, on every subcommand --------------------------------------


def _spellings(entry: algorithms.Algorithm) -> list[str]:
    return [entry.name, entry.label, entry.short, *entry.aliases, entry.name.upper(), entry.name.replace("-", "_")]


# Per subcommand: the arguments it needs, then the option that takes algorithm names and the
# attribute it lands in.
_SUBCOMMANDS = {
    "run": ([], "--algorithm", "algorithm"),
    "compare": ([], "--algorithms", "algorithms"),
    "bench": ([], "--algorithms", "algorithms"),
    "sweep": (["--parameter", "iterations", "--values", "1"], "--algorithm", "algorithm"),
    "tradeoff": ([], "--algorithms", "algorithms"),
    "swarms": ([], "--algorithms", "algorithms"),
    "dataset mrclam": (["PATH"], "--algorithm", "algorithm"),
    "dataset victoria-park": (["PATH"], "--algorithm", "algorithm"),
    "dataset freiburg": (["PATH"], "--algorithm", "algorithm"),
}


def test_the_table_covers_every_subcommand():
    parser = cli.build_parser()
    commands = set(parser._subparsers._group_actions[0].choices)  # argparse keeps them here
    assert commands == {c.split()[0] for c in _SUBCOMMANDS}
    assert set(algorithms.names()) == {"fastslam1", "fastslam2", "lso-fastslam2", "gfa-fastslam2", "pso-fastslam2", "firefly-fastslam2", "ekf-slam"}


@pytest.mark.parametrize("command", sorted(_SUBCOMMANDS))
def test_every_subcommand_takes_every_registry_name_and_alias(command):
    parser = cli.build_parser()
    needed, option, dest = _SUBCOMMANDS[command]
    for entry in algorithms.entries():
        for spelling in _spellings(entry):
            args = parser.parse_args([*command.split(), *needed, option, spelling])
            got = getattr(args, dest)
            assert (got[0] if isinstance(got, list) else got) == entry.name, (command, spelling)


@pytest.mark.parametrize("command", sorted(_SUBCOMMANDS))
def test_every_subcommand_refuses_an_unknown_name_listing_the_valid_ones(command, capsys):
    needed, option, _ = _SUBCOMMANDS[command]
    with pytest.raises(SystemExit) as exc:
        cli.build_parser().parse_args([*command.split(), *needed, option, "fastslam3"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and len(err.strip().splitlines()) == 1
    assert all(name in err for name in algorithms.names())


def test_run_takes_ekf_slam_and_prints_labels_and_units(capsys):
    assert cli.main(["run", "--algorithm", "EKF-SLAM", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("EKF-SLAM (ekf-slam), one Gaussian, preset 'paper'")
    lines = {l.split()[0]: l.split()[1:] for l in out.splitlines()[1:]}
    assert lines["mean_localization_error"][1] == "m" and lines["rmse_landmarks"][1] == "m"
    assert re.fullmatch(r"\d+\.\d\d", lines["elapsed"][0]) and lines["elapsed"][1] == "s"
    assert lines["n_landmarks_mapped"] == ["30"]


def test_bench_and_plot_legends_use_the_registry_label():
    from lsoslam.studies import bench

    row = {"algorithm": "lso", "particles": 100, "threads": 1, "steps": 10, "time_s": 1.0, "best_s": 1.0,
           "ns_per_particle_step": 1.0, "peak_rss_mib": 1.0, "speedup": None, "identical": None}
    assert bench.format_table([row]).splitlines()[2].startswith("LSO-FastSLAM 2.0 ")
    assert algorithms.label("ekf") == "EKF-SLAM" and algorithms.get("ekfslam").make(50, 3, n_threads=1).algorithm == "ekf-slam"


# -- 4: progress bars ------------------------------------------------------------------------


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_bar_shows_on_a_terminal_only(monkeypatch):
    # Under pytest stderr is captured, not a terminal: the bar is off by itself.
    assert _progress.bar(range(3)).disable
    terminal = _Terminal()
    monkeypatch.setattr("sys.stderr", terminal)
    shown = _progress.bar(range(3), desc="work")
    assert not shown.disable
    assert list(shown) == [0, 1, 2]
    assert "work" in terminal.getvalue()
    # enabled=False (--quiet, progress=False) silences it even on a terminal.
    quiet = _Terminal()
    monkeypatch.setattr("sys.stderr", quiet)
    assert list(_progress.bar(range(3), desc="work", enabled=False)) == [0, 1, 2]
    assert quiet.getvalue() == ""


def test_quiet_prints_nothing_on_stderr_even_on_a_terminal(monkeypatch, capsys):
    terminal = _Terminal()
    monkeypatch.setattr("sys.stderr", terminal)
    assert cli.main(["run", "--particles", "5", "--seeds", "2", "--quiet"]) == 0
    assert terminal.getvalue() == ""
    assert cli.main(["run", "--particles", "5", "--seeds", "2"]) == 0
    assert "FastSLAM 2.0" in terminal.getvalue()  # the bar, labelled by the algorithm
    assert "95% CI" in capsys.readouterr().out


def test_every_study_subcommand_has_quiet():
    parser = cli.build_parser()
    for command in _SUBCOMMANDS:
        needed, _, _ = _SUBCOMMANDS[command]
        assert parser.parse_args([*command.split(), *needed, "--quiet"]).quiet is True


def test_tqdm_is_a_dependency():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert any(d.startswith("tqdm") for d in project["dependencies"])


# -- 5: known association on a log without identities ---------------------------------------


@pytest.fixture(scope="module")
def anonymous_log():
    log = truncate_log(lsoslam.Simulator(preset="paper", seed=2).run(), 800)
    return dataclasses.replace(log, metadata={**log.metadata, "data_association": "unknown: run the filters with data association 'ml'"})


@pytest.mark.parametrize("make", [lambda **kw: lsoslam.FastSlam2(10, seed=1, **kw), lambda **kw: lsoslam.FastSlam1(10, seed=1, **kw),
                                  lambda **kw: lsoslam.EkfSlam(**kw)], ids=["FastSlam2", "FastSlam1", "EkfSlam"])
def test_known_association_is_refused_on_a_log_without_identities(make, anonymous_log):
    with pytest.raises(ValueError, match=r'data_association="ml"') as exc:
        make().run(anonymous_log)
    assert "\n" not in str(exc.value)
    res = make(data_association="ml").run(anonymous_log)  # what the message asks for
    assert len(res) == len(anonymous_log) and res.data_association == "ml"
    # Stepping from the log: reset(log) refuses the same, before any state changes.
    stepped = make()
    before = stepped.estimate.copy()
    with pytest.raises(ValueError, match=r'data_association="ml"'):
        stepped.reset(anonymous_log)
    assert np.array_equal(stepped.estimate, before)


def test_logs_with_identities_pass(anonymous_log):
    plain = dataclasses.replace(anonymous_log, metadata={"source": "lsoslam.Simulator"})
    assert len(lsoslam.FastSlam2(10, seed=1).run(plain)) == len(plain)


@needs(DATA / "victoria_park")
def test_the_victoria_park_reader_says_what_the_check_reads():
    log = lsoslam.datasets.load_victoria_park(DATA / "victoria_park", stop=20.0)
    with pytest.raises(ValueError, match="ml"):
        lsoslam.FastSlam2(5, seed=1).run(log)


@pytest.mark.parametrize("argv", [["run", "--feature-management"],
                                  ["dataset", "freiburg", "/nonexistent", "--feature-management", "--association", "known"]])
def test_feature_management_without_ml_is_refused_in_one_line(argv, capsys):
    assert cli.main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and "--feature-management: needs --association ml" in captured.err


# -- 8: short reprs --------------------------------------------------------------------------


def test_reprs_are_a_few_lines(anonymous_log):
    log = dataclasses.replace(anonymous_log, metadata={"source": "lsoslam.Simulator"})
    res = lsoslam.FastSlam2(10, seed=1).run(log)
    for text in (repr(log), repr(res)):
        assert len(text.splitlines()) <= 3 and len(text) < 300
    assert f"steps={len(log)}" in repr(log) and f"landmarks={len(res.landmarks)}" in repr(res)


def test_update_returns_a_dict_with_a_one_line_repr(anonymous_log):
    slam = lsoslam.FastSlam2(10, seed=1, data_association="ml")
    slam.reset(anonymous_log)
    step = int(anonymous_log.observations[0, 0])
    for k in range(step + 1):
        slam.predict(anonymous_log.controls[k], anonymous_log.dts[k])
    report = slam.update(anonymous_log.observations_at(step))
    assert isinstance(report, UpdateReport) and isinstance(report, dict)
    assert set(report) >= {"n_known", "n_new", "neff", "resampled", "degenerate"} and report["n_new"] >= 1
    assert "\n" not in repr(report) and repr(report).startswith("UpdateReport(n_known=")
    ekf = lsoslam.EkfSlam(data_association="ml")
    ekf.reset(anonymous_log)
    assert isinstance(ekf.update(anonymous_log.observations_at(step)), UpdateReport)


# -- 9: the small things ---------------------------------------------------------------------


def test_version_and_defaults_in_help(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"lsoslam {lsoslam.__version__}"
    with pytest.raises(SystemExit):
        cli.main(["run", "--help"])
    out = capsys.readouterr().out
    assert "(default: 100)" in out and "(default: fastslam2)" in out
    with pytest.raises(SystemExit):
        cli.main(["dataset", "mrclam", "--help"])
    assert "(default: 1)" in capsys.readouterr().out


@pytest.mark.parametrize("cls", [lsoslam.FastSlam2, lsoslam.FastSlam1])
def test_an_unknown_keyword_names_the_public_class(cls):
    with pytest.raises(TypeError) as exc:
        cls(particles=10)
    assert str(exc.value).startswith(f"{cls.__name__}()") and "_ParticleFilter" not in str(exc.value)
    assert "'n_particles'" in str(exc.value)


def test_the_filters_docstrings_name_both_associations():
    for cls in (lsoslam.FastSlam2, lsoslam.FastSlam1):
        first = cls.__doc__.strip().splitlines()[0]
        assert "maximum-likelihood" in first and "known" in first


def test_licence_matches_the_declared_one():
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "the lsoslam developers" in text
    assert tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["license"] == {"text": "MIT"}
    cargo = tomllib.loads((ROOT / "Cargo.toml").read_text())["workspace"]["package"]
    assert cargo["license"] == "MIT" and cargo["readme"] == "README.md" and cargo["description"]


def test_no_notebook_writes_a_recording_into_the_tree():
    # A relative .rrd path would land beside the notebook (an untracked file after a run).
    for path in sorted((ROOT / "notebooks").glob("*.ipynb")):
        source = "".join("".join(c["source"]) for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "code")
        assert not re.search(r"""path\s*=\s*["'][^"'/]*\.rrd""", source), path.name


# -- 6: the printed tables -------------------------------------------------------------------


def test_the_dataset_table_heads_its_first_column():
    from lsoslam.studies.dataset_runs import format_rows

    rows = [{"seed": 1, "time_s": 0.5, "landmarks_mapped": 3, "result": None}, {"seed": 2, "time_s": 0.7, "landmarks_mapped": 4, "result": None}]
    header = format_rows(rows).splitlines()[0].split()
    assert header[:3] == ["metric", "seed", "1"]


def test_compare_counts_runs_as_its_bar_does():
    from lsoslam.studies.experiments import run_experiment

    res = run_experiment(particles=(5,), runs=2, algorithms=("fastslam2",), references=("pcrb",), progress=False)
    assert res.format_tables().startswith("2 filter runs and 2 reference runs: 2 per cell")
