"""Issue 14's hydraulic example: ForestryChassis with force-driven legs (legs.mode = 5) on eight
valve-controlled cylinders in the master (tools/python/hydraulic_chassis.py), levelled by
LevelingController through the valves, P1 shortened to the first 9 s (the locked legs' peak is
at 7.6 s, the hydraulically levelled one at 4.16 s); and the force mode's end-stop notices the
example's cylinders meet."""

import dataclasses
import sys

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from conftest import REPOSITORY, fmu_dir

sys.path.insert(0, str(REPOSITORY / "tools" / "python"))

import closed_loop  # noqa: E402
import hydraulic_chassis  # noqa: E402
import hydraulic_leg  # noqa: E402

STOP = 9.0  # s, 1200 controller periods
H = hydraulic_chassis.HYDRAULICS
# The derivation of spool_for_velocity balances the valve flows alone.
WITHOUT_LEAKAGE = dataclasses.replace(H, leakage=0.0)


def bank_with_state(rng):
    """A bank of eight cylinders of the chassis' strokes at random lengths and pressures."""
    low = np.array([0.15, 0.32] * 4)
    high = np.array([0.25, 0.48] * 4)
    lengths = low + (high - low) * rng.uniform(0.05, 0.95, 8)
    bank = hydraulic_chassis.CylinderBank(H, low, high, lengths, rng.uniform(2e3, 6e3, 8))
    bank.pressures = rng.uniform(1e6, 15e6, (2, 8))
    return bank, low, high, lengths


def test_the_bank_is_the_cylinder_model_of_hydraulic_leg():
    """Every column of the vectorised bank has hydraulic_leg.Cylinder's right-hand side, for
    spools of both signs and pressure drops in the turbulent and the laminar range."""
    rng = np.random.default_rng(14)
    bank, low, high, lengths = bank_with_state(rng)
    bank.pressures[0, 0] = H.supply_pressure - 0.5 * H.laminar_pressure  # laminar edge
    rates = rng.uniform(-0.2, 0.2, 8)
    spools = np.array([1.0, -1.0, 0.3, -0.3, 0.0, 0.7, -0.05, 0.02])
    vectorised = bank.rates(bank.pressures, lengths, rates, spools)
    for i in range(8):
        single = hydraulic_leg.Cylinder(H, low[i], high[i], lengths[i], 0.0)
        reference = single._rates(bank.pressures[:, i], lengths[i], rates[i], spools[i])
        assert vectorised[:, i] == pytest.approx(reference, rel=1e-12, abs=1e-6)


def test_the_exponential_step_matches_fine_rk4():
    """One communication step of the bank (exponential Euler, the displacement integrated
    exactly) against hydraulic_leg.Cylinder's RK4 with 200 sub-steps, at 0.2 m/s and chamber
    pressures far off balance (up to 5.4 bar in the 0.5 ms step): each pressure change agrees to
    5·10⁻⁴ of itself (measured: at most 2.8·10⁻⁴, 7·10⁻⁵ at 0.125 ms: the orifice law's
    curvature over the step)."""
    rng = np.random.default_rng(7)
    bank, low, high, lengths = bank_with_state(rng)
    spools = np.linspace(-1.0, 1.0, 8)
    step = hydraulic_chassis.STEP
    new_lengths = lengths + step * np.linspace(-0.2, 0.2, 8)
    start = bank.pressures.copy()
    references = []
    for i in range(8):
        single = hydraulic_leg.Cylinder(H, low[i], high[i], lengths[i], 0.0)
        single.cap_pressure, single.rod_pressure = start[:, i]
        single.advance(new_lengths[i], step, spools[i], substeps=200)
        references.append([single.cap_pressure, single.rod_pressure])
    bank.advance(new_lengths, step, spools)
    change, reference = bank.pressures - start, np.array(references).T - start
    assert np.max(np.abs(change)) > 1e5  # the step really changes the pressures (≥ 1 bar)
    assert np.all(np.abs(change - reference) < 5e-4 * np.abs(reference))


def test_the_spool_for_a_velocity_gives_it_in_steady_state():
    """At the chamber pressures the derivation assumes, the bank's own valve flows are exactly
    the displaced flows A·v and the chamber pressures carry the load."""
    for velocity, load in ((0.1, 4000.0), (-0.1, 4000.0), (0.05, -2000.0), (-0.02, 9000.0)):
        spool = hydraulic_chassis.spool_for_velocity(H, np.array([velocity]), np.array([load]))
        assert 0.0 < abs(spool[0]) < 1.0 and np.sign(spool[0]) == np.sign(velocity)
        w = abs(velocity) / (H.valve_coefficient * abs(spool[0]))
        if velocity > 0:
            cap, rod = H.supply_pressure - (H.cap_area * w) ** 2, H.tank_pressure + (H.rod_area * w) ** 2
        else:
            cap, rod = H.tank_pressure + (H.cap_area * w) ** 2, H.supply_pressure - (H.rod_area * w) ** 2
        bank = hydraulic_chassis.CylinderBank(WITHOUT_LEAKAGE, [0.15], [0.25], [0.2], [0.0])
        flows = bank.flows(np.array([[cap], [rod]]), spool)
        assert flows[:, 0] == pytest.approx([H.cap_area * velocity, -H.rod_area * velocity], rel=1e-9)
        assert cap * H.cap_area - rod * H.rod_area == pytest.approx(load, rel=1e-9)


@pytest.fixture(scope="module")
def runs():
    for name in ("ForestryChassis", "LevelingController"):
        if not (fmu_dir() / f"{name}.fmu").is_file():
            pytest.fail(f"{name}.fmu does not exist: run `cargo run --release -p tools -- build`")
    hydraulic = hydraulic_chassis.run(stop_time=STOP)
    locked = closed_loop.run_locked(hydraulic_chassis.SPEED, stop_time=STOP)
    return hydraulic, locked


