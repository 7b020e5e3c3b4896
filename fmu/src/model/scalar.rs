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
