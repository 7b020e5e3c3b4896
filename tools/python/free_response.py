"""The chassis' free vibration in Co-Simulation, fitted with damped sinusoids: an independent
check of the modes tools/python/linearize.py reads from the Jacobian.

Disturbance (a small drop): the FMU starts in its static equilibrium under its inputs' start
values (docs/chassis-model.md, "Initialization"), so a vertical load at the crane mount
(`crane.force.z` = -LOAD at t0, 18 % of the vehicle's weight) starts the chassis pressed down
and at rest; releasing the load at RELEASE lets it spring back from that pose with zero
velocity, which is a drop of about a millimetre onto tyres that stay in contact (the normal
forces stay above 1.2 kN). A roll moment (`crane.torque.x`) released the same way starts the
antisymmetric modes. The amplitudes stay small, so the response is that of the linearisation
about the unloaded pose, up to the second-order terms of the release's offset.

Fit: every mode k is a damped sinusoid exp(-σ_k·τ)·(a·cos ω_k·τ + b·sin ω_k·τ), with
τ = t - RELEASE, shared by all recorded channels (a global modal fit: one σ_k, ω_k for every
channel, each channel its own a, b and a constant for its new rest value), plus a decaying
exponential per first-order mode the release excites (Release.drifts). The frequencies and
decay rates are found by scipy.optimize.least_squares on the time samples (no FFT); the
amplitudes, linear in the model, are solved inside each residual (variable projection), and
each channel is scaled by its own r.m.s. so that metres and radians weigh alike. The fitted natural frequency is
√(σ² + ω²)/2π, the damping ratio σ/√(σ² + ω²), as the eigenvalue -σ ± iω of A.

Usage:  python tools/python/free_response.py [--fmu path] [--jacobian fd]
        (prints the linear against the fitted modes, the table of docs/linearization.md)
"""

from __future__ import annotations

import argparse
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.linalg
from fmpy.fmi1 import FMICallException
from scipy.optimize import least_squares

import closed_loop
import fmu_callbacks
import linearize

LOAD = 2000.0  # N, down at the crane mount (the rear frame's barycentre), released
ROLL_MOMENT = 1500.0  # N·m about the world x axis, released
RELEASE = 0.05  # s
WINDOW = 0.8  # s of free response fitted (the slowest mode decays by e^-7 in it)
STEP = 0.001  # s, communication step (≥ 18 samples per period of the fastest fitted mode)
TOLERANCE = 1e-9  # the chassis integrator's local tolerance (setupExperiment)

# Release scenarios: the input released, its value before, the channels recorded, and the
# linearisation's modes they excite (by their dominant coordinates' kind).
IN_PLANE_CHANNELS = ["frontFrame.z", "rearFrame.z", "rearFrame.pitch", "joint.pitch"]
ROLL_CHANNELS = ["frontFrame.roll", "rearFrame.roll", "joint.roll"]
IN_PLANE = {"bounce", "pitch", "joint pitch"}
ROLL = {"roll", "joint roll"}


@dataclass
class Release:
    input: str
    value: float
    channels: list
    # The linear modes the release excites: vibration modes named after `coordinates`, and
    # first-order modes named after `drifts` (the tyres' slip and cornering forces, which act
    # as dampers, turn part of the release into a decaying forward or sideways creep).
    coordinates: set
    drifts: set


SCENARIOS = {
    "in-plane": Release("crane.force.z", -LOAD, IN_PLANE_CHANNELS, IN_PLANE,
                        {"longitudinal"}),
    "roll": Release("crane.torque.x", ROLL_MOMENT, ROLL_CHANNELS, ROLL, {"lateral", "heading"}),
}


