"""LuffingWheelLeg and ForestryChassis as Model Exchange FMUs under fmpy's CVODE (issue 15): both
interfaces in one binary, the ME runs agreeing with the Co-Simulation runs (the chassis: P3's
peak joint pitch within 0.05 deg), and the Co-Simulation-only controller.

fmpy 0.3.32 sometimes calls its CVODE right-hand side with a NULL vector (and then crashes the
interpreter) when several Model Exchange simulations run in one process, independently of the
FMU (its solver objects are freed out of order); each ME simulation therefore runs in a fresh
process."""

import multiprocessing
import sys
import time

import fmpy
import numpy as np
import pytest

from conftest import REPOSITORY, fmu_dir

sys.path.insert(0, str(REPOSITORY / "tools" / "python"))
from paper_scenario import OUTPUT_INTERVAL, SCENARIOS  # noqa: E402

LENGTHS = ["liftCylinder.length", "dropCylinder.length"]

FORCE_MODE = {
    "actuation": 1,
    "liftCylinder.length0": 0.2,
    "dropCylinder.length0": 0.4,
    "wheel.force.y": -1815.0,
    "liftCylinder.appliedForce": 3000.0,
    "dropCylinder.appliedForce": 2500.0,
}


def _simulate(arguments):
    path, options = arguments
    return fmpy.simulate_fmu(path, logger=lambda *a: None, **options)


def simulate(path, **options):
    """fmpy.simulate_fmu in a fresh process (see the module's docstring)."""
    context = multiprocessing.get_context("spawn")
    with context.Pool(1) as pool:
        return pool.map(_simulate, [(path, options)])[0]


def on_grid(exchanged, stepped):
    """The ME result at the CS output times (fmpy adds a row before and after each event: the
    last row at or before each time is the value after the event)."""
    index = [np.nonzero(exchanged["time"] <= t + 1e-12)[0][-1] for t in stepped["time"]]
    return exchanged[index]


def deviation(exchanged, stepped, names):
    aligned = on_grid(exchanged, stepped)
    return max(float(np.max(np.abs(aligned[name] - stepped[name]))) for name in names)


def test_the_leg_offers_both_interfaces(luffing_wheel_leg):
    description = fmpy.read_model_description(luffing_wheel_leg)
    assert description.modelExchange.modelIdentifier == "LuffingWheelLeg"
    assert description.coSimulation.modelIdentifier == "LuffingWheelLeg"
    assert description.numberOfEventIndicators == 4
    states = [d.variable.derivative.name for d in description.derivatives]
    assert states == LENGTHS + ["liftCylinder.rate", "dropCylinder.rate"]
    # Exact partial derivatives in both interfaces (tests/tests/directional_derivatives.rs).
    assert description.modelExchange.providesDirectionalDerivative
    assert description.coSimulation.providesDirectionalDerivative


@pytest.mark.parametrize("name", ["LevelingController"])
def test_the_other_fmus_are_co_simulation_only(name):
    description = fmpy.read_model_description(str(fmu_dir() / f"{name}.fmu"))
    assert description.modelExchange is None
    assert description.coSimulation is not None


def test_defaults_run_as_model_exchange(luffing_wheel_leg):
    exchanged = simulate(luffing_wheel_leg, fmi_type="ModelExchange", output=LENGTHS + ["wheel.x", "wheel.y"])
    stepped = fmpy.simulate_fmu(luffing_wheel_leg, fmi_type="CoSimulation", output=LENGTHS + ["wheel.x", "wheel.y"])
    assert exchanged["time"][-1] == pytest.approx(2.0)
    assert deviation(exchanged, stepped, LENGTHS + ["wheel.x", "wheel.y"]) == 0.0


def test_velocity_mode_agrees_with_the_exact_co_simulation(luffing_wheel_leg):
    # The drop cylinder reaches its 0.48 m stop at 0.5 s and is held there; the lift retracts.
    start = {"liftCylinder.velocity": -0.04, "dropCylinder.velocity": 0.2}
    options = dict(stop_time=2.0, start_values=start, output=LENGTHS, output_interval=0.01)
    exchanged = simulate(luffing_wheel_leg, fmi_type="ModelExchange", **options)
    stepped = fmpy.simulate_fmu(luffing_wheel_leg, fmi_type="CoSimulation", **options)
    assert deviation(exchanged, stepped, LENGTHS) <= 1e-9
    assert exchanged["dropCylinder.length"][-1] == 0.48


