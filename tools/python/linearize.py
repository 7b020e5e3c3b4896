"""Linearise ForestryChassis (Model Exchange) at its initial state and print its modes.

What: the state-space model x' = A·x + B·u, y = C·x + D·u of the chassis at its static
equilibrium (the state the FMU starts in: level ground, every tyre loaded, no vibration,
rolling at `drive.speed`; docs/chassis-model.md, "Initialization"), obtained through fmpy's
low-level API (FMU2Model): instantiate, setupExperiment, Initialization Mode, the event
iteration, Continuous-Time Mode, then one fmi2GetDirectionalDerivative per known (state or
input) with the value references <ModelStructure> declares (FMI 2.0 §2.1.9, §3.2.2: the
unknowns are the derivatives and outputs, the knowns the states and inputs). With
`--jacobian fd` the columns are instead central differences of fmi2GetDerivatives and of the
outputs, computed here in the script (never inside the FMU); `--check-fd` computes both and
reports their largest difference, a check of the FMU's exact derivatives from outside.

Why: a controller or observer designer needs A, B, C, D, and a vehicle engineer reads the
eigenvalues of A as the ride modes. The 49 states of the chassis are its full Model Exchange
state vector (docs/chassis-model.md, "Model Exchange"), so A also has eigenvalues that are no
vibration: positions nothing restores (distance, x, y, heading), the quaternion's norm, states
that a mode does not move (cylinder lengths of kinematic legs, wheel spins without the torque
drive, the force-driven legs' coordinates outside legs.mode = 5), and overdamped first-order
motions (the tyres' slip and cornering forces act as dampers on the longitudinal, lateral and
yaw motion, the steering joint's servo). The table separates them:

  vibration    complex pair: natural frequency f_n = |λ|/2π, damping ratio ζ = -Re λ/|λ|
  first order  real λ < 0: time constant -1/λ
  zero         |λ| below the zero threshold: rigid-body, integrator and constraint directions
  unstable     Re λ > 0 (none at the defaults)

Each mode is named after the largest of its physically scaled coordinates: translations in
metres; angles as the travel they give at the wheels (the vehicle's pitch and heading times
the distance from the barycentre to the front axle, joint pitch and the steering joint times
frontAxle.x, rolls times halfTrack). Bounce is the vertical motion of the vehicle's
barycentre (the frames' masses weighting frontFrame.z and rearFrame.z), pitch and roll are
the rear frame's, joint pitch and roll the front frame's relative to it; these come from the
rows of C, so a label is what the FMU's own outputs say the mode moves.

Usage:
    python tools/python/linearize.py                                # defaults, exact derivatives
    python tools/python/linearize.py --jacobian fd                  # central differences
    python tools/python/linearize.py --check-fd --json lin.json     # both, compared; all of it
    python tools/python/linearize.py --parameter drive.speed=0 --parameter legs.mode=0
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.linalg
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, fmi2Real

import fmu_callbacks
from closed_loop import fmu_dir

STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
JACOBIANS = ("dd", "fd")
CHASSIS = "ForestryChassis"  # the model whose outputs name the modes (coordinates)
# Central differences: step relative to max(1, |value|). The truncation error is h²·f'''/6 and
# the rounding error ε·|f|/h: 1e-6 balances both for the chassis' smooth contact forces and
# stays far inside every contact and stop (the equilibrium's tyre deflections are millimetres).
RELATIVE_STEP = 1e-6
# An eigenvalue below this (1/s) is a zero mode: the largest first-order rate is ~133 1/s and
# the central differences leave ~1e-7 1/s on a zero eigenvalue.
ZERO_THRESHOLD = 1e-5
# A real eigenvalue: |Im λ| below this fraction of |λ|.
REAL_FRACTION = 1e-9
# The largest |derivative| (but the steady motion's) that still counts as an equilibrium.
EQUILIBRIUM_RESIDUAL = 1e-6
# Participations at least this large (of the dominant one) are listed beside it.
LISTED_PARTICIPATION = 0.25


class LinearizeError(RuntimeError):
    """A condition the user has to act on (message printed, exit status 2)."""


def parse_assignment(text: str) -> tuple[str, str]:
    name, separator, value = text.partition("=")
    if not separator or not name:
        raise argparse.ArgumentTypeError(f"expected name=value, got {text!r}")
    return name.strip(), value.strip()


class ModelExchange:
    """One Model Exchange instance of an FMU, initialized and in Continuous-Time Mode, with
    array access to its states, derivatives, inputs and outputs. Messages of the FMU go to
    `messages`; warnings and errors are also printed to stderr."""

    def __init__(self, path: Path, parameters: dict | None = None, start_time: float = 0.0):
        self.path = Path(path)
        if not self.path.is_file():
            raise LinearizeError(f"{self.path} does not exist: build the FMUs first "
                                 "(cargo run --release -p tools -- build)")
        try:
            self.description = read_model_description(str(self.path))
        except (zipfile.BadZipFile, KeyError, OSError) as error:
            raise LinearizeError(f"{self.path} is not an FMU: {error}") from error
        if self.description.modelExchange is None:
            raise LinearizeError(f"{self.path.name} offers no Model Exchange interface")
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.messages: list[tuple[int, str]] = []
        self._callbacks = fmu_callbacks.Callbacks(self._log)  # kept alive with the instance
        self._unzipped = extract(str(self.path))
        self.fmu = FMU2Model(guid=self.description.guid, unzipDirectory=self._unzipped,
                             modelIdentifier=self.description.modelExchange.modelIdentifier,
                             instanceName="linearize")
        self._instantiated = False
        try:
            self.fmu.instantiate(callbacks=self._callbacks.functions)
        except Exception as error:  # fmpy raises a bare Exception when fmi2Instantiate fails
            shutil.rmtree(self._unzipped, ignore_errors=True)
            raise LinearizeError(f"{self.path.name}: {error}; {self.last_message()}") from error
        self._instantiated = True
        self._running = False  # initialized without error: fmi2Terminate is legal
        try:
            self.fmu.setupExperiment(startTime=start_time)
            for name, value in (parameters or {}).items():
                self._set_start(name, value)
            self.fmu.enterInitializationMode()
            self.fmu.exitInitializationMode()
            self._event_iteration()
            self.fmu.enterContinuousTimeMode()
            self.fmu.setTime(start_time)
            self._running = True
        except FMICallException as error:
            cause = self.last_message()
            self.close()
            raise LinearizeError(f"{self.path.name}: {error}; {cause}") from error
        except LinearizeError:
            self.close()
            raise
        self.time = start_time
        self.state_names = [d.variable.derivative.name for d in self.description.derivatives]
        self.derivative_names = [d.variable.name for d in self.description.derivatives]
        self.derivative_references = [d.variable.valueReference
                                      for d in self.description.derivatives]
        self.state_references = [self.variables[n].valueReference for n in self.state_names]
        self.input_names = [v.name for v in self.description.modelVariables
                            if v.causality == "input" and v.type == "Real"]
        self.input_references = [self.variables[n].valueReference for n in self.input_names]
        # The outputs that have partial derivatives: Real outputs that depend on something (the
        # comfort measures, a history of the run, and values fixed at initialization declare
        # no dependencies in <Outputs>).
        self.output_names = [o.variable.name for o in self.description.outputs
                             if o.variable.type == "Real" and o.dependencies]
        self.output_references = [self.variables[n].valueReference for n in self.output_names]
        self.count = len(self.state_names)

    def _log(self, status: int, text: str) -> None:
        self.messages.append((status, text))
        if status >= 1:
            print(f"[{STATUS_NAMES[min(status, 5)]}] {text}", file=sys.stderr)

    def last_message(self) -> str:
        return self.messages[-1][1] if self.messages else "the FMU logged no message"

    def _set_start(self, name: str, text: str) -> None:
        variable = self.variables.get(name)
        if variable is None:
            raise LinearizeError(f"{self.path.name} has no variable {name!r}")
        if variable.causality not in ("parameter", "input"):
            raise LinearizeError(f"{name} is a {variable.causality}, not a parameter or input")
        reference = [variable.valueReference]
        try:
            if variable.type == "Real":
                self.fmu.setReal(reference, [float(text)])
            elif variable.type in ("Integer", "Enumeration"):
                self.fmu.setInteger(reference, [int(text)])
            elif variable.type == "Boolean":
                self.fmu.setBoolean(reference, [text.lower() in ("1", "true", "yes")])
            else:
                self.fmu.setString(reference, [text])
        except ValueError as error:
            raise LinearizeError(f"{name}={text}: {error}") from error

    def _event_iteration(self) -> None:
        """FMI 2.0 §3.2.2: after Initialization Mode the FMU is in Event Mode; iterate
        fmi2NewDiscreteStates until no new discrete states are needed."""
        for _ in range(100):
            needed, terminate, *_ = self.fmu.newDiscreteStates()
            if terminate:
                raise LinearizeError(f"the FMU asked to terminate at initialization: "
                                     f"{self.last_message()}")
            if not needed:
                return
        raise LinearizeError("the event iteration at initialization did not end in 100 rounds")

    def real(self, name: str) -> float:
        return self.fmu.getReal([self.variables[name].valueReference])[0]

    def states(self) -> np.ndarray:
        buffer = (fmi2Real * self.count)()
        self.fmu.getContinuousStates(buffer, self.count)
        return np.array(buffer)

    def set_states(self, x: np.ndarray) -> None:
        self.fmu.setContinuousStates((fmi2Real * self.count)(*x), self.count)

    def derivatives(self) -> np.ndarray:
        buffer = (fmi2Real * self.count)()
        self.fmu.getDerivatives(buffer, self.count)
        return np.array(buffer)

    def inputs(self) -> np.ndarray:
        return np.array(self.fmu.getReal(self.input_references))

    def set_inputs(self, u: np.ndarray) -> None:
        self.fmu.setReal(self.input_references, [float(v) for v in u])

    def outputs(self) -> np.ndarray:
        return np.array(self.fmu.getReal(self.output_references)) if self.output_names \
            else np.zeros(0)

    def provides_directional_derivative(self) -> bool:
        return bool(self.description.modelExchange.providesDirectionalDerivative)

    def failed(self) -> None:
        """After an fmi2Error the instance is in the Error state: only fmi2FreeInstance is
        allowed (FMI 2.0 §3.2.3), so close() skips fmi2Terminate."""
        self._running = False

    def close(self) -> None:
        if self._instantiated:
            self._instantiated = False
            if self._running:
                try:
                    self.fmu.terminate()
                except FMICallException:
                    pass  # an instance in an error state cannot terminate; it is freed anyway
            self.fmu.freeInstance()
        shutil.rmtree(self._unzipped, ignore_errors=True)

    def __enter__(self) -> "ModelExchange":
        return self

    def __exit__(self, *_) -> None:
        self.close()


@dataclass
class Linearization:
    """x' = A·x + B·u, y = C·x + D·u about (x0, u0) at `time`; rows and columns named."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    x0: np.ndarray
    u0: np.ndarray
    y0: np.ndarray
    time: float
    states: list
    inputs: list
    outputs: list
    jacobian: str
    parameters: dict = field(default_factory=dict)
    # Masses and lever arms of the named coordinates (physical_scales).
    scales: dict = field(default_factory=dict)
    # The largest |derivative| but the steady motion's (steady_residual): (state, value).
    residual: tuple = ("", 0.0)
    # Whether the force-driven legs' holding forces were applied (hold_force_driven_legs).
    held_legs: bool = False

    def output_row(self, name: str) -> np.ndarray:
        return self.C[self.outputs.index(name)]


