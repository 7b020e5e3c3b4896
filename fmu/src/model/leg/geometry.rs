//! Geometry of the luffing wheel-leg (MODEL.md §1, Table 1), in SI units (m, rad).
//!
//! The leg frame (MODEL.md §1.3): origin O, +X along O→D, C on the +Y side of OD. With the paper's
//! ∠DOC = 90° +Y points along O→C, which is physically *down* (A1).

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::model::scalar::Real;

/// The admissible length range of one hydraulic cylinder (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stroke {
    pub min: f64,
    pub max: f64,
}

impl Stroke {
    pub const fn new(min: f64, max: f64) -> Self {
        Self { min, max }
    }

    /// Whether `length` lies in `[min, max]` (false for NaN).
    pub fn contains(&self, length: f64) -> bool {
        length >= self.min && length <= self.max
    }

    /// `length` limited to `[min, max]` (NaN stays NaN).
    pub fn clamp(&self, length: f64) -> f64 {
        if length < self.min {
            self.min
        } else if length > self.max {
            self.max
        } else {
            length
        }
    }

    /// `max − min`.
    pub fn span(&self) -> f64 {
        self.max - self.min
    }
}

/// The mechanism's dimensions (MODEL.md Table 1, SI).
///
/// Points (MODEL.md §1.2): fixed structure O, D, C; rotary structure B, D, E turning about D; leg
/// C–A–F turning about C; lifting cylinder O–E (length L1), dropping cylinder B–A (length L2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LegGeometry {
    /// L_OD: fixed-structure side O–D (m).
    pub fixed_side_od: f64,
    /// L_DE: rotary-structure arm D–E, where the lifting cylinder attaches (m).
    pub rotary_arm_de: f64,
    /// L_DB: rotary-structure arm D–B, where the dropping cylinder attaches (m).
    pub rotary_arm_db: f64,
    /// L_CA: leg, pivot C to the dropping-cylinder eye A (m).
    pub leg_ca: f64,
    /// L_CF: leg, pivot C to the wheel centre F (m).
    pub leg_cf: f64,
    /// ∠DOC of the fixed triangle (rad).
    pub angle_doc: f64,
    /// ∠ODC of the fixed triangle (rad).
    pub angle_odc: f64,
    /// ∠BDE, the included angle of the rotary structure (rad).
    pub angle_bde: f64,
    /// Stroke of the lifting cylinder O–E (L1).
    pub lift_stroke: Stroke,
    /// Stroke of the dropping cylinder B–A (L2).
    pub drop_stroke: Stroke,
}

impl Default for LegGeometry {
    /// MODEL.md Table 1 in SI.
    fn default() -> Self {
        Self {
            fixed_side_od: 0.200,
            rotary_arm_de: 0.150,
            rotary_arm_db: 0.150,
            leg_ca: 0.500,
            leg_cf: 0.750,
            angle_doc: 90f64.to_radians(),
            angle_odc: 30f64.to_radians(),
            angle_bde: 60f64.to_radians(),
            lift_stroke: Stroke::new(0.150, 0.250),
            drop_stroke: Stroke::new(0.320, 0.480),
        }
    }
}

impl LegGeometry {
    /// ∠OCD = π − ∠DOC − ∠ODC (rad).
    pub fn angle_ocd(&self) -> f64 {
        std::f64::consts::PI - self.angle_doc - self.angle_odc
    }

    /// L_OC by the law of sines in triangle ODC (MODEL.md §1.1: 200/√3 mm for Table 1).
    pub fn side_oc(&self) -> f64 {
        self.fixed_side_od * self.angle_odc.sin() / self.angle_ocd().sin()
    }

    /// L_CD by the law of sines in triangle ODC (MODEL.md §1.1: 400/√3 mm for Table 1).
    pub fn side_cd(&self) -> f64 {
        self.fixed_side_od * self.angle_doc.sin() / self.angle_ocd().sin()
    }

    /// Point D = (L_OD, 0).
    pub fn point_d(&self) -> Vector2<f64> {
        Vector2::new(self.fixed_side_od, 0.0)
    }