@pytest.mark.parametrize("tolerance, max_step, bound", [(1e-10, 1e-5, 1e-7), (1e-8, 1e-3, 3e-5)])
def test_force_mode_agrees_with_co_simulation(luffing_wheel_leg, tolerance, max_step, bound):
    """Through a stroke stop (the drop cylinder reaches its minimum at 0.187 s, with an impact)."""
    outputs = LENGTHS + ["wheel.x", "wheel.y"]
    exchanged = simulate(
        luffing_wheel_leg,
        fmi_type="ModelExchange",
        stop_time=1.0,
        start_values=FORCE_MODE,
        output=outputs,
        output_interval=1e-3,
        relative_tolerance=tolerance,
    )
    stepped = fmpy.simulate_fmu(
        luffing_wheel_leg,
        fmi_type="CoSimulation",
        stop_time=1.0,
        start_values={**FORCE_MODE, "solver.maxStep": max_step},
        output=outputs,
        output_interval=1e-3,
    )
    # The row before the event shows the indicator's 1 nm hysteresis past the stop; the event
    # puts the cylinder back on it exactly.
    assert exchanged["dropCylinder.length"].min() >= 0.32 - 1.1e-9
    assert 0.32 in exchanged["dropCylinder.length"]
    assert deviation(exchanged, stepped, outputs) <= bound


CHASSIS = str(fmu_dir() / "ForestryChassis.fmu")


def test_the_chassis_offers_both_interfaces():
    description = fmpy.read_model_description(CHASSIS)
    assert description.modelExchange.modelIdentifier == "ForestryChassis"
    assert description.coSimulation.modelIdentifier == "ForestryChassis"
    states = [d.variable.derivative.name for d in description.derivatives]
    assert len(states) == 49
    assert states[:3] == ["state.joint.x", "state.joint.y", "state.joint.z"]
    assert states[-1] == "state.joint.yaw"
    # Tyre segments 30, wheels' reach of the obstacle 18, strokes 16, joint stops 2, schedule 12,
    # quaternion drift, steering.
    assert description.numberOfEventIndicators == 80


COMFORT = ["comfort.seat.awz", "comfort.seat.vdvz", "comfort.seat.awx", "comfort.rearFrame.awz"]
COMFORT_TOLERANCE = 0.01


def peak_pitch_deg(result):
    """MODEL.md §11's peak joint pitch: max |psi - psi(0)|, psi = -joint.pitch (deg)."""
    psi = -np.degrees(result["joint.pitch"])
    return float(np.max(np.abs(psi - psi[0])))


def test_p3_under_cvode_gives_the_co_simulation_peak():
    """The paper scenario P3 (schedule on the distance clock) integrated by fmpy's CVODE through
    the ODE form: its peak joint pitch within 0.05 deg of the Co-Simulation run's."""
    options = dict(
        stop_time=15.0,
        start_values=SCENARIOS["P3"],
        output=["joint.pitch", "distance"] + COMFORT,
        output_interval=OUTPUT_INTERVAL,
    )
    started = time.perf_counter()
    exchanged = simulate(CHASSIS, fmi_type="ModelExchange", relative_tolerance=1e-6, **options)
    wall = time.perf_counter() - started
    stepped = fmpy.simulate_fmu(CHASSIS, fmi_type="CoSimulation", **options)
    print(f"P3 Model Exchange under fmpy CVODE: {wall:.2f} s wall (process start included)")
    assert exchanged["time"][-1] == pytest.approx(15.0)
    difference = abs(peak_pitch_deg(exchanged) - peak_pitch_deg(stepped))
    print(f"peak joint pitch: ME {peak_pitch_deg(exchanged):.4f} deg, CS {peak_pitch_deg(stepped):.4f} deg")
    assert difference <= 0.05
    assert exchanged["distance"][-1] == pytest.approx(stepped["distance"][-1], abs=1e-3)
    # The vibration meter read fmpy's completed steps (one per 7.5 ms output point, the
    # Co-Simulation sub-step length): the same measures within COMFORT_TOLERANCE.
    for name in COMFORT:
        me, cs = exchanged[name][-1], stepped[name][-1]
        print(f"{name}: ME {me:.5f}, CS {cs:.5f}")
        assert cs > 0.0 and abs(me - cs) <= COMFORT_TOLERANCE * cs, name
