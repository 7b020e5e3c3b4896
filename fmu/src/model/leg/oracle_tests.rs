//! The unit-test oracles of MODEL.md §10.1–10.4: every vector of `spec/test_vectors.json` (in mm
//! and degrees) to 1e-12 absolute + 1e-9 relative, and the printed §10.4 tables to half their
//! last digit.

use nalgebra::Vector2;
use serde_json::Value;

use super::dynamics::{cylinder_forces, LegInertia};
use super::geometry::LegGeometry;

/// The repository's one copy of the vectors (spec/README.md), compiled in so that the tests
/// read no file at run time.
const VECTORS: &str = include_str!("../../../../spec/test_vectors.json");

/// Vertical wheel load of §10.3 (1/6 of the vehicle weight), N.
const WHEEL_LOAD: f64 = 1815.0;

fn within(name: &str, case: &str, value: f64, reference: f64, absolute: f64, relative: f64) {
    let error = (value - reference).abs();
    assert!(
        error <= absolute + relative * reference.abs(),
        "{case}: {name} = {value}, oracle {reference}, error {error:e}"
    );
}

fn field(vector: &Value, name: &str) -> f64 {
    vector.get(name).and_then(Value::as_f64).unwrap_or(f64::NAN)
}

/// Every quantity of one JSON vector, computed by the model and converted to mm / deg.
fn computed(geometry: &LegGeometry, lift_mm: f64, drop_mm: f64) -> Vec<(&'static str, f64)> {
    let (lift, drop) = (lift_mm / 1000.0, drop_mm / 1000.0);
    let pose = geometry.pose(lift, drop);
    let jac = geometry.jacobian(&pose, lift, drop);
    let (f1, f2) = cylinder_forces(
        geometry,
        &LegInertia::MASSLESS,
        &pose,
        Vector2::new(lift, drop),
        Vector2::zeros(),
        Vector2::zeros(),
        Vector2::new(0.0, -WHEEL_LOAD),
        Vector2::new(0.0, 9.81),
    );
    // The paper's eqs 10–11 and 17/23 as printed (they drop α): for comparison only.
    let paper_angle = pose.beta - std::f64::consts::FRAC_PI_6;
    let cf_mm = geometry.leg_cf * 1000.0;
    let oc_mm = geometry.side_oc() * 1000.0;
    let dtheta2_ddrop_per_mm = jac.dtheta2_ddrop / 1000.0;
    vec![
        ("theta1_deg", pose.theta1.to_degrees()),
        ("LBC", pose.lbc * 1000.0),
        ("alpha_deg", pose.alpha.to_degrees()),
        ("theta2_deg", pose.beta.to_degrees()),
        ("gamma_deg", pose.gamma.to_degrees()),
        ("phi_deg", pose.phi.to_degrees()),
        ("Ex", pose.e.x * 1000.0),
        ("Ey", pose.e.y * 1000.0),
        ("Bx", pose.b.x * 1000.0),
        ("By", pose.b.y * 1000.0),
        ("Ax", pose.a.x * 1000.0),
        ("Ay", pose.a.y * 1000.0),
        ("Fx", pose.wheel.x * 1000.0),
        ("Fy", pose.wheel.y * 1000.0),
        ("dth1_dL1", jac.dtheta1_dlift / 1000.0),
        ("dth2_dL2", dtheta2_ddrop_per_mm),
        ("dgam_dth1", jac.dgamma_dtheta1),
        ("dFx_dL1", jac.wheel_per_lift.x),
        ("dFy_dL1", jac.wheel_per_lift.y),
        ("dFx_dL2", jac.wheel_per_drop.x),
        ("dFy_dL2", jac.wheel_per_drop.y),
        (
            "paper_dFx_dL2",
            -cf_mm * paper_angle.sin() * dtheta2_ddrop_per_mm,
        ),
        (
            "paper_dFy_dL2",
            cf_mm * paper_angle.cos() * dtheta2_ddrop_per_mm,
        ),
        ("paper_drop_Fx", cf_mm * paper_angle.cos()),
        ("paper_drop_Fy", cf_mm * paper_angle.sin() + oc_mm),
        ("F1_hold", f1),
        ("F2_hold", f2),
    ]
}

#[test]
fn every_json_vector_matches() {
    let vectors: Value = serde_json::from_str(VECTORS).unwrap_or(Value::Null);
    let vectors = vectors.as_array().cloned().unwrap_or_default();
    assert_eq!(
        vectors.len(),
        10,
        "test_vectors.json must hold the 10 vectors of §10"
    );
    let geometry = LegGeometry::default();
    let mut checked = 0;
    for vector in &vectors {
        let (lift_mm, drop_mm) = (field(vector, "L1"), field(vector, "L2"));
        let case = format!("(L1, L2) = ({lift_mm}, {drop_mm}) mm");
        let values = computed(&geometry, lift_mm, drop_mm);
        // Every key of the vector is checked (a new key in the JSON fails until it is covered).
        let keys = vector.as_object().map(|o| o.len()).unwrap_or(0);
        assert_eq!(keys, values.len() + 2, "{case}: keys not covered");
        for (name, value) in values {
            within(name, &case, value, field(vector, name), 1e-12, 1e-9);
            checked += 1;
        }
    }
    assert_eq!(checked, 270);
}

