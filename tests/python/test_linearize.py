"""tools/python/linearize.py (issue 15): ForestryChassis linearised at its static equilibrium
through Model Exchange, its modes against a damped-sinusoid fit to the Co-Simulation free
response after a small drop (tools/python/free_response.py), and the exact Jacobian of
fmi2GetDirectionalDerivative against central differences computed outside the FMU."""

import json
import sys

import numpy as np
import pytest

from conftest import REPOSITORY, fmu_dir

sys.path.insert(0, str(REPOSITORY / "tools" / "python"))
import free_response  # noqa: E402
import linearize  # noqa: E402

CHASSIS = fmu_dir() / "ForestryChassis.fmu"
# The issue asks for 5 %; measured: 0.07 %, 0.04 %, 0.88 % (in-plane), 0.00 %, 0.02 % (roll).
# 2 % keeps a margin of two over the largest and still fails a linearisation with a 10 % wrong
# tyre stiffness, whose frequencies are 4.1-5.0 % off (test_a_wrong_stiffness_fails_the_check).
FREQUENCY_BOUND = 0.02
DAMPING_BOUND = 0.05  # relative; measured ≤ 0.5 %
# The bound for exact against central differences, per column: 1e-6·max(1, ‖FD‖∞).
# The script's differences (step 1e-6·max(1, |x|)) are good to about 5e-8 on this scale
# (steps 1e-5 and 1e-7 give 3.3e-6 and 3.0e-7 against it: truncation ∝ h², rounding ∝ 1/h).
EXACT_BOUND = 1e-6


def provides_directional_derivative() -> bool:
    from fmpy import read_model_description
    return bool(read_model_description(str(CHASSIS)).modelExchange.providesDirectionalDerivative)


NO_DD = "ForestryChassis does not provide directional derivatives in this build (issue 15's " \
        "chassis part)"
JACOBIAN = "dd" if CHASSIS.is_file() and provides_directional_derivative() else "fd"


@pytest.fixture(scope="module")
def defaults():
    if not CHASSIS.is_file():
        pytest.fail(f"{CHASSIS} does not exist: run `cargo run --release -p tools -- build` first")
    lin, _ = linearize.linearize(CHASSIS, {}, JACOBIAN)
    return lin, linearize.modes(lin)


def relative(a: float, b: float) -> float:
    return abs(a / b - 1.0)


@pytest.mark.parametrize("scenario, count", [("in-plane", 3), ("roll", 2)])
def test_modes_agree_with_the_free_response(scenario, count):
    """Bounce and pitch: the chassis' in-plane motion is three coupled modes (the frames
    folding at J, the rear frame's pitch, the front frame's pitch about J; docs/linearization.md),
    every one of which moves the barycentre and pitches a frame. All three, and both roll
    modes, against damped sinusoids fitted to the free response after the release."""
    pairs = free_response.compare(CHASSIS, scenario, jacobian=JACOBIAN)
    assert len(pairs) == count
    for linear, fitted in pairs:
        assert fitted["misfit"] < 1e-3
        assert relative(fitted["frequency_hz"], linear["frequency_hz"]) <= FREQUENCY_BOUND
        assert relative(fitted["damping_ratio"], linear["damping_ratio"]) <= DAMPING_BOUND
    dominant = {linear["dominant"] for linear, _ in pairs}
    assert dominant == ({"pitch", "joint pitch"} if scenario == "in-plane" else {"joint roll"})


@pytest.mark.parametrize("scenario", sorted(free_response.SCENARIOS))
def test_the_linear_model_predicts_the_release(scenario):
    """y0 + C·e^{Aτ}·Δx0 against the Co-Simulation response, every channel over the whole
    window, within 1 % of the channel's largest excursion (measured ≤ 0.30 %, joint.pitch: the
    second-order terms of the release's offset)."""
    predicted, simulated = free_response.linear_prediction(CHASSIS, scenario, JACOBIAN)
    for name, values in simulated.items():
        excursion = np.max(np.abs(values - values[-1]))
        assert np.max(np.abs(predicted[name] - values)) <= 0.01 * excursion, name


def test_the_fit_does_not_lean_on_its_start():
    """Started 10 % off (every eigenvalue scaled by 1.1), the fit finds the same modes."""
    release = free_response.SCENARIOS["in-plane"]
    lin, _ = linearize.linearize(CHASSIS, {}, JACOBIAN)
    mode_list = linearize.modes(lin)
    linear = free_response.excited_modes(mode_list, release.coordinates)
    off = [1.1 * complex(*m["eigenvalue"]) for m in linear]
    fitted = free_response.compare(CHASSIS, "in-plane", jacobian=JACOBIAN, guesses=off)
    for (_, from_off), (_, from_linear) in zip(fitted, free_response.compare(
            CHASSIS, "in-plane", jacobian=JACOBIAN)):
        assert relative(from_off["frequency_hz"], from_linear["frequency_hz"]) < 1e-6


