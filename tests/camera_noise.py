"""The measurement covariance S of an AKF from static measurements of the camera model (thesis
3.5, [99]): the per-axis variance of frames of a resting scene, averaged over poses. One
definition for every scenario that takes S from its camera (pbvs_base.yaml, the cooperative
layup's two filters); the tests recompute it and compare with the scenario's numbers."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from afp_cell.poses import wrap_angle
from cosim.unit import Unit


def static_variance(
    camera: Unit,
    scenes: Sequence[Mapping[str, np.ndarray]],
    port: str,
    frames: int = 150,
    seed: float = 11.0,
) -> np.ndarray:
    """Mean over `scenes` (the camera's true-pose inputs, each held still) of the per-axis
    variance of `frames` samples of the pose output `port` (angles as wrapped deviations from
    the first frame: a pose near +-pi does not jump by 2 pi)."""
    camera.setup({"seed": np.array([seed])}, 0)
    variances = []
    for scene in scenes:
        camera.set_inputs(scene)
        samples = []
        for _ in range(frames):
            camera.do_step(0, 0)
            samples.append(camera.get_outputs()[port])
        pose = np.array(samples)
        pose[:, 3:] = wrap_angle(pose[:, 3:] - pose[0, 3:])
        variances.append(np.var(pose, axis=0))
    return np.mean(variances, axis=0)
