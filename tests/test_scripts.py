"""The scripts the docs quote for their tables run and print the rows the docs show."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def test_floor_runs_prints_every_estimator_and_the_causal_floor():
    # The script imports lsoslam as the tests do (the installed package, or PYTHONPATH's).
    done = subprocess.run(
        [sys.executable, str(SCRIPTS / "floor_runs.py"), "--runs", "2", "--first-seed", "3", "--particles", "20",
         "--workers", "1"],
        capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, done.stderr
    out = done.stdout
    assert "seeds 3-4" in out.splitlines()[0]
    rows = {line.split("|")[1].strip(): line for line in out.splitlines() if line.startswith("| ") and "---" not in line}
    for name in ("batch smoother", "FastSLAM 2.0, N = 20", "GFA-FastSLAM 2.0, N = 20", "EKF-SLAM",
                 "PCRB expected error (causal floor)"):
        assert name in rows, out
    # The causal floor on the paper preset (one value for every seed) is the one the docs quote.
    floor = float(rows["PCRB expected error (causal floor)"].split("|")[2])
    assert 2.2 < floor < 2.45
