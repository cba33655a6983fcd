"""`lsoslam bench --peers`: the peer rows, the "peer not built" path and the table, with no
third-party program needed (a stand-in script plays a built peer)."""

import os
import stat

import pytest

from lsoslam import cli
from lsoslam.studies import peers


def _rows():
    # lsoslam rows as run_benchmark gives them (one and two threads).
    return [
        {"algorithm": "fastslam1", "particles": 100, "threads": 1, "time_s": 0.05, "best_s": 0.04},
        {"algorithm": "fastslam1", "particles": 100, "threads": 2, "time_s": 0.04, "best_s": 0.03},
        {"algorithm": "fastslam2", "particles": 1000, "threads": 1, "time_s": 0.5, "best_s": 0.45},
    ]


def test_absent_peers_get_a_row_that_says_so(tmp_path):
    out = peers.compare(_rows(), repeats=1, where=tmp_path, equal_noise=False)
    # FastSLAM 1.0 beside FasterSLAM; FastSLAM 2.0 beside FasterSLAM and RomeoV/FastSLAM;
    # the two-thread row is not compared.
    assert [(r["algorithm"], r["particles"], r["peer"]) for r in out] == [
        ("fastslam1", 100, "FasterSLAM"), ("fastslam2", 1000, "FasterSLAM"), ("fastslam2", 1000, "RomeoV/FastSLAM")]
    assert all(r["status"] == "not built" and r["ratio"] is None for r in out)
    table = peers.format_peers(out)
    assert table.count("peer not built") == 3
    assert "build_fasterslam.sh" in table and "build_romeov_fastslam.sh" in table
    assert "sigma/sqrt(3)" in table


def _fake_peer(where, peer, exit_code=0):
    program = where / peer.binary
    program.parent.mkdir(parents=True)
    (where / peer.workdir).mkdir(parents=True)
    # Records its arguments and folder, as the peer would read its map from there.
    program.write_text(f"#!/bin/sh\necho \"$PWD $*\" >> {where}/calls\nexit {exit_code}\n")
    program.chmod(program.stat().st_mode | stat.S_IXUSR)
    return program


def test_a_built_peer_is_timed_on_the_rows_particle_count(tmp_path):
    faster = next(p for p in peers.PEERS if p.name == "FasterSLAM")
    romeov = next(p for p in peers.PEERS if p.name == "RomeoV/FastSLAM")
    _fake_peer(tmp_path, faster)
    _fake_peer(tmp_path, romeov)
    out = peers.compare(_rows(), repeats=2, where=tmp_path, equal_noise=False)
    timed = {(r["peer"], r["algorithm"]): r for r in out}
    row = timed[("FasterSLAM", "fastslam1")]
    assert row["status"] == "ok" and row["peer_time_s"] > 0
    assert row["ratio"] == pytest.approx(0.05 / row["peer_time_s"])
    calls = (tmp_path / "calls").read_text().splitlines()
    # Two runs at 100 particles and two at 1,000 (shared by the rows beside FasterSLAM), each
    # in the peer's source folder with the map and the particle count.
    assert sorted(c.split(" ", 1)[1] for c in calls) == sorted(
        ["input_data/example_webmap.mat 1 100"] * 2 + ["input_data/example_webmap.mat 1 1000"] * 2)
    assert all(c.startswith(str(tmp_path / faster.workdir)) for c in calls)
    # RomeoV/FastSLAM has 100 particles compiled in: not run at 1,000, and the row says why.
    assert timed[("RomeoV/FastSLAM", "fastslam2")]["status"] == "runs 100 particles only"
    table = peers.format_peers(out)
    assert "runs 100 particles only" in table and "peer not built" not in table
    assert f"{row['ratio']:.2f}x" in table


def test_a_peer_whose_runs_spread_is_flagged_once():
    row = {"algorithm": "fastslam1", "particles": 100, "variant": "", "time_s": 0.05, "best_s": 0.05,
           "peer": "FasterSLAM", "peer_algorithm": "FastSLAM 1.0", "status": "ok",
           "peer_time_s": 0.04, "peer_best_s": 0.02, "ratio": 1.25}
    # Two lsoslam rows beside the same peer timing (as the equal-noise row is): one warning entry.
    table = peers.format_peers([row, dict(row, variant="noise sigma/sqrt3")])
    warning = [l for l in table.splitlines() if l.startswith("warning:")]
    assert len(warning) == 1 and warning[0].count("FasterSLAM N=100: 2.00x") == 1
    assert "warning:" not in peers.format_peers([dict(row, peer_time_s=0.025)])


def test_a_failing_peer_is_reported_not_timed(tmp_path):
    faster = next(p for p in peers.PEERS if p.name == "FasterSLAM")
    _fake_peer(tmp_path, faster, exit_code=3)
    timed = peers.time_peer(faster, 100, repeats=2, where=tmp_path)
    assert timed == {"status": "failed: exit 3", "times": []}


def test_bench_peers_prints_the_table_beside_lsoslams_rows(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("LSOSLAM_THIRDPARTY", os.fspath(tmp_path))
    args = ["bench", "--peers", "--particles", "10", "--algorithms", "fastslam1", "--threads", "1",
            "--repeats", "1", "--skip-extras", "--quiet", "--in-process"]
    assert cli.main(args) == 0
    out = capsys.readouterr().out
    assert "preset 'bailey', 2 loop(s)" in out and "17382" in out
    assert "FasterSLAM (FastSLAM 1.0)" in out and "peer not built" in out


def test_bench_peers_refuses_another_configuration(capsys):
    assert cli.main(["bench", "--peers", "--preset", "paper", "--skip-extras"]) == 2
    assert "--preset bailey" in capsys.readouterr().err
