"""The numbers "LSO-FastSLAM" (Sensors 2022, 22(3), 1297) publishes, beside which
:mod:`lsoslam.studies.experiments` prints its own.

They are data, kept in ``paper_results.json`` in this package and read once at import:

* :data:`ALGORITHMS`: the algorithms the paper compares, canonical names, in its order;
* :data:`TABLE2`: N -> algorithm -> (mean localization error, landmark RMSE) (m);
* :data:`TABLE3`: algorithm -> (mean localization error (m), its variance (m^2)) at N = 100;
* :data:`TABLE4`: algorithm -> (RMSE x, RMSE y, landmark RMSE) (m) at N = 100;
* :data:`NEFF_N20`: algorithm -> mean effective sample size at N = 20.
"""

from __future__ import annotations

import json
from importlib import resources
from typing import Any

from .. import algorithms

__all__ = ["ALGORITHMS", "NEFF_N20", "SOURCE", "TABLE2", "TABLE3", "TABLE4", "load"]


def load() -> dict[str, Any]:
    """The paper's numbers as stored in ``paper_results.json``, keys checked against the
    algorithm registry (a renamed algorithm would otherwise silently lose its paper column)."""
    data = json.loads(resources.files(__package__).joinpath("paper_results.json").read_text(encoding="utf-8"))
    named = [*data["algorithms"], *(a for rows in data["table2"]["rows"].values() for a in rows),
             *data["table3"]["rows"], *data["table4"]["rows"], *data["neff_n20"]["rows"]]
    for name in named:
        if algorithms.resolve(name) != name:
            raise ValueError(f"paper_results.json: {name!r} is not a canonical algorithm name")
    return data


_DATA = load()
SOURCE: str = _DATA["source"]
ALGORITHMS: tuple[str, ...] = tuple(_DATA["algorithms"])
TABLE2: dict[int, dict[str, tuple[float, float]]] = {
    int(n): {a: tuple(v) for a, v in rows.items()} for n, rows in _DATA["table2"]["rows"].items()
}
TABLE3: dict[str, tuple[float, float]] = {a: tuple(v) for a, v in _DATA["table3"]["rows"].items()}
TABLE4: dict[str, tuple[float, float, float]] = {a: tuple(v) for a, v in _DATA["table4"]["rows"].items()}
NEFF_N20: dict[str, float] = dict(_DATA["neff_n20"]["rows"])
