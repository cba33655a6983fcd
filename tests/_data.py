"""The shared data the tests read (``LSOSLAM_DATA``, by default ``../shared/data`` beside the
repository), and a decorator for tests that need a folder of it: they fail, naming the folder,
when it is absent, rather than skip (CI has the data; a missing copy is an error to see)."""

from __future__ import annotations

import functools
import os
from pathlib import Path

DATA = Path(os.environ.get("LSOSLAM_DATA", Path(__file__).resolve().parents[2] / "shared" / "data"))


def needs(folder: Path):
    """Run the test only after asserting that ``folder`` exists."""

    def decorate(test):
        @functools.wraps(test)
        def checked(*args, **kwargs):
            assert folder.is_dir(), f"shared data not found at {folder} (set LSOSLAM_DATA)"
            return test(*args, **kwargs)

        return checked

    return decorate