def exact_jacobian(model: ModelExchange) -> tuple[np.ndarray, ...]:
    """A, B, C, D by fmi2GetDirectionalDerivative, one call per known (its unit seed)."""
    if not model.provides_directional_derivative():
        raise LinearizeError(
            f"{model.path.name} does not provide directional derivatives "
            "(providesDirectionalDerivative is not true in its <ModelExchange> element): "
            "pass --jacobian fd for central differences computed in this script")
    unknowns = model.derivative_references + model.output_references
    knowns = model.state_references + model.input_references
    columns = []
    try:
        for reference in knowns:
            columns.append(model.fmu.getDirectionalDerivative(unknowns, [reference], [1.0]))
    except FMICallException as error:
        model.failed()
        raise LinearizeError(f"{model.last_message()} (--jacobian fd computes central "
                             "differences instead)") from error
    return split(model, np.array(columns).T)


def difference_jacobian(model: ModelExchange) -> tuple[np.ndarray, ...]:
    """A, B, C, D by central differences of fmi2GetDerivatives and of the outputs (fmi2GetReal
    after fmi2SetContinuousStates / fmi2SetReal of the inputs), step RELATIVE_STEP·max(1, |v|);
    the states and inputs are put back afterwards."""
    x0, u0 = model.states(), model.inputs()

    def unknowns() -> np.ndarray:
        return np.concatenate([model.derivatives(), model.outputs()])

    def central(point: np.ndarray, index: int, put) -> np.ndarray:
        step = RELATIVE_STEP * max(1.0, abs(point[index]))
        shifted = []
        for sign in (1.0, -1.0):
            moved = point.copy()
            moved[index] += sign * step
            put(moved)
            shifted.append(unknowns())
        put(point)
        return (shifted[0] - shifted[1]) / (2.0 * step)

    columns = [central(x0, index, model.set_states) for index in range(model.count)]
    columns += [central(u0, index, model.set_inputs) for index in range(len(u0))]
    return split(model, np.array(columns).T)