def free_response(path: Path, release: Release, parameters: dict | None = None,
                  stop: float = RELEASE + WINDOW) -> dict:
    """Co-Simulation of the release: `time` and every channel per communication point."""
    messages = []
    callbacks = fmu_callbacks.Callbacks(lambda status, text: messages.append((status, text)))
    chassis = closed_loop.Slave(path, "free_response", callbacks=callbacks.functions)
    try:
        fmu = chassis.fmu
        fmu.setupExperiment(tolerance=TOLERANCE, startTime=0.0, stopTime=stop)
        chassis.set({**(parameters or {}), release.input: release.value})
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        released = chassis.references([release.input])
        recorded = chassis.references(release.channels)
        steps = int(round(stop / STEP))
        rows = []
        for k in range(steps + 1):
            time = k * STEP
            rows.append([time, *fmu.getReal(recorded)])
            if k == steps:
                break
            if abs(time - RELEASE) < STEP / 2:
                fmu.setReal(released, [0.0])
            fmu.doStep(currentCommunicationPoint=time, communicationStepSize=STEP)
    except FMICallException as error:
        last = messages[-1][1] if messages else "the FMU logged no message"
        raise linearize.LinearizeError(f"{path.name} (Co-Simulation): {error}; {last}") \
            from error
    finally:
        try:
            chassis.close()
        except FMICallException:  # in the Error state only fmi2FreeInstance is allowed
            chassis.fmu.freeInstance()
            shutil.rmtree(chassis.unzipped, ignore_errors=True)
    table = np.array(rows)
    result = {"time": table[:, 0]}
    for column, name in enumerate(release.channels, start=1):
        result[name] = table[:, column]
    return result


def _basis(parameters: np.ndarray, tau: np.ndarray, oscillating: int) -> np.ndarray:
    """Columns: 1, then exp(-στ)cos(ωτ), exp(-στ)sin(ωτ) per damped sinusoid (the first
    2·`oscillating` parameters: σ, ω pairs), then exp(-στ) per decay (the rest: σ)."""
    columns = [np.ones_like(tau)]
    for sigma, omega in parameters[:2 * oscillating].reshape(-1, 2):
        decay = np.exp(-sigma * tau)
        columns += [decay * np.cos(omega * tau), decay * np.sin(omega * tau)]
    columns += [np.exp(-sigma * tau) for sigma in parameters[2 * oscillating:]]
    return np.array(columns).T


def fit_damped_sinusoids(tau: np.ndarray, signals: np.ndarray, guesses: list,
                         decays: list = ()) -> list[dict]:
    """Least-squares fit of len(guesses) damped sinusoids and len(decays) decaying exponentials
    shared by the columns of `signals` (samples × channels) at times `tau` ≥ 0; `guesses` are
    eigenvalues -σ + iω, `decays` real eigenvalues -σ to start from. Returns per damped
    sinusoid: frequency_hz (natural), damped_frequency_hz, damping_ratio and the fit's r.m.s.
    residual relative to each channel's r.m.s. (misfit), sorted by frequency."""
    scale = np.std(signals, axis=0)
    scale[scale == 0.0] = 1.0
    scaled = signals / scale
    oscillating = len(guesses)

    def residual(parameters):
        basis = _basis(parameters, tau, oscillating)
        coefficients, *_ = np.linalg.lstsq(basis, scaled, rcond=None)
        return (basis @ coefficients - scaled).ravel()

    start = np.concatenate([np.array([[-g.real, g.imag] for g in guesses]).ravel(),
                            [-float(np.real(d)) for d in decays]])
    solution = least_squares(residual, start, bounds=(0.0, np.inf), x_scale="jac",
                             xtol=1e-12, ftol=1e-12, gtol=1e-12)
    misfit = float(np.sqrt(np.mean(solution.fun ** 2)))
    modes = []
    for sigma, omega in solution.x[:2 * oscillating].reshape(-1, 2):
        natural = float(np.hypot(sigma, omega))
        modes.append({"frequency_hz": natural / (2.0 * np.pi),
                      "damped_frequency_hz": float(omega / (2.0 * np.pi)),
                      "damping_ratio": float(sigma / natural), "misfit": misfit})
    return sorted(modes, key=lambda m: m["frequency_hz"])