    /// Point C = L_OC·(cos∠DOC, sin∠DOC); (0, L_OC) for Table 1.
    pub fn point_c(&self) -> Vector2<f64> {
        let (sin, cos) = self.angle_doc.sin_cos();
        self.side_oc() * Vector2::new(cos, sin)
    }

    /// Polar angle of C→D in the leg frame (−π/6 for Table 1): φ = γ + this (MODEL.md §2.2).
    pub fn direction_cd(&self) -> f64 {
        let cd = self.point_d() - self.point_c();
        cd.y.atan2(cd.x)
    }

    /// Checks that every dimension is finite and meaningful and that the mechanism can be assembled
    /// without a singular configuration over the whole stroke box. The error names the bad field.
    pub fn validate(&self) -> Result<(), String> {
        let lengths = [
            ("fixed_side_od", self.fixed_side_od),
            ("rotary_arm_de", self.rotary_arm_de),
            ("rotary_arm_db", self.rotary_arm_db),
            ("leg_ca", self.leg_ca),
            ("leg_cf", self.leg_cf),
        ];
        for (name, value) in lengths {
            if !(value.is_finite() && value > 0.0) {
                return Err(format!("{name} = {value} m must be finite and positive"));
            }
        }
        let pi = std::f64::consts::PI;
        let angles = [
            ("angle_doc", self.angle_doc),
            ("angle_odc", self.angle_odc),
            ("angle_bde", self.angle_bde),
        ];
        for (name, value) in angles {
            if !(value.is_finite() && value > 0.0 && value < pi) {
                return Err(format!(
                    "{name} = {value} rad must lie strictly between 0 and π"
                ));
            }
        }
        if self.angle_ocd() <= 0.0 {
            return Err(format!(
                "angle_doc + angle_odc = {} rad must be less than π (triangle ODC)",
                self.angle_doc + self.angle_odc
            ));
        }
        self.validate_lift_stroke()?;
        self.validate_drop_stroke()
    }

    fn validate_stroke_numbers(name: &str, stroke: &Stroke) -> Result<(), String> {
        if !(stroke.min.is_finite() && stroke.max.is_finite() && stroke.min > 0.0) {
            return Err(format!(
                "{name} [{}, {}] m must be finite and positive",
                stroke.min, stroke.max
            ));
        }
        if stroke.min >= stroke.max {
            return Err(format!(
                "{name}: min {} m must be less than max {} m",
                stroke.min, stroke.max
            ));
        }
        Ok(())
    }

    /// Triangle O-D-E must stay non-degenerate: |L_OD − L_DE| < L1 < L_OD + L_DE.
    fn validate_lift_stroke(&self) -> Result<(), String> {
        Self::validate_stroke_numbers("lift_stroke", &self.lift_stroke)?;
        let low = (self.fixed_side_od - self.rotary_arm_de).abs();
        let high = self.fixed_side_od + self.rotary_arm_de;
        if self.lift_stroke.min <= low || self.lift_stroke.max >= high {
            return Err(format!(
                "lift_stroke [{}, {}] m must lie strictly inside ({low}, {high}) m (triangle ODE)",
                self.lift_stroke.min, self.lift_stroke.max
            ));
        }
        Ok(())
    }

    /// Triangle B-C-A must stay non-degenerate for every L_BC the lift stroke produces:
    /// |L_BC − L_CA| < L2 < L_BC + L_CA; and B must never reach C.
    fn validate_drop_stroke(&self) -> Result<(), String> {
        Self::validate_stroke_numbers("drop_stroke", &self.drop_stroke)?;
        let (lbc_min, lbc_max) = self.lbc_range();
        if lbc_min <= 0.0 {
            return Err("angle_bde / rotary_arm_db: point B reaches pivot C".to_owned());
        }
        // The bounds of |L_BC − L_CA| over [lbc_min, lbc_max] and of L_BC + L_CA.
        let worst_low = (lbc_min - self.leg_ca)
            .abs()
            .max((lbc_max - self.leg_ca).abs());
        let worst_high = lbc_min + self.leg_ca;
        if self.drop_stroke.min <= worst_low || self.drop_stroke.max >= worst_high {
            return Err(format!(
                "drop_stroke [{}, {}] m must lie strictly inside ({worst_low}, {worst_high}) m \
                 (triangle BCA over the lift stroke)",
                self.drop_stroke.min, self.drop_stroke.max
            ));
        }
        Ok(())
    }