def split(model: ModelExchange, jacobian: np.ndarray) -> tuple[np.ndarray, ...]:
    """The full Jacobian (derivatives + outputs) × (states + inputs) as A, B, C, D."""
    n = model.count
    return jacobian[:n, :n], jacobian[:n, n:], jacobian[n:, :n], jacobian[n:, n:]


def linearize(path: Path, parameters: dict | None = None, jacobian: str = "dd",
              check_fd: bool = False) -> tuple[Linearization, dict | None]:
    """The linearisation by `jacobian` ("dd" or "fd") and, with `check_fd`, the comparison of
    the exact Jacobian with central differences (`compare`)."""
    if jacobian not in JACOBIANS:
        raise LinearizeError(f"--jacobian must be one of {JACOBIANS}, not {jacobian!r}")
    with ModelExchange(path, parameters) as model:
        if model.description.modelName != CHASSIS:
            raise LinearizeError(f"the modes are named in {CHASSIS}'s coordinates; "
                                 f"{model.path.name} is {model.description.modelName}")
        held = hold_force_driven_legs(model, parameters or {})
        x0, u0, y0 = model.states(), model.inputs(), model.outputs()
        matrices = exact_jacobian(model) if jacobian == "dd" else difference_jacobian(model)
        check = compare(matrices, difference_jacobian(model)) if check_fd else None
        result = Linearization(*matrices, x0=x0, u0=u0, y0=y0, time=model.time,
                               states=model.state_names, inputs=model.input_names,
                               outputs=model.output_names, jacobian=jacobian,
                               parameters=dict(parameters or {}),
                               scales=physical_scales(model),
                               residual=steady_residual(model.state_names, model.derivatives()),
                               held_legs=held)
    return result, check


