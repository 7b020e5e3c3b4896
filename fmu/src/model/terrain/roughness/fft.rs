//! A radix-2 complex FFT that gives the same bits on every platform.
//!
//! The rough ground is synthesized by one inverse 2-D DFT. FFT libraries pick SIMD kernels by
//! CPU and compute their twiddle factors with the platform's `sin`/`cos`, so their last bits
//! differ between x86-64 and aarch64; here every operation is an IEEE 754 +, −, ×, ÷ or √ in a
//! fixed order (Rust never contracts a·b + c into a fused multiply-add), and the twiddle factors
//! come from the half-angle formulas, so the result is bit-identical everywhere.

/// A complex number (re, im).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Complex {
    pub re: f64,
    pub im: f64,
}

impl Complex {
    pub fn new(re: f64, im: f64) -> Self {
        Self { re, im }
    }

    fn times(self, other: Complex) -> Complex {
        Complex::new(
            self.re * other.re - self.im * other.im,
            self.re * other.im + self.im * other.re,
        )
    }
}

/// The direction of a transform: X_k = Σ x_j e^{∓2πi jk/n}.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Direction {
    /// e^{−2πi jk/n} (analysis; used by the tests' Welch estimator).
    #[cfg_attr(not(test), allow(dead_code))]
    Forward,
    /// e^{+2πi jk/n}, without the 1/n factor (synthesis).
    Inverse,
}

/// The transform of one length n = 2^m.
#[derive(Debug, Clone)]
pub(crate) struct Fft {
    /// e^{+2πi k/n} for k in [0, n/2).
    twiddles: Vec<Complex>,
    len: usize,
}

impl Fft {
    /// The transform of length `len`, or `None` unless `len` is a power of two.
    pub fn new(len: usize) -> Option<Fft> {
        if !len.is_power_of_two() {
            return None;
        }
        let bits = len.trailing_zeros() as usize;
        // unit_roots[b] = e^{2πi 2^b / n}: e^{iπ} = −1 for the top bit, e^{iπ/2} = i below it,
        // then down by halving the angle: cos(θ/2) = √((1 + cos θ)/2), sin(θ/2) = sin θ / (2 cos(θ/2)).
        let mut unit_roots = Vec::with_capacity(bits);
        let mut previous = Complex::new(-1.0, 0.0);
        for b in (0..bits).rev() {
            let root = if b + 1 == bits {
                Complex::new(-1.0, 0.0)
            } else if b + 2 == bits {
                Complex::new(0.0, 1.0)
            } else {
                let half_cos = ((1.0 + previous.re) / 2.0).sqrt();
                Complex::new(half_cos, previous.im / (2.0 * half_cos))
            };
            unit_roots.push(root);
            previous = root;
        }
        unit_roots.reverse();
        // e^{2πik/n} as the product of the roots of k's set bits, lowest bit first.
        let twiddles = (0..len / 2)
            .map(|k| {
                unit_roots
                    .iter()
                    .enumerate()
                    .filter(|(b, _)| k >> b & 1 == 1)
                    .fold(Complex::new(1.0, 0.0), |w, (_, r)| w.times(*r))
            })
            .collect();
        Some(Fft { twiddles, len })
    }

    #[cfg_attr(not(test), allow(dead_code))]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Transforms `data` (of this transform's length) in place; other lengths are left alone.
    pub fn transform(&self, data: &mut [Complex], direction: Direction) {
        if data.len() != self.len || self.len < 2 {
            return;
        }
        let n = self.len;
        let bits = n.trailing_zeros();
        for i in 0..n {
            let j = i.reverse_bits() >> (usize::BITS - bits);
            if j > i {
                data.swap(i, j);
            }
        }
        let mut span = 2;
        while span <= n {
            let stride = n / span;
            for block in data.chunks_exact_mut(span) {
                let (low, high) = block.split_at_mut(span / 2);
                for ((a, b), w) in low
                    .iter_mut()
                    .zip(high.iter_mut())
                    .zip(self.twiddles.iter().step_by(stride))
                {
                    let w = match direction {
                        Direction::Inverse => *w,
                        Direction::Forward => Complex::new(w.re, -w.im),
                    };
                    let product = b.times(w);
                    let top = *a;
                    *a = Complex::new(top.re + product.re, top.im + product.im);
                    *b = Complex::new(top.re - product.re, top.im - product.im);
                }
            }
            span *= 2;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn direct_dft(data: &[Complex], sign: f64) -> Vec<Complex> {
        let n = data.len();
        (0..n)
            .map(|k| {
                data.iter()
                    .enumerate()
                    .fold(Complex::default(), |sum, (j, x)| {
                        let angle = sign * 2.0 * std::f64::consts::PI * (j * k) as f64 / n as f64;
                        let w = Complex::new(angle.cos(), angle.sin());
                        let p = x.times(w);
                        Complex::new(sum.re + p.re, sum.im + p.im)
                    })
            })
            .collect()
    }

    #[test]
    fn twiddles_are_the_roots_of_unity() {
        let fft = Fft::new(1024).unwrap();
        for (k, w) in fft.twiddles.iter().enumerate() {
            let angle = 2.0 * std::f64::consts::PI * k as f64 / 1024.0;
            assert!((w.re - angle.cos()).abs() < 1e-14, "k = {k}");
            assert!((w.im - angle.sin()).abs() < 1e-14, "k = {k}");
        }
        assert_eq!(fft.twiddles[256], Complex::new(0.0, 1.0));
    }

    #[test]
    fn matches_the_direct_dft_both_ways() {
        for n in [1usize, 2, 4, 8, 64] {
            let data: Vec<Complex> = (0..n)
                .map(|i| Complex::new((i as f64 * 0.37).sin(), (i as f64 * 1.3).cos() * 0.5))
                .collect();
            let fft = Fft::new(n).unwrap();
            for (direction, sign) in [(Direction::Forward, -1.0), (Direction::Inverse, 1.0)] {
                let mut fast = data.clone();
                fft.transform(&mut fast, direction);
                for (a, b) in fast.iter().zip(direct_dft(&data, sign)) {
                    assert!(
                        (a.re - b.re).abs() < 1e-12 && (a.im - b.im).abs() < 1e-12,
                        "n = {n}"
                    );
                }
            }
        }
        assert!(Fft::new(12).is_none());
        assert!(Fft::new(0).is_none());
    }
}