def test_the_hydraulic_levelling_cuts_the_p1_peak(runs):
    """Levelled through the valves and the oil, P1's peak joint pitch falls well below the
    locked legs' (12.99°) and stays near the ideal velocity-source cylinders' of closed_loop.py
    (2.95°; the hydraulic 3.19°: valves that give the commanded velocity only in steady state,
    and the oil's compliance)."""
    hydraulic, locked = runs
    peak = closed_loop.peak_joint_pitch(hydraulic)
    reference = closed_loop.peak_joint_pitch(locked)
    ideal = closed_loop.peak_joint_pitch(closed_loop.run_closed_loop(
        *closed_loop.scenario(hydraulic_chassis.SPEED, False), stop_time=STOP))
    assert reference > 12.0  # the locked run crossed the obstacle in the window
    assert peak < 0.5 * reference, (peak, reference)
    assert abs(peak - ideal) < 0.5, (peak, ideal)


def test_the_valves_moved_the_legs_and_the_oil_carried_them(runs):
    hydraulic, _ = runs
    lengths, spools = hydraulic["lengths"], hydraulic["spools"]
    # The controller's commands opened the valves and moved the cylinders by centimetres.
    assert np.max(np.abs(spools)) > 0.1
    assert np.max(np.abs(lengths - lengths[0])) > 0.02
    # The chambers never cavitate nor exceed twice the supply (no relief valve modelled).
    for side in ("capPressure", "rodPressure"):
        assert np.all(hydraulic[side] > 0.0), side
        assert np.all(hydraulic[side] < 2.0 * H.supply_pressure), side
    # Before the obstacle (t < 3.5 s) the oil holds the legs still (a closed valve, locked oil).
    early = hydraulic["time"] < 3.5
    assert np.max(np.abs(lengths[early] - lengths[0])) < 1e-3
    # The forces that carried the vehicle are the holding forces the chassis reported at t0.
    assert hydraulic["forces"][early][-1] == pytest.approx(hydraulic["holding"], rel=0.02)


COMPARED = 4.5  # s, through the front wheel's climb, where the levelled peak is (4.16 s)


def test_the_extrapolated_coupling_at_four_times_the_step_agrees_with_the_held_one(runs):
    """The default coupling (forces extrapolated to mid-step, 0.5 ms) against held forces at
    0.125 ms over the first crossing: the same joint pitch to 0.01° at every sample."""
    extrapolated, _ = runs
    held = hydraulic_chassis.run(stop_time=COMPARED, step=hydraulic_chassis.HELD_STEP,
                                 coupling="held")
    samples = len(held["time"])
    difference = np.degrees(np.abs(held["joint.pitch"] - extrapolated["joint.pitch"][:samples]))
    assert np.max(difference) < 0.01, np.max(difference)


@pytest.mark.parametrize("coupling, step, stop", [("held", 3.75e-4, STOP),
                                                  ("extrapolated", 1.25e-3, 1.0)])
def test_a_step_past_the_stability_limit_diverges(runs, coupling, step, stop):
    """The example's steps are below the estimates (hydraulic_chassis' docstring: 2·b/k = 0.167
    ms held, 2/ω = 0.97 ms extrapolated), and a step past them is not stable: the exchange
    rings up until a hydraulic force leaves the chassis' input range (±10⁵ N), refused by the
    FMU (measured: held 0.15 ms runs, 0.1875 ms diverges on the obstacles, 0.375 ms within the
    9 s; extrapolated 0.75 ms runs, 0.94 ms diverges at once)."""
    extrapolated, _ = runs
    limits = extrapolated["criticalSteps"]
    assert hydraulic_chassis.HELD_STEP < limits["held"] < 3.75e-4
    assert hydraulic_chassis.STEP < limits["extrapolated"] < 1.25e-3
    with pytest.raises(FMICallException):
        hydraulic_chassis.run(stop_time=stop, step=step, coupling=coupling)


def test_an_engaged_end_stop_is_a_notice():
    """Through the FMU: the legs held by the reported holding forces engage no end stop; 2 kN
    more on leg 1's lift cylinder runs it onto its stop, which the chassis reports once, as a
    notice answered fmi2OK (issue 14: as the kinematic modes report their stroke stops)."""
    log = hydraulic_chassis.FmuLog(hidden="")
    chassis = closed_loop.Slave(fmu_dir() / "ForestryChassis.fmu", "stops", callbacks=log.callbacks)
    step = 0.0075
    try:
        chassis.fmu.setDebugLogging(True, [])
        closed_loop.initialize(((chassis, {"legs.mode": hydraulic_chassis.FORCE_MODE}),), 1.0)
        holding = chassis.fmu.getReal(chassis.references(hydraulic_chassis.HOLDING))
        applied = chassis.references(hydraulic_chassis.APPLIED)
        chassis.fmu.setReal(applied, holding)
        for k in range(40):
            chassis.fmu.doStep(k * step, step)
        held = [m for _, m in log.messages if hydraulic_chassis.END_STOP_NOTICE in m]
        chassis.fmu.setReal(applied, [holding[0] + 2000.0, *holding[1:]])
        for k in range(40, 80):
            chassis.fmu.doStep(k * step, step)
    finally:
        chassis.close()
    stops = [(status, m) for status, m in log.messages if hydraulic_chassis.END_STOP_NOTICE in m]
    assert held == []
    assert len(stops) == 1, stops
    status, message = stops[0]
    assert status == 0  # fmi2OK
    assert "leg[1].liftCylinder reached a stroke stop" in message
    assert "end stop is engaged" in message