def excited_modes(mode_list: list, coordinates: set, kind: str = "vibration") -> list[dict]:
    """The linearisation's modes of `kind` named after one of `coordinates`, by frequency."""
    return [m for m in mode_list if m["kind"] == kind and m["dominant"] in coordinates]


def compare(path: Path, scenario: str, linear_parameters: dict | None = None,
            response_parameters: dict | None = None, jacobian: str = "fd",
            guesses: list | None = None) -> list[tuple[dict, dict]]:
    """(linear mode, fitted mode) pairs of one release scenario, in frequency order. The
    linearisation may run at other parameters than the response (a test of the comparison);
    `guesses` (eigenvalues) replace the linear modes as the fit's start."""
    release = SCENARIOS[scenario]
    lin, _ = linearize.linearize(path, linear_parameters, jacobian)
    mode_list = linearize.modes(lin)
    linear = excited_modes(mode_list, release.coordinates)
    decays = [m["eigenvalue"][0] for m in excited_modes(mode_list, release.drifts, "first order")]
    response = free_response(path, release, response_parameters)
    after = response["time"] >= RELEASE - 1e-12
    tau = response["time"][after] - RELEASE
    signals = np.array([response[name][after] for name in release.channels]).T
    if guesses is None:
        guesses = [complex(*m["eigenvalue"]) for m in linear]
    fitted = fit_damped_sinusoids(tau, signals, guesses, decays)
    return list(zip(linear, fitted))


def linear_prediction(path: Path, scenario: str, jacobian: str = "fd") -> tuple[dict, dict]:
    """The release predicted by the linearisation, y0 + C·e^{Aτ}·(x_loaded − x0), and the
    simulated one, per channel at the response's time points after the release. x_loaded is
    the FMU's own static equilibrium under the load (Model Exchange initialized with it)."""
    release = SCENARIOS[scenario]
    lin, _ = linearize.linearize(path, None, jacobian)
    with linearize.ModelExchange(path, {release.input: str(release.value)}) as loaded:
        offset = loaded.states() - lin.x0
    response = free_response(path, release)
    after = response["time"] >= RELEASE - 1e-12
    tau = response["time"][after] - RELEASE
    rows = [lin.outputs.index(name) for name in release.channels]
    # e^{A·τ} on the uniform grid: powers of one step's propagator.
    step = scipy.linalg.expm(lin.A * (tau[1] - tau[0]))
    state, predicted = offset, []
    for _ in tau:
        predicted.append(lin.y0[rows] + lin.C[rows] @ state)
        state = step @ state
    predicted = np.array(predicted)
    simulated = {name: response[name][after] for name in release.channels}
    return {name: predicted[:, k] for k, name in enumerate(release.channels)}, simulated


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fmu", type=Path,
                        default=linearize.fmu_dir() / "ForestryChassis.fmu")
    parser.add_argument("--jacobian", choices=linearize.JACOBIANS, default="dd")
    args = parser.parse_args(argv)
    # The whole table is computed before any of it is printed: an error (an FMU that is not
    # the chassis, a refused call) then prints its message alone, not a table header above it.
    lines = []
    try:
        for scenario in SCENARIOS:
            for linear, fitted in compare(args.fmu, scenario, jacobian=args.jacobian):
                difference = fitted["frequency_hz"] / linear["frequency_hz"] - 1.0
                lines.append(
                    f"| {scenario} | {linear['dominant']} | {linear['frequency_hz']:.3f} | "
                    f"{fitted['frequency_hz']:.3f} | {difference * 100:+.2f} % | "
                    f"{linear['damping_ratio']:.3f} | {fitted['damping_ratio']:.3f} | "
                    f"{fitted['misfit']:.1e} |")
    except linearize.LinearizeError as error:
        print(f"free_response.py: {error}", file=sys.stderr)
        return 2
    print("| release | linear mode | f_n linear (Hz) | f_n fitted (Hz) | Δf | ζ linear | "
          "ζ fitted | misfit |")
    print("|---|---|---|---|---|---|---|---|")
    for line in lines:
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
