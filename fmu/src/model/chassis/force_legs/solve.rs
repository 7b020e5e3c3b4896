//! The linear solves of the force-driven legs in the scalar of the evaluation: the symmetric
//! positive definite 8×8 system of the vehicle with the leg bodies eliminated, and the legs'
//! 2×2 (∂L/∂q)ᵀ·F = Q for the holding forces.
//!
//! `f64` calls nalgebra as the simulation always did (its Cholesky factorization, its 2×2
//! inverse). Nalgebra's factorizations need `ComplexField`, which num-dual's `Dual64` has only
//! through its `nalgebra` feature, built for another nalgebra release than ours, so the dual
//! solve is the exact derivative of the `f64` one instead: with M = A + ε·B, r = a + ε·b and
//! x = x₀ + ε·x₁ (ε² = 0: A·x₀ = a and A·x₁ + B·x₀ = b), x₀ = A⁻¹·a and x₁ = A⁻¹·(b − B·x₀),
//! both with nalgebra's one factor of A (its Cholesky reads A's lower triangle; B is symmetric
//! as A is, up to rounding). No hand-written factorization, and the value part is the `f64`
//! solution bit for bit.

use nalgebra::{Matrix2, SMatrix, SVector, Vector2};

use crate::model::scalar::{Dual64, Spatial};

/// The scalars the force-driven legs are evaluated in.
pub(crate) trait ForceLegScalar: Spatial {
    /// x with M·x = r for a symmetric M; `None` when M is not positive definite.
    fn solve_positive_definite<const N: usize>(
        matrix: SMatrix<Self, N, N>,
        right: &SVector<Self, N>,
    ) -> Option<SVector<Self, N>>;
    /// x with Aᵀ·x = b; `None` when A is singular.
    fn solve_transposed(matrix: &Matrix2<Self>, right: &Vector2<Self>) -> Option<Vector2<Self>>;
}

impl ForceLegScalar for f64 {
    #[inline(always)]
    fn solve_positive_definite<const N: usize>(
        matrix: SMatrix<f64, N, N>,
        right: &SVector<f64, N>,
    ) -> Option<SVector<f64, N>> {
        Some(matrix.cholesky()?.solve(right))
    }
    #[inline(always)]
    fn solve_transposed(matrix: &Matrix2<f64>, right: &Vector2<f64>) -> Option<Vector2<f64>> {
        Some(matrix.transpose().try_inverse()? * right)
    }
}

/// The dual vector with values `value` and derivatives `derivative`.
fn joined<const N: usize>(
    value: &SVector<f64, N>,
    derivative: &SVector<f64, N>,
) -> SVector<Dual64, N> {
    value.zip_map(derivative, Dual64::new)
}

impl ForceLegScalar for Dual64 {
    fn solve_positive_definite<const N: usize>(
        matrix: SMatrix<Dual64, N, N>,
        right: &SVector<Dual64, N>,
    ) -> Option<SVector<Dual64, N>> {
        let factor = matrix.map(|m| m.re).cholesky()?;
        let value = factor.solve(&right.map(|r| r.re));
        let derivative = factor.solve(&(right.map(|r| r.eps) - matrix.map(|m| m.eps) * value));
        Some(joined(&value, &derivative))
    }
    fn solve_transposed(
        matrix: &Matrix2<Dual64>,
        right: &Vector2<Dual64>,
    ) -> Option<Vector2<Dual64>> {
        let transposed = matrix.transpose();
        let inverse = transposed.map(|m| m.re).try_inverse()?;
        let value = inverse * right.map(|r| r.re);
        let derivative = inverse * (right.map(|r| r.eps) - transposed.map(|m| m.eps) * value);
        Some(joined(&value, &derivative))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// M(t) = A + t·B (A positive definite, B symmetric), r(t) = a + t·b.
    fn system() -> (
        SMatrix<f64, 8, 8>,
        SMatrix<f64, 8, 8>,
        SVector<f64, 8>,
        SVector<f64, 8>,
    ) {
        let g = SMatrix::<f64, 8, 8>::from_fn(|i, j| ((i * 7 + j * 3) % 11) as f64 / 5.0 - 1.0);
        let a = g * g.transpose() + SMatrix::<f64, 8, 8>::identity() * 2.0;
        let h = SMatrix::<f64, 8, 8>::from_fn(|i, j| ((i * 5 + j * 2) % 7) as f64 / 3.0 - 1.0);
        let b = h + h.transpose();
        let r = SVector::<f64, 8>::from_fn(|i, _| i as f64 - 3.5);
        let s = SVector::<f64, 8>::from_fn(|i, _| (i * i) as f64 / 10.0);
        (a, b, r, s)
    }

    #[test]
    fn the_dual_solve_is_the_f64_solve_and_its_derivative() {
        let (a, b, r, s) = system();
        let dual_matrix = a.zip_map(&b, Dual64::new);
        let dual_right = r.zip_map(&s, Dual64::new);
        let dual = Dual64::solve_positive_definite(dual_matrix, &dual_right)
            .unwrap_or_else(|| panic!("positive definite"));
        let plain = f64::solve_positive_definite(a, &r).unwrap_or_else(|| panic!("pd"));
        assert_eq!(dual.map(|x| x.re), plain, "the value is the f64 solution");
        let at = |t: f64| {
            f64::solve_positive_definite(a + b * t, &(r + s * t)).unwrap_or_else(|| panic!("pd"))
        };
        let h = 1e-5;
        let central = (at(h) - at(-h)) / (2.0 * h);
        let derivative = dual.map(|x| x.eps);
        assert!(
            (derivative - central).amax() <= 1e-8 * central.amax().max(1.0),
            "{derivative} vs {central}"
        );
        // A matrix that is not positive definite is refused in both.
        let indefinite = dual_matrix - SMatrix::<Dual64, 8, 8>::identity() * Dual64::from(1e3);
        assert!(Dual64::solve_positive_definite(indefinite, &dual_right).is_none());
    }

    #[test]
    fn the_dual_transposed_solve_is_the_f64_solve_and_its_derivative() {
        let a = Matrix2::new(0.9, 0.0, -0.4, 1.3);
        let b = Matrix2::new(0.2, 0.0, 0.7, -0.5);
        let (r, s) = (Vector2::new(1200.0, -300.0), Vector2::new(40.0, 25.0));
        let dual =
            Dual64::solve_transposed(&a.zip_map(&b, Dual64::new), &r.zip_map(&s, Dual64::new))
                .unwrap_or_else(|| panic!("regular"));
        let at = |t: f64| {
            f64::solve_transposed(&(a + b * t), &(r + s * t)).unwrap_or_else(|| panic!("regular"))
        };
        assert_eq!(dual.map(|x| x.re), at(0.0));
        let h = 1e-5;
        let central = (at(h) - at(-h)) / (2.0 * h);
        assert!((dual.map(|x| x.eps) - central).amax() <= 1e-7 * central.amax());
        assert!(f64::solve_transposed(&Matrix2::zeros(), &r).is_none());
    }
}