# The states that change along the steady motion: the chassis rolls at drive.speed.
MOVING = ("state.joint.x", "state.joint.y", "state.distance")


def steady_residual(names: list, derivatives: np.ndarray) -> tuple[str, float]:
    """The largest |derivative| apart from the positions the steady motion advances: zero (to
    rounding) at an equilibrium, where a linearisation describes small motions about a rest."""
    rest = [(name, float(abs(value))) for name, value in zip(names, derivatives)
            if name not in MOVING]
    return max(rest, key=lambda item: item[1])


def hold_force_driven_legs(model: ModelExchange, parameters: dict) -> bool:
    """With legs.mode = 5 the cylinder forces are inputs, 0 unless set, and the legs fall: the
    initial state is an equilibrium only under the holding forces the FMU reports at t0
    (leg[i].*Cylinder.force). Apply them, unless the user set the applied forces."""
    if "legs.mode" not in model.variables:
        return False
    if model.fmu.getInteger([model.variables["legs.mode"].valueReference])[0] != 5:
        return False
    applied = [name for name in model.input_names if name.endswith("Cylinder.appliedForce")]
    if any(name in parameters for name in applied):
        return False
    forces = [model.real(name.replace(".appliedForce", ".force")) for name in applied]
    model.fmu.setReal([model.variables[name].valueReference for name in applied], forces)
    return True