    /// Angle of the lifting cylinder's triangle, θ1 = ∠ODE, for a lift length (MODEL.md eq 1).
    pub(crate) fn theta1_for_lift(&self, lift_length: f64) -> f64 {
        let od = self.fixed_side_od;
        let de = self.rotary_arm_de;
        let cosine = (od * od + de * de - lift_length * lift_length) / (2.0 * od * de);
        clamped_acos(cosine)
    }

    /// The range of L_BC = |B − C| while θ1 sweeps the lift stroke. B moves on a circle about D,
    /// so the extremes are at the stroke ends or where B, D, C are collinear.
    pub(crate) fn lbc_range(&self) -> (f64, f64) {
        let theta_a = self.theta1_for_lift(self.lift_stroke.min);
        let theta_b = self.theta1_for_lift(self.lift_stroke.max);
        let (low, high) = (theta_a.min(theta_b), theta_a.max(theta_b));
        let lbc = |theta1: f64| (self.point_b(theta1) - self.point_c()).norm();
        let mut range = (lbc(low).min(lbc(high)), lbc(low).max(lbc(high)));
        // B − D = −L_DB·(cos ψ, sin ψ) with ψ = θ1 + ∠BDE; aligned with ±(C − D).
        let dc = self.point_c() - self.point_d();
        let toward = (-dc.y).atan2(-dc.x) - self.angle_bde;
        let two_pi = 2.0 * std::f64::consts::PI;
        for aligned in [toward, toward + std::f64::consts::PI] {
            let shift = ((low - aligned) / two_pi).ceil();
            let candidate = aligned + shift * two_pi;
            if candidate <= high {
                let value = lbc(candidate);
                range = (range.0.min(value), range.1.max(value));
            }
        }
        range
    }

    /// E = D − L_DE·(cos θ1, sin θ1) (MODEL.md §1.4).
    pub(crate) fn point_e(&self, theta1: f64) -> Vector2<f64> {
        let (sin, cos) = theta1.sin_cos();
        self.point_d() - self.rotary_arm_de * Vector2::new(cos, sin)
    }

    /// B = D − L_DB·(cos(θ1 + ∠BDE), sin(θ1 + ∠BDE)) (MODEL.md §1.4).
    pub(crate) fn point_b(&self, theta1: f64) -> Vector2<f64> {
        let (sin, cos) = (theta1 + self.angle_bde).sin_cos();
        self.point_d() - self.rotary_arm_db * Vector2::new(cos, sin)
    }
}

/// Tolerance of the arccos clamps (MODEL.md §2.2): the argument is kept inside
/// [−1 + 1e-12, 1 − 1e-12] so that the sines in the Jacobians never vanish.
pub const ACOS_CLAMP: f64 = 1e-12;

/// arccos of a cosine clamped to [−1 + [`ACOS_CLAMP`], 1 − [`ACOS_CLAMP`]] (NaN stays NaN).
/// Generic over the scalar (a clamped cosine is a constant: its derivative is 0).
pub(crate) fn clamped_acos<T: Real>(cosine: T) -> T {
    let limit = 1.0 - ACOS_CLAMP;
    let clamped = if cosine > limit {
        T::from(limit)
    } else if cosine < -limit {
        T::from(-limit)
    } else {
        cosine
    };
    clamped.acos()
}

/// cross(a, b) = a.x·b.y − a.y·b.x.
pub(crate) fn cross<T: Real>(a: &Vector2<T>, b: &Vector2<T>) -> T {
    a.x * b.y - a.y * b.x
}

