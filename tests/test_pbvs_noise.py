"""The AKF's measurement covariance in the chapter-5 loop (pbvs_base.yaml), the plain SMC of
pbvs_case2.yaml over its whole 20 s (one variant of the four):

    robot --pose--> camera --> akf (S, adaptive Q) --pose, rate--> task SMC --> transformer

With the thesis' S (the AKF's default, 14-17 um on x, y, z; this camera model's static noise is
38, 161, 66 um) the adaptive Q (eq. 3.15) took the misassigned noise into its pose part and its
x-rate part collapsed (2.3e-6 at 10 s -> 2.5e-8 (m/s)^2 at 20 s, min/max 0.008 from 5 s on).
pbvs_base.yaml now takes S from static measurements of the camera (thesis 3.5, [99];
tests/test_drnn_parallel.py recomputes it): min/max 0.10-0.33 on the six rate entries.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.recording import read_csv
from cosim.run import run_plan
from cosim.scenario.apply import plan_scenario

SCENARIOS = Path(__file__).parent.parent / "scenarios"
RATIO_MIN = 0.05


@pytest.fixture(scope="module")
def smc_run(tmp_path_factory):
    plan = plan_scenario(SCENARIOS / "pbvs_case2.yaml", [SCENARIOS])
    result = run_plan(plan.variants["SMC"], tmp_path_factory.mktemp("case2_smc"), False)
    return read_csv(result.csv)


def test_adaptive_q_rate_part_does_not_collapse(smc_run):
    """From 5 s (the window of N samples is full) to the end, each rate entry of Q stays within
    above RATIO_MIN x its own maximum (0.008 on x with the thesis' S)."""
    late = smc_run.window(5.0)
    rate_q = late.signal("akf.q_diag")[:, 6:12]
    ratio = rate_q.min(axis=0) / rate_q.max(axis=0)
    assert np.all(ratio > RATIO_MIN), ratio
