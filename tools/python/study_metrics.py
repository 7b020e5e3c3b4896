"""The metrics of one run of a design study (tools/python/study.py), from its trajectory.

One definition, used by both paths: the study's workers (study_worker.py, a tight loop over the
FMU's C API) and the single-run path (`study.single_run`, fmpy's `simulate_fmu` or the closed-loop
master of closed_loop.py). Both hand `compute` the same thing, a `Trajectory`: the chassis outputs
a metric needs, at every communication point t_k = k·h (t_0 = 0, after initialization), so a
row of a study equals the single run bit for bit (tests/python/test_study.py).

Definitions (MODEL.md §0 and §11, as `tools reproduce` reports them, tools/src/metrics.rs):

* `joint.peakPitch` (deg): max_k |ψ(t_k) − ψ(0)|, ψ = −joint.pitch (the paper's Fig. 7 angle);
  closed_loop.peak_joint_pitch, the issue-7 goal's number.
* `rearFrame.peakPitch`, `rearFrame.peakRoll` (deg): max_k |θ(t_k) − θ(0)| of the rear frame's
  pitch and roll: its excursion from the attitude it started in (the controller levels it there).
* `wheels.offTime` (s): summed over the six wheels, the time without ground contact, counted per
  communication interval [t_k−1, t_k] whose end has `wheel[j].normalForce` = 0 (the FMU's
  `wheel[j].contact` is `normalForce > 0`, a Boolean; the Real keeps to one fmi2GetReal per step).
* `crossed` (bool): the rear axle (2.90 m behind the front axle at t = 0, MODEL.md A6) has left
  the obstacle's far foot plus the wheel's first-contact offset by the end of the run (the
  geometric rule of tools/src/metrics.rs).
* `stability.maxLateralLoadTransfer` (1): max_k |stability.lateralLoadTransfer|, and
  `comfort.seat.awz`, `comfort.seat.av` (m/s²): the ISO 2631-1 overall values at the end of the
  run. These read outputs of the terrain work (issue 13); a chassis FMU without them reports the
  metric as absent (`absent_metrics`), never a made-up number.

`wall_time` (s) is measured by the runner, not computed here: it is the one column that differs
between two runs of the same inputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

import closed_loop

WHEELS = range(1, 7)
# Axle of the rear pair behind the front axle at t = 0 (MODEL.md A6; tools/src/metrics.rs).
REAR_AXLE_BEHIND = 2.90


@dataclass
class Trajectory:
    """Chassis outputs at the communication points (`values[name]`, numpy arrays) and the chassis'
    parameter values of the run (`parameters[name]`: its start values over the FMU's defaults)."""

    values: dict
    parameters: dict

    def __getitem__(self, name: str) -> np.ndarray:
        return self.values[name]


def _peak_excursion_deg(series: np.ndarray) -> float:
    return float(np.degrees(np.max(np.abs(series - series[0]))))


def _peak_joint_pitch(run: Trajectory) -> float:
    return closed_loop.peak_joint_pitch(run.values)


def _wheel_off_time(run: Trajectory) -> float:
    time = run["time"]
    interval = np.diff(time)
    total = 0.0
    for wheel in WHEELS:
        off = run[f"wheel[{wheel}].normalForce"][1:] <= 0.0
        total += float(np.sum(interval[off]))
    return total


def obstacle_far_contact(parameters: dict) -> float:
    """World x at which a wheel centre leaves the obstacle: its far foot plus the horizontal
    distance between wheel centre and foot at contact (tools/src/metrics.rs, ObstacleGeometry)."""
    start = parameters["obstacle.x"]
    height = parameters["obstacle.height"]
    top = parameters["obstacle.topLength"]
    radius = parameters["tyre.radius"]
    if int(parameters["obstacle.shape"]) == 1:  # box: vertical faces
        length = top
        offset = math.sqrt(radius * radius - (radius - min(height, radius)) ** 2)
    else:  # trapezoid
        angle = parameters["obstacle.rampAngle"]
        ramp = height / math.tan(angle) if angle > 0.0 else 0.0
        length = 2.0 * ramp + top
        offset = radius * (1.0 - math.cos(angle)) / math.sin(angle)
    return start + length + offset


def _crossed(run: Trajectory) -> bool:
    return bool(run["distance"][-1] - REAR_AXLE_BEHIND >= obstacle_far_contact(run.parameters))


def _peak_abs(name: str) -> Callable[[Trajectory], float]:
    return lambda run: float(np.max(np.abs(run[name])))


def _final(name: str) -> Callable[[Trajectory], float]:
    return lambda run: float(run[name][-1])


@dataclass(frozen=True)
class Metric:
    name: str
    unit: str
    kind: str  # "real" or "bool"
    outputs: tuple  # chassis outputs it reads
    compute: Callable[[Trajectory], object]
    description: str


METRICS = {m.name: m for m in (
    Metric("joint.peakPitch", "deg", "real", ("joint.pitch",), _peak_joint_pitch,
           "peak |ψ − ψ(0)| of the articulation pitch"),
    Metric("rearFrame.peakPitch", "deg", "real", ("rearFrame.pitch",),
           lambda run: _peak_excursion_deg(run["rearFrame.pitch"]),
           "peak rear-frame pitch excursion"),
    Metric("rearFrame.peakRoll", "deg", "real", ("rearFrame.roll",),
           lambda run: _peak_excursion_deg(run["rearFrame.roll"]),
           "peak rear-frame roll excursion"),
    Metric("wheels.offTime", "s", "real", tuple(f"wheel[{j}].normalForce" for j in WHEELS),
           _wheel_off_time, "time without ground contact, summed over the six wheels"),
    Metric("crossed", "", "bool", ("distance",), _crossed,
           "the rear axle has left the obstacle by the end"),
    Metric("stability.maxLateralLoadTransfer", "1", "real", ("stability.lateralLoadTransfer",),
           _peak_abs("stability.lateralLoadTransfer"), "max |lateral load transfer| (issue 13)"),
    Metric("comfort.seat.awz", "m/s2", "real", ("comfort.seat.awz",), _final("comfort.seat.awz"),
           "ISO 2631-1 overall Wk-weighted r.m.s. vertical seat acceleration (issue 13)"),
    Metric("comfort.seat.av", "m/s2", "real", ("comfort.seat.av",), _final("comfort.seat.av"),
           "ISO 2631-1 vector sum of the seat's weighted accelerations (issue 13)"),
)}
DEFAULT_METRICS = ["joint.peakPitch", "rearFrame.peakPitch", "rearFrame.peakRoll",
                   "wheels.offTime", "crossed"]
# Parameters the metrics read (crossed): taken from the run's start values or the FMU's defaults.
GEOMETRY_PARAMETERS = ("obstacle.x", "obstacle.height", "obstacle.topLength",
                       "obstacle.rampAngle", "obstacle.shape", "tyre.radius")


def available(names: list, chassis_outputs: set) -> tuple[list, dict]:
    """(the metrics of `names` whose outputs the chassis has, {absent metric: reason})."""
    present, absent = [], {}
    for name in names:
        if name not in METRICS:
            raise ValueError(f"unknown metric {name!r}; known: {', '.join(METRICS)}")
        missing = [o for o in METRICS[name].outputs if o not in chassis_outputs]
        if missing:
            absent[name] = f"the chassis FMU has no output {', '.join(missing)}"
        else:
            present.append(name)
    return present, absent


def outputs_for(names: list) -> list:
    """The chassis outputs the metrics `names` read, each once, in a fixed order."""
    seen = []
    for name in names:
        for output in METRICS[name].outputs:
            if output not in seen:
                seen.append(output)
    return seen


def compute(names: list, run: Trajectory) -> dict:
    return {name: METRICS[name].compute(run) for name in names}