/// The unit vector (cos angle, sin angle).
pub(crate) fn unit(angle: f64) -> Vector2<f64> {
    let (sin, cos) = angle.sin_cos();
    Vector2::new(cos, sin)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_sides_match_model_md() {
        let geometry = LegGeometry::default();
        // MODEL.md §1.1: 200/√3 and 400/√3 mm.
        assert!((geometry.side_oc() * 1000.0 - 115.470053837925).abs() < 1e-9);
        assert!((geometry.side_cd() * 1000.0 - 230.940107675850).abs() < 1e-9);
        assert!((geometry.angle_ocd().to_degrees() - 60.0).abs() < 1e-12);
        assert!((geometry.direction_cd().to_degrees() + 30.0).abs() < 1e-12);
        let c = geometry.point_c();
        assert!(c.x.abs() < 1e-16 && (c.y - geometry.side_oc()).abs() < 1e-16);
        assert!(((geometry.point_d() - c).norm() - geometry.side_cd()).abs() < 1e-15);
    }

    #[test]
    fn derived_sides_follow_other_angles() {
        let geometry = LegGeometry {
            angle_odc: 40f64.to_radians(),
            ..LegGeometry::default()
        };
        // Right angle at O: OC = OD·tan∠ODC, CD = OD/cos∠ODC.
        assert!((geometry.side_oc() - 0.2 * 40f64.to_radians().tan()).abs() < 1e-15);
        assert!((geometry.side_cd() - 0.2 / 40f64.to_radians().cos()).abs() < 1e-15);
    }

    #[test]
    fn default_is_valid() {
        assert_eq!(LegGeometry::default().validate(), Ok(()));
    }

    #[test]
    fn lbc_range_matches_model_md() {
        // L_BC is 357.03 mm at L1 = 150 and 380.94 mm at L1 = 250 (MODEL.md §10.1).
        let (low, high) = LegGeometry::default().lbc_range();
        assert!((low * 1000.0 - 357.0337677065932).abs() < 1e-9);
        assert!((high * 1000.0 - 380.9401076758503).abs() < 1e-9);
    }

    #[test]
    fn validate_names_the_bad_field() {
        type Spoil = fn(&mut LegGeometry);
        let cases: [(&str, Spoil); 10] = [
            ("fixed_side_od", |g| g.fixed_side_od = -0.2),
            ("rotary_arm_de", |g| g.rotary_arm_de = f64::NAN),
            ("rotary_arm_db", |g| g.rotary_arm_db = 0.0),
            ("leg_ca", |g| g.leg_ca = f64::INFINITY),
            ("leg_cf", |g| g.leg_cf = -0.75),
            ("angle_doc", |g| g.angle_doc = 4.0),
            ("angle_bde", |g| g.angle_bde = 0.0),
            ("lift_stroke", |g| g.lift_stroke.max = 0.36),
            ("lift_stroke", |g| g.lift_stroke.min = 0.3),
            ("drop_stroke", |g| g.drop_stroke.max = 0.9),
        ];
        for (field, spoil) in cases {
            let mut geometry = LegGeometry::default();
            spoil(&mut geometry);
            let message = geometry.validate().err().unwrap_or_default();
            assert!(message.contains(field), "{field}: {message}");
        }
        let geometry = LegGeometry {
            angle_odc: 1.6,
            ..LegGeometry::default()
        };
        let message = geometry.validate().err().unwrap_or_default();
        assert!(message.contains("angle_odc"), "{message}");
    }

    #[test]
    fn stroke_contains_and_clamps() {
        let stroke = Stroke::new(0.15, 0.25);
        assert!(stroke.contains(0.15) && stroke.contains(0.25) && stroke.contains(0.2));
        assert!(!stroke.contains(0.1499) && !stroke.contains(0.2501) && !stroke.contains(f64::NAN));
        assert_eq!(stroke.clamp(0.1), 0.15);
        assert_eq!(stroke.clamp(0.3), 0.25);
        assert_eq!(stroke.clamp(0.2), 0.2);
        assert!((stroke.span() - 0.1).abs() < 1e-15);
    }
}
