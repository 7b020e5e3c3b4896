//! The scalar type of physics that is also differentiated: `f64` for the simulation, a forward-
//! mode dual number ([`Dual64`], value and one directional derivative) for exact partial
//! derivatives (FMI 2.0 fmi2GetDirectionalDerivative, docs/fmi-shell.md "Partial derivatives").
//!
//! Code generic over [`Real`] and instantiated with `f64` is the same code as before it was made
//! generic: every operation of `f64` here is the `f64` operation itself (`T::from(c)` is the
//! identity, `DualNum::sqrt` is `f64::sqrt`), so the simulation's results stay bit for bit and
//! its machine code does not grow. Parameters (geometry, inertia) stay `f64`: the model is
//! differentiated with respect to its states and inputs only.
//!
//! Why num-dual: a maintained crate whose dual numbers implement the std operators and the
//! elementary functions with their exact derivatives (sqrt, acos, atan2, sin_cos, ...), which is
//! all nalgebra's fixed-size arithmetic needs; it is used without its `nalgebra` feature (that
//! feature targets a newer nalgebra than the workspace's and is not needed: it only adds
//! `RealField` for dual numbers).

pub use num_dual::{Dual64, DualNum};

/// A scalar of the generic physics: `f64` or [`Dual64`].
pub trait Real: DualNum<Primitive = f64> + Copy + nalgebra::Scalar {
    /// Whether the value (and, for a dual number, its derivative) is finite.
    fn is_all_finite(self) -> bool;
    /// The value, without its derivative.
    fn value(self) -> f64;
    /// Whether value and derivative are both 0 (a dual number's `==` compares values only).
    fn is_exact_zero(self) -> bool;
}

impl Real for f64 {
    #[inline(always)]
    fn is_all_finite(self) -> bool {
        self.is_finite()
    }
    #[inline(always)]
    fn value(self) -> f64 {
        self
    }
    #[inline(always)]
    fn is_exact_zero(self) -> bool {
        self == 0.0
    }
}

impl Real for Dual64 {
    #[inline]
    fn is_all_finite(self) -> bool {
        self.re.is_finite() && self.eps.is_finite()
    }
    #[inline]
    fn value(self) -> f64 {
        self.re
    }
    #[inline]
    fn is_exact_zero(self) -> bool {
        self.re == 0.0 && self.eps == 0.0
    }
}

/// `value` with the derivative `derivative` (the seed of one direction).
pub fn seeded(value: f64, derivative: f64) -> Dual64 {
    Dual64::new(value, derivative)
}

/// The constant `value` in `T` (the identity for `f64`).
#[inline(always)]
pub fn constant<T: Real>(value: f64) -> T {
    T::from(value)
}

/// A vector of constants in `T`.
#[inline(always)]
pub fn constant_vector<T: Real>(value: nalgebra::Vector2<f64>) -> nalgebra::Vector2<T> {
    nalgebra::Vector2::new(T::from(value.x), T::from(value.y))
}

/// Operations of the generic chassis physics whose `f64` form must stay the exact `f64` call
/// of the code before it was generic (nalgebra's `norm` sums with its own accumulation order,
/// `f64::max` has its own NaN rule): the `f64` impl calls those, the dual impl computes the
/// same value with its derivative.
pub trait Spatial: Real {
    /// The Euclidean norm of a 3-vector.
    fn norm3(v: &nalgebra::Vector3<Self>) -> Self;
    /// The Euclidean norm of a 2-vector.
    fn norm2(v: &nalgebra::Vector2<Self>) -> Self;
    /// `self.max(other)` (`f64::max`: a NaN operand gives the other).
    fn maximum(self, other: Self) -> Self;
    /// `self.min(other)`.
    fn minimum(self, other: Self) -> Self;
    /// `self.clamp(low, high)`.
    fn clamped(self, low: f64, high: f64) -> Self;
    /// The rotation matrix of a unit quaternion.
    fn rotation_matrix(q: &nalgebra::UnitQuaternion<Self>) -> nalgebra::Matrix3<Self>;
}

impl Spatial for f64 {
    #[inline(always)]
    fn norm3(v: &nalgebra::Vector3<f64>) -> f64 {
        v.norm()
    }
    #[inline(always)]
    fn norm2(v: &nalgebra::Vector2<f64>) -> f64 {
        v.norm()
    }
    #[inline(always)]
    fn maximum(self, other: f64) -> f64 {
        self.max(other)
    }
    #[inline(always)]
    fn minimum(self, other: f64) -> f64 {
        self.min(other)
    }
    #[inline(always)]
    fn clamped(self, low: f64, high: f64) -> f64 {
        self.clamp(low, high)
    }
    #[inline(always)]
    fn rotation_matrix(q: &nalgebra::UnitQuaternion<f64>) -> nalgebra::Matrix3<f64> {
        q.to_rotation_matrix().into_inner()
    }
}

impl Spatial for Dual64 {
    fn norm3(v: &nalgebra::Vector3<Dual64>) -> Dual64 {
        (v.x * v.x + v.y * v.y + v.z * v.z).sqrt()
    }
    fn norm2(v: &nalgebra::Vector2<Dual64>) -> Dual64 {
        (v.x * v.x + v.y * v.y).sqrt()
    }
    fn maximum(self, other: Dual64) -> Dual64 {
        if self.re.max(other.re) == self.re && !self.re.is_nan() {
            self
        } else {
            other
        }
    }
    fn minimum(self, other: Dual64) -> Dual64 {
        if self.re.min(other.re) == self.re && !self.re.is_nan() {
            self
        } else {
            other
        }
    }
    fn clamped(self, low: f64, high: f64) -> Dual64 {
        if self.re < low {
            Dual64::from(low)
        } else if self.re > high {
            Dual64::from(high)
        } else {
            self
        }
    }
    /// R(q) for the unit quaternion q = (w, x, y, z) (the formula of the rotation a unit
    /// quaternion represents; its derivative along the unit sphere).
    fn rotation_matrix(q: &nalgebra::UnitQuaternion<Dual64>) -> nalgebra::Matrix3<Dual64> {
        let c = &q.as_ref().coords;
        let (w, x, y, z) = (c.w, c.x, c.y, c.z);
        let two = 2.0;
        nalgebra::Matrix3::new(
            w * w + x * x - y * y - z * z,
            (x * y - w * z) * two,
            (x * z + w * y) * two,
            (x * y + w * z) * two,
            w * w - x * x + y * y - z * z,
            (y * z - w * x) * two,
            (x * z - w * y) * two,
            (y * z + w * x) * two,
            w * w - x * x - y * y + z * z,
        )
    }
}