def compare(exact: tuple, differences: tuple) -> dict:
    """The issue's measure per matrix: the largest |exact − FD| / max(1, ‖FD column‖∞)."""
    report = {}
    for name, e, d in zip("ABCD", exact, differences):
        if e.size == 0:
            report[name] = 0.0
            continue
        column_norm = np.maximum(1.0, np.max(np.abs(d), axis=0))
        report[name] = float(np.max(np.abs(e - d) / column_norm))
    report["max"] = max(report.values())
    return report


def physical_scales(model: ModelExchange) -> dict:
    """Masses and lever arms of the named coordinates (module docstring), read from the FMU."""
    front, rear = model.real("frontFrame.mass"), model.real("rearFrame.mass")
    barycentre_x = (front * model.real("frontFrame.cg.x") + rear * model.real("rearFrame.cg.x")) \
        / (front + rear)
    front_axle = model.real("frontAxle.x")
    return {"frontMass": front, "rearMass": rear, "halfTrack": model.real("halfTrack"),
            "frontAxle": front_axle, "pitchLever": front_axle - barycentre_x,
            "tyreRadius": model.real("tyre.radius")}


def coordinates(lin: Linearization) -> tuple[dict, set]:
    """Named physical coordinates as row vectors over the states (metres per unit state), and
    the names of those that are rates (m/s per unit state: a mode's displacement is the rate's
    amplitude over |λ|)."""
    s = lin.scales
    mass = s["frontMass"] + s["rearMass"]
    rows = {
        "bounce": (s["frontMass"] * lin.output_row("frontFrame.z")
                   + s["rearMass"] * lin.output_row("rearFrame.z")) / mass,
        "pitch": s["pitchLever"] * lin.output_row("rearFrame.pitch"),
        "roll": s["halfTrack"] * lin.output_row("rearFrame.roll"),
        "joint pitch": s["frontAxle"] * lin.output_row("joint.pitch"),
        "joint roll": s["halfTrack"] * lin.output_row("joint.roll"),
        "longitudinal": lin.output_row("rearFrame.x"),
        "lateral": lin.output_row("rearFrame.y"),
        "heading": s["pitchLever"] * lin.output_row("rearFrame.yaw"),
        "steering joint": s["frontAxle"] * lin.output_row("joint.yaw"),
    }
    for name in lin.outputs:
        if name.endswith("Cylinder.length"):
            rows[name.replace(".length", "")] = lin.output_row(name)
    n = len(lin.states)
    quaternion = [lin.states.index(f"state.rearFrame.orientation.{c}") for c in "wxyz"]
    norm = np.zeros(n)
    norm[quaternion] = lin.x0[quaternion] / np.linalg.norm(lin.x0[quaternion])
    rows["quaternion norm"] = s["pitchLever"] * norm
    # States no output reads: the wheel spins (rad/s, as the rim speed) and the force-driven
    # legs' coordinates (rad and rad/s at a unit lever; outside legs.mode = 5 nothing moves them).
    rates = set()
    for index, name in enumerate(lin.states):
        rate = ".spin" in name or name.endswith(("theta1Rate", "phiRate"))
        if rate or name.endswith((".theta1", ".phi")):
            row = np.zeros(n)
            row[index] = s["tyreRadius"] if ".spin" in name else 1.0
            rows[name.removeprefix("state.")] = row
            if rate:
                rates.add(name.removeprefix("state."))
    return rows, rates


