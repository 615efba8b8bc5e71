"""Stand-in run functions with known answers, for checking the study pipeline itself.

They take the same ``(inputs, params)`` as :func:`cablerobot.study.runs.closed_loop` and are
named in a study file with ``[execution] run_function = "cablerobot.study.standins:NAME"``.
The tests run Sobol' designs of :func:`ishigami` through the same sampling, execution, storage
and analysis as the closed-loop studies and compare with the analytic indices.
"""

from __future__ import annotations

import math
import os
import time
from typing import Any, Mapping

from cablerobot.study.runs import RunOutput

__all__ = ["ishigami", "ISHIGAMI_INDICES", "sleepy_sum"]

_A, _B = 7.0, 0.1
_VARIANCE = _A**2 / 8 + _B * math.pi**4 / 5 + _B**2 * math.pi**8 / 18 + 0.5
_V1 = 0.5 * (1 + _B * math.pi**4 / 5) ** 2
_V2 = _A**2 / 8
_V13 = _B**2 * math.pi**8 * (1 / 18 - 1 / 50)

#: Analytic first-order and total Sobol' indices of the Ishigami function (a = 7, b = 0.1)
#: with x1, x2, x3 uniform on [-pi, pi]: {name: (S1, ST)}.
ISHIGAMI_INDICES = {
    "x1": (_V1 / _VARIANCE, (_V1 + _V13) / _VARIANCE),
    "x2": (_V2 / _VARIANCE, _V2 / _VARIANCE),
    "x3": (0.0, _V13 / _VARIANCE),
}


def ishigami(inputs: Mapping[str, Any], params: Mapping[str, float]) -> RunOutput:
    """``sin x1 + 7 sin^2 x2 + 0.1 x3^4 sin x1`` as metric ``y``."""
    x1, x2, x3 = params["x1"], params["x2"], params["x3"]
    y = math.sin(x1) + _A * math.sin(x2) ** 2 + _B * x3**4 * math.sin(x1)
    return RunOutput({"y": y, "feasible": 1.0 if y < 7.0 else 0.0})


def sleepy_sum(inputs: Mapping[str, Any], params: Mapping[str, float]) -> RunOutput:
    """Sleeps 0.1 s, returns ``y = sum(params)``; raises ValueError when ``x > 0.9`` (a run that
    fails, for the tests of failure records). With the environment variable
    ``CABLEROBOT_STUDY_TEST_LOG`` set, appends ``x`` to that file (the tests count executions)."""
    time.sleep(0.1)
    x = params.get("x", 0.0)
    log = os.environ.get("CABLEROBOT_STUDY_TEST_LOG")
    if log:  # the tests count the executions of each run
        with open(log, "a", encoding="utf-8") as out:
            out.write(f"{x!r}\n")
    if x > 0.9:
        raise ValueError(f"x = {x:.6f} is above 0.9 (a stand-in failure)")
    y = float(sum(params.values()))
    return RunOutput({"y": y, "feasible": 1.0 if y < 1.0 else 0.0})
