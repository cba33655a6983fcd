"""`_core.pyi` matches the compiled module: mypy's stubtest compares every name, signature and
class of the stub with the built extension, so a binding change without its stub fails here."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import lsoslam


def test_core_stubs_match_the_built_module(tmp_path: Path) -> None:
    package = Path(lsoslam.__file__).parent
    env = {**os.environ, "PYTHONPATH": str(package.parent)}
    # Run from an empty folder, so neither a source tree nor a cache there takes part.
    out = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "lsoslam._core"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]