def modes(lin: Linearization) -> list[dict]:
    """The eigenvalues of A, one entry per real eigenvalue or complex pair, classified and named
    (module docstring), sorted: vibration by frequency, first order by rate, then zero."""
    eigenvalues, vectors = np.linalg.eig(lin.A)
    rows, rates = coordinates(lin)
    names = list(rows)
    transform = np.array([rows[name] for name in names])
    is_rate = np.array([name in rates for name in names])
    result = []
    for value, vector in zip(eigenvalues, vectors.T):
        size = abs(value)
        real = abs(value.imag) <= REAL_FRACTION * max(size, 1.0)
        if size <= ZERO_THRESHOLD:
            continue  # named below, from the whole generalized eigenspace
        if not real and value.imag < 0:
            continue  # the conjugate of a pair listed once
        amplitudes = np.abs(transform @ vector)
        amplitudes[is_rate] /= size  # a rate's displacement amplitude: |rate| / |λ|
        dominant, participation = name_mode(amplitudes, names)
        entry = {"eigenvalue": [float(value.real), float(value.imag)],
                 "dominant": dominant, "participation": participation}
        if value.real > 0.0:
            entry["kind"] = "unstable"
        elif real:
            entry["kind"] = "first order"
            entry["time_constant_s"] = float(-1.0 / value.real)
        else:
            entry["kind"] = "vibration"
            entry["frequency_hz"] = float(size / (2.0 * np.pi))
            entry["damped_frequency_hz"] = float(value.imag / (2.0 * np.pi))
            entry["damping_ratio"] = float(-value.real / size)
        result.append(entry)
    rank = {"unstable": 0, "vibration": 1, "first order": 2}
    result.sort(key=lambda m: (rank[m["kind"]], abs(complex(*m["eigenvalue"]))))
    for cause, name in name_null_space(lin):
        result.append({"kind": "zero", "cause": cause, "eigenvalue": [0.0, 0.0],
                       "dominant": name, "participation": {}})
    return result


def name_mode(amplitudes: np.ndarray, names: list) -> tuple[str, dict]:
    """The dominant coordinate of a mode shape and the shares (of the dominant) at least
    LISTED_PARTICIPATION; ties (equal to 0.1 %) go to the coordinate listed first in
    `coordinates` (the distance clock is none: it integrates the forward speed, as the position
    does; the zero modes name it)."""
    size = amplitudes
    if size.max() == 0.0:
        return "(no named coordinate)", {}
    size = size / size.max()
    order = np.argsort(-np.round(size, 3), kind="stable")
    return names[order[0]], {names[i]: round(float(size[i]), 3) for i in order
                             if size[i] >= LISTED_PARTICIPATION}