#[test]
fn generalised_force_oracles_of_10_4() {
    // Per 1 N of cylinder force, N·mm/rad: dL1/dθ1 and dL2/dθ2 (printed to 4 decimals).
    let table = [
        (150.0, 380.0, 149.0712, 355.8719),
        (200.0, 400.0, 139.0537, 368.9769),
        (250.0, 380.0, 120.0000, 377.3751),
        (250.0, 480.0, 120.0000, 357.8003),
    ];
    let geometry = LegGeometry::default();
    for (lift_mm, drop_mm, lift_per_theta1, drop_per_theta2) in table {
        let case = format!("({lift_mm}, {drop_mm})");
        let (lift, drop) = (lift_mm / 1000.0, drop_mm / 1000.0);
        let pose = geometry.pose(lift, drop);
        let jac = geometry.jacobian(&pose, lift, drop);
        within(
            "dL1/dθ1",
            &case,
            1000.0 / jac.dtheta1_dlift,
            lift_per_theta1,
            5e-5,
            0.0,
        );
        within(
            "dL2/dθ2",
            &case,
            1000.0 / jac.dtheta2_ddrop,
            drop_per_theta2,
            5e-5,
            0.0,
        );
    }
}

/// The paper's γ′ (after eq 30, signs restored; MODEL.md §3.2), transcribed only to show the
/// singularity the model avoids.
fn paper_gamma_prime(geometry: &LegGeometry, lift: f64, drop: f64) -> f64 {
    let theta1 = geometry.pose(lift, drop).theta1;
    let (d, e, ac) = (geometry.side_cd(), geometry.rotary_arm_db, geometry.leg_ca);
    let k1 = d * d + 2.0 * d * e * theta1.sin() + e * e;
    let g1 = k1.sqrt();
    let g2 = 2.0 * d * (d + e * theta1.sin());
    let g3 = k1 + ac * ac - drop * drop;
    let cos1 = theta1.cos();
    let dalpha = -(e * cos1 / g1 - e * g2 * cos1 / (2.0 * g1.powi(3)))
        / (1.0 - g2 * g2 / (4.0 * d * d * g1 * g1)).sqrt();
    let dbeta = -(d * e * cos1 / (ac * g1) - d * e * g3 * cos1 / (2.0 * ac * g1.powi(3)))
        / (1.0 - g3 * g3 / (4.0 * ac * ac * g1 * g1)).sqrt();
    dbeta - dalpha
}

#[test]
fn gamma_prime_near_the_neutral_pose_of_10_4() {
    let geometry = LegGeometry::default();
    for (lift_mm, correct) in [(250.0, 0.393763), (249.99, 0.393760), (249.0, 0.393487)] {
        let (lift, drop) = (lift_mm / 1000.0, 0.38);
        let pose = geometry.pose(lift, drop);
        let ours = geometry.jacobian(&pose, lift, drop).dgamma_dtheta1;
        within("γ′", &format!("L1 = {lift_mm}"), ours, correct, 5e-7, 0.0);
        let paper = paper_gamma_prime(&geometry, lift, drop);
        if lift_mm == 250.0 {
            // 0/0 at θ1 = 90°: the paper's form collapses (≈ 9e-10 or NaN, depending on the
            // rounding of 1 − G2²/(4·LCD²·G1²)), ours does not.
            let collapsed = paper.is_nan() || paper.abs() < 1e-6;
            assert!(collapsed, "paper γ′ at 250 mm = {paper}");
        } else {
            within(
                "paper γ′",
                &format!("L1 = {lift_mm}"),
                paper,
                correct,
                5e-7,
                0.0,
            );
        }
    }
}

#[test]
fn printed_neutral_forces_of_4_4() {
    // §4.4: at the neutral pose with N = 1815 N, F1 = 4227 N and F2 = 3414 N.
    let geometry = LegGeometry::default();
    let pose = geometry.pose(0.25, 0.38);
    let (f1, f2) = cylinder_forces(
        &geometry,
        &LegInertia::MASSLESS,
        &pose,
        Vector2::new(0.25, 0.38),
        Vector2::zeros(),
        Vector2::zeros(),
        Vector2::new(0.0, -WHEEL_LOAD),
        Vector2::new(0.0, 9.81),
    );
    assert!(
        (f1 - 4227.0).abs() < 0.5 && (f2 - 3414.0).abs() < 0.5,
        "{f1} {f2}"
    );
}
