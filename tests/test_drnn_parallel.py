"""The chapter-6 comparison on the parallel robot (drnn_parallel.yaml), the whole 30 s run:

    robot --pose--> camera --> akf --> ctrl (DRNN | RNN | RBF-ASMC | SMC) --force-->
      ^                                                                      |
      +----------- theta_d ------------ transformer <------- theta ---------+

With the thesis' measurement covariance S (14-17 um on x, y, z, 3-12 x too small in std for
this camera model) the adaptive Q's z-rate part collapsed late in the run and the DRNN-ASMC's
z error grew from 0.21 to 2.13 mm (max per 5 s window); the scenario now uses S from static
measurements of the camera (thesis 3.5, [99]). The order of the controllers is not asserted
(a result to report, not a requirement).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from camera_noise import static_variance

from cosim.compare import run_comparison
from cosim.recording import read_csv
from cosim.scenario.apply import plan_scenario

SCENARIOS = Path(__file__).parent.parent / "scenarios"
VARIANTS = ["DRNN-ASMC", "RNN-ASMC", "RBF-ASMC", "SMC"]
WINDOWS = [(10.0, 15.0), (15.0, 20.0), (20.0, 25.0), (25.0, 30.0)]


@pytest.fixture(scope="module")
def comparison(tmp_path_factory):
    folder = tmp_path_factory.mktemp("drnn_parallel")
    plan = plan_scenario(SCENARIOS / "drnn_parallel.yaml", [SCENARIOS])
    return plan, run_comparison(plan, folder, progress=False)


def test_no_variant_error_grows_over_the_run(comparison):
    """Max |pose error| per 5 s window from 10 s on: no later window exceeds 1.25 x the first,
    on any axis, for any of the four controllers (the DRNN-ASMC's z had 10 x before)."""
    _, results = comparison
    assert list(results) == VARIANTS
    for name, result in results.items():
        rec = read_csv(result.csv)
        worst = []
        for a, b in WINDOWS:
            part = rec.window(a, b)
            worst.append(np.max(np.abs(part.signal("reference.y") - part.signal("robot.pose")), 0))
        worst_arr = np.array(worst)
        assert np.all(worst_arr[1:] <= 1.25 * worst_arr[0]), (name, worst_arr)
        assert np.all(worst_arr[0] < [1e-3] * 3 + [5e-3] * 3), (name, worst_arr[0])


def test_s_is_the_static_noise_of_the_camera(comparison):
    """S in the scenario is the per-axis variance of static measurements of the camera model
    (platform in the base target's frame, thesis 3.5), recomputed here with another seed at
    poses the run passes through."""
    plan, results = comparison
    system = plan.variants["DRNN-ASMC"].system
    s_diag = np.asarray(system.units["akf"].parameters["s_diag"], float)
    rec = read_csv(results["DRNN-ASMC"].csv)
    poses = rec.signal("reference.y")[np.linspace(0, len(rec) - 1, 5).astype(int)]
    scenes = [{"platform_true": pose, "base_true": np.zeros(6)} for pose in poses]
    static = static_variance(system.units["camera"].unit, scenes, "platform_rel", frames=150)
    np.testing.assert_allclose(s_diag, static, rtol=0.2)
    moving = rec.signal("camera.platform_rel") - rec.signal("robot.pose")
    np.testing.assert_allclose(np.std(moving[30:], axis=0), np.sqrt(s_diag), rtol=0.15)