def test_a_wrong_stiffness_fails_the_check():
    """The comparison can fail: a linearisation with the tyre stiffness 10 % high (the response
    at the defaults) is 4.1-5.0 % off, outside FREQUENCY_BOUND."""
    pairs = free_response.compare(CHASSIS, "in-plane",
                                  linear_parameters={"tyre.verticalStiffness": "341000"},
                                  jacobian=JACOBIAN)
    worst = max(relative(f["frequency_hz"], l["frequency_hz"]) for l, f in pairs)
    assert worst > FREQUENCY_BOUND


def test_the_mode_table_at_defaults(defaults):
    lin, mode_list = defaults
    assert lin.A.shape == (49, 49) and lin.B.shape == (49, len(lin.inputs))
    assert lin.C.shape == (len(lin.outputs), 49) and lin.D.shape == (len(lin.outputs), 30)
    name, residual = lin.residual
    assert residual < linearize.EQUILIBRIUM_RESIDUAL, name
    kinds = [m["kind"] for m in mode_list]
    assert "unstable" not in kinds
    assert kinds.count("vibration") == 5
    assert kinds.count("zero") == 35
    # The steering joint follows its input at (target - yaw)/7.5 ms: λ = -1/7.5 ms exactly.
    steering = [m for m in mode_list if m["dominant"] == "steering joint"]
    assert len(steering) == 1
    assert steering[0]["time_constant_s"] == pytest.approx(0.0075, rel=1e-6)
    # Nothing restores the position, the heading on level ground and the distance clock; the
    # quaternion's norm is no degree of freedom; kinematic legs' cylinders move as commanded.
    zero = {m["dominant"]: m["cause"] for m in mode_list if m["kind"] == "zero"}
    for name in ("position x", "position y", "heading", "distance", "quaternion norm"):
        assert zero[name] == "ignorable"
    assert zero["leg[1].liftCylinder.length"] == "prescribed"


def test_the_script_writes_its_model_as_json(tmp_path):
    target = tmp_path / "lin.json"
    assert linearize.main(["--fmu", str(CHASSIS), "--jacobian", JACOBIAN,
                           "--json", str(target)]) == 0
    written = json.loads(target.read_text())
    assert np.array(written["A"]).shape == (49, 49)
    assert len(written["states"]) == 49 and written["states"][0] == "state.joint.x"
    assert np.array(written["D"]).shape == (len(written["outputs"]), len(written["inputs"]))
    assert written["jacobian"] == JACOBIAN
    assert sum(m["kind"] == "vibration" for m in written["modes"]) == 5


def test_a_parameter_changes_the_modes():
    """--parameter reaches the FMU before initialization: 20 % more tyre stiffness raises every
    vibration frequency by √1.2 within 0.5 % (the tyres are the springs; the damping and the
    tyres' slip forces shift it by 0.1-0.3 %)."""
    softer, _ = linearize.linearize(CHASSIS, {}, "fd")
    stiffer, _ = linearize.linearize(CHASSIS, {"tyre.verticalStiffness": "372000"}, "fd")
    before = [m["frequency_hz"] for m in linearize.modes(softer) if m["kind"] == "vibration"]
    after = [m["frequency_hz"] for m in linearize.modes(stiffer) if m["kind"] == "vibration"]
    assert len(after) == len(before) == 5
    for a, b in zip(after, before):
        assert a / b == pytest.approx(np.sqrt(1.2), rel=0.005)


def test_without_directional_derivatives_the_script_says_so(capsys):
    """The default Jacobian is fmi2GetDirectionalDerivative; without it the script refuses
    (exit 2, a message naming --jacobian fd) instead of falling back silently."""
    status = linearize.main(["--fmu", str(CHASSIS)])
    if provides_directional_derivative():
        assert status == 0
    else:
        assert status == 2
        assert "does not provide directional derivatives" in capsys.readouterr().err