def name_null_space(lin: Linearization) -> list:
    """Names of the zero eigenvalues of A: (kind, name) pairs, one per eigenvalue. A zero
    eigenvalue here has one of two causes, and each names itself without an eigenvector (the
    eigenvalue is repeated and defective: a force-driven leg's angle integrates its rate, and
    outside legs.mode = 5 nothing moves either, a Jordan chain; numpy's eigenvectors of it are
    an arbitrary, incomplete basis):
      ignorable   a direction d of the state with A·d = 0, or A·d within the span of such
                  directions: nothing but them depends on it (the position x, y, the heading
                  on level ground, the distance clock, the quaternion's norm, which the
                  derivative reads as a direction only);
      prescribed  a state e with eᵀ·A = 0: its rate is an input or zero, whatever the state
                  (a kinematic leg's cylinder lengths, the wheel spins under ideal speed
                  control, the force-driven legs' coordinates in the other leg modes).
    The count is that of the eigenvalues below ZERO_THRESHOLD (the Schur form sorted by |λ|);
    directions of neither kind (none at the defaults) are reported as a remainder."""
    _, _, dimension = scipy.linalg.schur(
        lin.A, output="real", sort=lambda re, im: np.hypot(re, im) <= ZERO_THRESHOLD)
    n = len(lin.states)
    tolerance = 1e-7 * max(1.0, float(np.max(np.abs(lin.A))))
    quaternion = [lin.states.index(f"state.rearFrame.orientation.{c}") for c in "wxyz"]
    w, x, y, z = lin.x0[quaternion]
    directions = {}
    readable = {"state.joint.x": "position x", "state.joint.y": "position y"}
    for index, name in enumerate(lin.states):
        if index not in quaternion:
            directions[readable.get(name, name.removeprefix("state."))] = np.eye(n)[index]
    # The quaternion's own directions: its norm (q itself) and a turn about the world vertical
    # (δq = ½·(0, 0, 0, 1) ⊗ q, FMI state order w, x, y, z).
    for name, components in (("quaternion norm", (w, x, y, z)), ("heading", (-z, -y, x, w))):
        vector = np.zeros(n)
        vector[quaternion] = components
        directions[name] = vector / np.linalg.norm(vector)
    # Ignorable up to the others: A·d within the span of directions already ignorable (the
    # heading of a moving vehicle feeds the lateral position, which nothing depends on).
    ignorable: dict[str, np.ndarray] = {}
    grown = True
    while grown:
        grown = False
        span = np.array(list(ignorable.values())).T if ignorable else np.zeros((n, 0))
        for name, d in directions.items():
            if name in ignorable:
                continue
            image = lin.A @ d
            if span.shape[1]:
                image = image - span @ np.linalg.lstsq(span, image, rcond=None)[0]
            if np.max(np.abs(image)) <= tolerance:
                ignorable[name] = d
                grown = True
    names = [("ignorable", name) for name in ignorable]
    names += [("prescribed", name) for name, d in directions.items()
              if name not in ignorable and np.max(np.abs(d @ lin.A)) <= tolerance]
    if len(names) < dimension:
        names += [("other", "(not named)")] * (dimension - len(names))
    return names[:dimension] if len(names) > dimension else names


def vibration_mode(mode_list: list, coordinate: str) -> dict:
    """The vibration mode named after `coordinate` with the largest share of it (bounce, pitch,
    ...); LinearizeError if no vibration mode is dominated by it."""
    candidates = [m for m in mode_list if m["kind"] == "vibration" and m["dominant"] == coordinate]
    if not candidates:
        raise LinearizeError(f"no vibration mode is dominated by {coordinate}")
    return candidates[0]


def table(mode_list: list) -> str:
    """The printed mode table (Markdown, as in docs/linearization.md)."""
    lines = ["| mode | λ (1/s) | f_n (Hz) | ζ | dominant | also (share of the dominant) |",
             "|---|---|---|---|---|---|"]
    for m in mode_list:
        real_part, imaginary_part = m["eigenvalue"]
        value = (f"{real_part:.3f} ± {imaginary_part:.3f}i" if m["kind"] == "vibration"
                 else f"{real_part:.4g}")
        also = ", ".join(f"{k} {v:.2f}" for k, v in list(m["participation"].items())[1:4])
        if m["kind"] == "vibration":
            lines.append(f"| vibration | {value} | {m['frequency_hz']:.3f} | "
                         f"{m['damping_ratio']:.3f} | {m['dominant']} | {also} |")
        elif m["kind"] == "first order":
            lines.append(f"| first order, τ = {m['time_constant_s'] * 1e3:.1f} ms | {value} | "
                         f"| | {m['dominant']} | {also} |")
        elif m["kind"] == "unstable":
            lines.append(f"| UNSTABLE | {value} | | | {m['dominant']} | {also} |")
    zero = [m for m in mode_list if m["kind"] == "zero"]
    for cause in ("ignorable", "prescribed", "other"):
        counts: dict[str, int] = {}
        for m in zero:  # leg[1].phi, leg[2].phi, ... as leg[i].phi ×4
            if m["cause"] == cause:
                group = re.sub(r"\[\d+\]", "[i]", m["dominant"])
                counts[group] = counts.get(group, 0) + 1
        if counts:
            listed = ", ".join(f"{k} ×{v}" if v > 1 else k for k, v in counts.items())
            lines.append(f"| zero, {cause} ×{sum(counts.values())} | \\|λ\\| ≤ "
                         f"{ZERO_THRESHOLD:g} | | | {listed} | |")
    return "\n".join(lines)


