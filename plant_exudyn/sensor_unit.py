"""PhotogrammetryUnit: the C-Track 780 as a co-simulation unit (true poses in, measured out).

It reads the true body poses as inputs, so it needs no plant model and may run on another
computer than the plants. The scenario sets its period (34.483 ms = 29 Hz); each do_step(t)
takes one frame from the inputs at t (feedthrough).

Ports, for every target T of `targets`:
    inputs   T_true[6]    true world pose [x, y, z, alpha, beta, gamma] (afp_cell/poses.py, eq. 3.3)
             T_hidden[n]  occlusion hook: reflector i is hidden when element i > 0.5
    outputs  T_pose[6]    measured pose in `report_frame` ('sensor' = F_s, or 'world')
             T_valid[1]   1 if this frame measured T, 0 if not (then T_pose holds the last
                          valid value, or zeros before the first one)
             T_used[1]    number of reflectors used
             T_truth[6]   the true pose in `report_frame`, noise-free and always valid: the
                          reference to compare T_pose (and filters of it) with, in one frame
             T_rel[6], T_rel_valid[1]   only when `base_target` is tracked and T is not it:
                          T's pose in the base target's frame, ^bT = (^sT_b)^-1 ^sT_T
    parameters seed[1] (of the numpy Generator), pixel_noise[1] (px, standard deviation)
A target in `mounts` takes its `T_true` in the frame of that mount, given as its world pose:
a robot whose plant reports poses in its own base frame, placed in the cell (the cooperative
layup puts the parallel robot's base at a pose in the serial robot's frame, the world).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from afp_cell.poses import pose_to_transform, transform_to_pose
from cosim.kind import UnitKind, UnitRequest, option
from cosim.unit import Port, Unit, UnitDescription
from plant_exudyn.ctrack import CTrackSensor, Frame, SensorPlacement, WorkingVolume
from plant_exudyn.photogrammetry import CameraConfig
from plant_exudyn.reflectors import ReflectorTarget, default_target

REPORT_FRAMES = ("sensor", "world")


def _tuples(value: Any) -> Any:
    """YAML lists -> tuples (frozen dataclasses hold tuples)."""
    if isinstance(value, list | tuple):
        return tuple(_tuples(v) for v in value)
    return value


def _config(cls: type, value: Any) -> Any:
    if value is None or isinstance(value, cls):
        return value
    return cls(**{k: _tuples(v) for k, v in dict(value).items()})


def _target(name: str, spec: Any) -> ReflectorTarget:
    if spec is None:
        return default_target(name)
    if isinstance(spec, ReflectorTarget):
        return spec
    if isinstance(spec, Mapping):
        return ReflectorTarget(name, **{k: _tuples(v) for k, v in spec.items()})
    return ReflectorTarget(name, _tuples(spec))


class PhotogrammetryUnit(Unit):
    """Measures the poses of named reflector targets at every step (see module docstring).

    Lifecycle as in cosim.unit; `start()` publishes the frame at the start time without
    advancing the noise stream, so do_step(t0) repeats it. State (save/restore) = generator
    state + held poses.
    """

    supports_state = True

    def __init__(
        self,
        name: str,
        targets: Sequence[str] = ("serial_ee",),
        reflectors: Mapping[str, Any] | None = None,
        camera: CameraConfig | Mapping[str, Any] | None = None,
        placement: SensorPlacement | Mapping[str, Any] | None = None,
        working_volume: WorkingVolume | Mapping[str, Any] | None = None,
        report_frame: str = "sensor",
        base_target: str | None = "base",
        seed: int = 0,
        mounts: Mapping[str, Sequence[float]] | None = None,
    ):
        super().__init__(name)
        if report_frame not in REPORT_FRAMES:
            raise ValueError(f"report_frame must be one of {REPORT_FRAMES}, got {report_frame!r}")
        reflectors = dict(reflectors or {})
        unknown = set(reflectors) - set(targets)
        if unknown:
            raise ValueError(f"reflectors given for untracked target(s) {sorted(unknown)}")
        self.sensor = CTrackSensor(
            [_target(t, reflectors.get(t)) for t in targets],
            _config(CameraConfig, camera),
            _config(SensorPlacement, placement),
            _config(WorkingVolume, working_volume),
        )
        self.target_names = list(targets)
        self.report_frame = report_frame
        self.base = base_target if base_target in self.target_names else None
        self.others = [t for t in self.target_names if t != self.base] if self.base else []
        self.default_seed = int(seed)
        unmounted = set(mounts or {}) - set(targets)
        if unmounted:
            raise ValueError(f"mounts given for untracked target(s) {sorted(unmounted)}")
        self.mounts = {t: _mount(t, p) for t, p in (mounts or {}).items()}
        self._inputs: dict[str, np.ndarray] = {}
        self._outputs: dict[str, np.ndarray] = {}

    def describe(self) -> UnitDescription:
        ins, outs = [], []
        for t in self.target_names:
            n = self.sensor.targets[t].size
            ins.append(Port(f"{t}_true", 6, "", f"true world pose of {t} (m, rad; Z-Y-X)"))
            ins.append(Port(f"{t}_hidden", n, "", f"1 = reflector of {t} hidden (occlusion)"))
            outs.append(Port(f"{t}_pose", 6, "", f"measured pose of {t} in F_{self.report_frame}"))
            outs.append(Port(f"{t}_valid", 1, "", f"1 if {t} was measured in this frame"))
            outs.append(Port(f"{t}_used", 1, "", f"reflectors of {t} used in this frame"))
            outs.append(Port(f"{t}_truth", 6, "", f"true pose of {t} in F_{self.report_frame}"))
        for t in self.others:
            outs.append(Port(f"{t}_rel", 6, "", f"measured pose of {t} in the {self.base} frame"))
            outs.append(Port(f"{t}_rel_valid", 1, "", f"1 if {t} and {self.base} were measured"))
        cfg = self.sensor.camera.config
        params = (
            Port("seed", 1, "", "seed of the pixel-noise generator", (float(self.default_seed),)),
            Port("pixel_noise", 1, "px", "pixel noise standard deviation", (cfg.pixel_noise,)),
        )
        info = {"coverage": self.sensor.coverage, "volume_m3": cfg.volume}
        return UnitDescription(tuple(ins), tuple(outs), params, True, "photogrammetry", info)

    def setup(self, parameters: Mapping[str, np.ndarray], start_ns: int) -> None:
        desc = self.describe()
        values = {p.name: p.start_value() for p in desc.parameters}
        for key, v in parameters.items():
            values[desc.parameter(key).name] = np.asarray(v, dtype=float).ravel()
        self.rng = np.random.default_rng(int(values["seed"][0]))
        self.pixel_noise = float(values["pixel_noise"][0])
        if self.pixel_noise < 0:
            raise ValueError(f"pixel_noise must be >= 0, got {self.pixel_noise}")
        self._inputs = {p.name: p.start_value() for p in desc.inputs}
        self._outputs = {p.name: p.start_value() for p in desc.outputs}

    def set_inputs(self, values: Mapping[str, np.ndarray]) -> None:
        for key, v in values.items():
            if key not in self._inputs:
                raise KeyError(f"{self.name}: no input {key!r}")
            self._inputs[key] = np.asarray(v, dtype=float).reshape(self._inputs[key].shape)

    def start(self) -> None:
        state = self.rng.bit_generator.state
        self._measure()
        self.rng.bit_generator.state = state

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        self._measure()

    def get_outputs(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self._outputs.items()}

    def save_state(self) -> Any:
        return (self.rng.bit_generator.state, self.get_outputs())

    def restore_state(self, state: Any) -> None:
        self.rng.bit_generator.state = state[0]
        self._outputs = {k: v.copy() for k, v in state[1].items()}

    def _measure(self) -> None:
        true = {t: self._inputs[f"{t}_true"] for t in self.target_names}
        for t, mount in self.mounts.items():
            true[t] = transform_to_pose(mount @ pose_to_transform(true[t]))
        hidden = {t: self._inputs[f"{t}_hidden"] for t in self.target_names}
        frames = self.sensor.measure(true, self.rng, self.pixel_noise, hidden)
        out = self._outputs
        for t, fr in frames.items():
            if fr.true_transform is not None:
                out[f"{t}_truth"] = self._report(fr.true_transform)
            out[f"{t}_valid"] = np.array([float(fr.valid)])
            out[f"{t}_used"] = np.array([float(fr.n_used)])
            if fr.valid and fr.transform is not None:
                out[f"{t}_pose"] = self._report(fr.transform)
        base = frames[self.base] if self.base is not None else None
        for t in self.others:
            ok = base is not None and frames[t].valid and base.valid
            out[f"{t}_rel_valid"] = np.array([float(ok)])
            if ok and base is not None:
                out[f"{t}_rel"] = _relative(base, frames[t])

    def _report(self, sensor_from_body: np.ndarray) -> np.ndarray:
        if self.report_frame == "world":
            return transform_to_pose(self.sensor.world_from_sensor @ sensor_from_body)
        return transform_to_pose(sensor_from_body)


def _mount(target: str, pose: Sequence[float]) -> np.ndarray:
    p = np.asarray(pose, float)
    if p.shape != (6,) or not np.all(np.isfinite(p)):
        raise ValueError(f"mounts.{target}: expected a pose of 6 finite numbers, got {list(pose)}")
    return pose_to_transform(p)


def _relative(base: Frame, body: Frame) -> np.ndarray:
    assert base.transform is not None and body.transform is not None
    return transform_to_pose(np.linalg.solve(base.transform, body.transform))


@dataclass(frozen=True)
class PhotogrammetryOptions:
    """Options of kind photogrammetry: what is tracked and how the sensor is set up."""

    targets: list[str] = option(
        factory=lambda: ["serial_ee"], doc="tracked reflector targets (serial_ee, platform, base)"
    )
    reflectors: dict[str, Any] | None = option(
        None, "target -> reflector points (or {points, normals}) replacing the default layout"
    )
    camera: CameraConfig | None = option(None, "dual-camera geometry and pixel noise")
    placement: SensorPlacement | None = option(None, "where the sensor stands, where it looks")
    working_volume: WorkingVolume | None = option(None, "world box the targets move in")
    report_frame: Literal["sensor", "world"] = option("sensor", "frame of the reported poses")
    base_target: str | None = option("base", "target the *_rel outputs are relative to")
    seed: int = option(0, "noise seed when no `seed` parameter is derived")
    mounts: dict[str, list[float]] | None = option(
        None, "target -> world pose of the frame its T_true input is given in (a placed base)"
    )


def _build_unit(req: UnitRequest) -> PhotogrammetryUnit:
    o = req.options
    return PhotogrammetryUnit(
        req.name,
        o.targets,
        o.reflectors,
        o.camera,
        o.placement,
        o.working_volume,
        o.report_frame,
        o.base_target,
        o.seed,
        o.mounts,
    )


KIND = UnitKind("C-Track 780 dual-camera photogrammetry sensor", PhotogrammetryOptions, _build_unit)