@pytest.mark.skipif(not provides_directional_derivative(), reason=NO_DD)
@pytest.mark.parametrize("parameters", [
    {},
    # External cylinder velocities, the lift cylinders 10 mm off their stroke end (at the end a
    # one-sided exact derivative meets a difference that straddles the stop).
    {"legs.mode": "1", "legs.neutral.liftLength": "0.24"},
    {"drive.mode": "2"},  # wheel torques: the spins are states
    {"terrain.roughness.class": "4", "terrain.roughness.seed": "1"},  # ISO 8608 class D
])
def test_exact_and_difference_jacobians_agree(parameters):
    """The FMU's exact derivatives checked from outside: A, B, C, D against the script's
    central differences, entry-wise within EXACT_BOUND·max(1, ‖FD column‖∞); measured 6.8e-8,
    2.0e-8, 6.8e-8, 1.4e-7. The differences at steps 1e-6 and 1e-7 agree within 3.0e-7, 2.3e-8,
    3.0e-7 at the first three points (smooth)."""
    _, check = linearize.linearize(CHASSIS, parameters, "dd", check_fd=True)
    assert check["max"] <= EXACT_BOUND, check


LEG = fmu_dir() / "LuffingWheelLeg.fmu"
# Away from the stroke ends (the default lift cylinder rests on its maximum, where a central
# difference of its rate straddles the stop and reads 0.5); force mode as test_model_exchange.
LEG_POINTS = {
    "velocity": {"liftCylinder.length0": "0.2", "dropCylinder.length0": "0.4"},
    "force": {"actuation": "1", "liftCylinder.length0": "0.2", "dropCylinder.length0": "0.4",
              "wheel.force.y": "-1815", "liftCylinder.appliedForce": "3000",
              "dropCylinder.appliedForce": "2500"},
}


@pytest.mark.parametrize("mode", sorted(LEG_POINTS))
def test_the_exact_path_on_the_leg(mode):
    """The script's dd path (value references from <ModelStructure>, one seeded call per
    known, the split into A, B, C, D) on the FMU that has exact derivatives already: it agrees
    with the script's differences (measured 1.5e-8 and 7.4e-8), and the columns of A in force
    mode are the ODE's (der(length) = rate)."""
    with linearize.ModelExchange(LEG, LEG_POINTS[mode]) as model:
        exact = linearize.exact_jacobian(model)
        check = linearize.compare(exact, linearize.difference_jacobian(model))
        states = model.state_names
    assert check["max"] <= EXACT_BOUND, check
    A = exact[0]
    for length, rate in (("liftCylinder.length", "liftCylinder.rate"),
                         ("dropCylinder.length", "dropCylinder.rate")):
        expected = 1.0 if mode == "force" else 0.0
        assert A[states.index(length), states.index(rate)] == expected


@pytest.mark.parametrize("arguments, message", [
    (["--parameter", "tyre.stifness=1"], "no variable 'tyre.stifness'"),
    (["--parameter", "tyre.radius=-1"], "-1 m is outside its range"),  # the FMU's own message
    (["--parameter", "legs.mode=x"], "legs.mode=x"),
])
def test_bad_input_is_a_clear_error(capsys, arguments, message):
    assert linearize.main(["--fmu", str(CHASSIS), "--jacobian", "fd", *arguments]) == 2
    assert message in capsys.readouterr().err


def test_a_file_that_is_no_fmu_is_a_clear_error(capsys, tmp_path):
    not_an_fmu = tmp_path / "notes.fmu"
    not_an_fmu.write_text("not a zip archive")
    assert linearize.main(["--fmu", str(not_an_fmu), "--jacobian", "fd"]) == 2
    assert "notes.fmu is not an FMU" in capsys.readouterr().err


def test_free_response_prints_only_the_error_for_a_file_that_is_no_fmu(capsys, tmp_path):
    """free_response.py computes its table before printing it: a bad FMU gives its message
    and exit status 2, not a table header above a message."""
    not_an_fmu = tmp_path / "notes.fmu"
    not_an_fmu.write_text("not a zip archive")
    assert free_response.main(["--fmu", str(not_an_fmu)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert "notes.fmu is not an FMU" in captured.err


def test_an_unwritable_json_path_is_a_clear_error(capsys, tmp_path):
    target = tmp_path / "missing" / "lin.json"
    assert linearize.main(["--fmu", str(CHASSIS), "--jacobian", "fd", "--json", str(target)]) == 2
    assert "cannot write" in capsys.readouterr().err


def test_another_fmu_is_refused(capsys):
    assert linearize.main(["--fmu", str(LEG), "--jacobian", "fd"]) == 2
    assert "LuffingWheelLeg.fmu is LuffingWheelLeg" in capsys.readouterr().err