def to_json(lin: Linearization, mode_list: list, check: dict | None) -> dict:
    return {"fmu": "ForestryChassis", "jacobian": lin.jacobian, "parameters": lin.parameters,
            "time": lin.time, "states": lin.states, "inputs": lin.inputs,
            "outputs": lin.outputs, "x0": lin.x0.tolist(), "u0": lin.u0.tolist(),
            "y0": lin.y0.tolist(), "A": lin.A.tolist(), "B": lin.B.tolist(),
            "C": lin.C.tolist(), "D": lin.D.tolist(), "modes": mode_list,
            "residual": {"state": lin.residual[0], "derivative": lin.residual[1]},
            "held_legs": lin.held_legs, "check_fd": check}


def main(argv: list | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fmu", type=Path, default=fmu_dir() / "ForestryChassis.fmu",
                        help="the FMU (default: target/fmu/ForestryChassis.fmu)")
    parser.add_argument("--parameter", type=parse_assignment, action="append", default=[],
                        metavar="NAME=VALUE", help="start value of a parameter or input "
                        "(repeatable), set before initialization")
    parser.add_argument("--jacobian", choices=JACOBIANS, default="dd",
                        help="dd: fmi2GetDirectionalDerivative (default); fd: central "
                        "differences of fmi2GetDerivatives in this script")
    parser.add_argument("--check-fd", action="store_true",
                        help="also compute central differences and report the largest "
                        "relative difference to the exact Jacobian")
    parser.add_argument("--json", type=Path, help="write A, B, C, D, names and modes here")
    args = parser.parse_args(argv)
    if args.check_fd and args.jacobian == "fd":
        parser.error("--check-fd compares the exact Jacobian with differences: use it with "
                     "--jacobian dd")
    try:
        lin, check = linearize(args.fmu, dict(args.parameter), args.jacobian, args.check_fd)
        mode_list = modes(lin)
    except LinearizeError as error:
        print(f"linearize.py: {error}", file=sys.stderr)
        return 2
    print(f"ForestryChassis linearised at t = {lin.time:g} s ({len(lin.states)} states, "
          f"{len(lin.inputs)} inputs, {len(lin.outputs)} outputs; Jacobian: "
          f"{'fmi2GetDirectionalDerivative' if lin.jacobian == 'dd' else 'central differences'})")
    if lin.held_legs:
        print("legs.mode = 5: the holding forces leg[i].*Cylinder.force at t0 applied as "
              "leg[i].*Cylinder.appliedForce")
    name, value = lin.residual
    if value > EQUILIBRIUM_RESIDUAL:
        print(f"linearize.py: not an equilibrium: |der({name})| = {value:.3g}; the modes "
              "describe motions about a state that is itself moving", file=sys.stderr)
    print(table(mode_list))
    if check is not None:
        print("exact vs central differences, max |dd - fd| / max(1, |fd column|): "
              + ", ".join(f"{k} {v:.2e}" for k, v in check.items()))
    if args.json:
        try:
            args.json.write_text(json.dumps(to_json(lin, mode_list, check), indent=1))
        except OSError as error:
            print(f"linearize.py: cannot write {args.json}: {error}", file=sys.stderr)
            return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
