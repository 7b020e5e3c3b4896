//! Random rough ground after ISO 8608 as a 2-D isotropic height field (issue 13).
//!
//! ISO 8608:2016 classifies road and terrain profiles by the one-sided displacement PSD of a
//! longitudinal section, Gd(n) = Gd(n0)·(n/n0)^−w with n0 = 0.1 cycle/m and waviness w = 2; the
//! classes A … H have Gd(n0) = 16·10⁻⁶ · 4^(k−1) m³ (the geometric mean of each class's band,
//! 16, 64, 256, 1024, 4096, 16 384, 65 536, 262 144 ·10⁻⁶ m³).
//!
//! **The surface.** A vehicle's left and right tyres run on sections of one surface, so the
//! surface is generated in 2-D with an isotropic spectrum whose sections have the ISO PSD. For a
//! two-sided 2-D PSD S₂(ρ) = K·ρ⁻³ (ρ the magnitude of the wave vector, cycle/m), a section along
//! x has the two-sided PSD ∫ S₂(√(n² + m²)) dm = 2K/n², so Gd(n)/2 = 2K/n² gives
//! K = Gd(n0)·n0²/4. Between two parallel sections a distance b apart the coherence is then
//! γ(n) = u·K₁(u), u = 2πnb (K₁ the modified Bessel function), the classical result for an
//! isotropic w = 2 surface.
//!
//! **Synthesis.** One inverse 2-D DFT of a Hermitian spectrum with the amplitude |X| = √S₂·Δn of
//! every wave vector and a random phase (the "random phase" spectral representation; the
//! spectrum of every realization is exactly the target, only the phases are random), on a square
//! periodic patch of [`RoughGround::NODES_PER_SIDE`]² nodes [`RoughGround::SPACING`] apart
//! ([`RoughGround::PATCH_LENGTH`] = 128 m). The spectrum is kept in the annulus
//! [`LOWEST_FREQUENCY`] ≤ ρ < [`HIGHEST_FREQUENCY`]: the upper limit is the grid's Nyquist
//! frequency (4 cycle/m, wavelengths ≥ 0.25 m, beyond ISO 8608's 2.83 cycle/m), the lower one
//! (0.04 cycle/m, 25 m waves) keeps the variance finite (the ρ⁻³ spectrum diverges at 0): sections
//! have the ISO PSD exactly for n ≥ 0.04 cycle/m and a flattening PSD below, where a 4-m chassis
//! only follows the ground quasi-statically.
//!
//! **Beyond the patch** the surface repeats: it tiles the plane seamlessly (the DFT is periodic),
//! with period 128 m along x and y. **Between nodes** it is interpolated bicubically (C¹, see
//! `bicubic.rs`). **Determinism:** phases from SplitMix64 seeded by the seed, phasors without a
//! transcendental function, a radix-2 FFT with half-angle twiddles: only correctly rounded IEEE
//! operations in a fixed order, so the same seed gives the same surface bit for bit on every
//! platform. **Memory:** the heights are stored as f32 (4 MiB for every class but `None`, which
//! holds nothing); generation briefly needs a 16 MiB complex work array.

mod fft;
mod splitmix;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod welch;

use super::bicubic::{Edges, GridView};
use super::field::{HeightField, SurfaceSample};
use super::fingerprint::Fingerprint;
use fft::{Complex, Direction, Fft};
use serde::{Deserialize, Serialize};
pub(crate) use splitmix::SplitMix64;

/// ISO 8608's reference spatial frequency n0 (cycle/m).
pub const REFERENCE_SPATIAL_FREQUENCY: f64 = 0.1;
/// ISO 8608's waviness w of the displacement PSD (the generated spectrum has exactly this one).
pub const WAVINESS: f64 = 2.0;
/// The lowest spatial frequency (magnitude of the wave vector) the surface contains (cycle/m).
pub const LOWEST_FREQUENCY: f64 = 0.04;
/// The highest spatial frequency the surface contains (cycle/m): the grid's Nyquist frequency.
pub const HIGHEST_FREQUENCY: f64 = 0.5 / RoughGround::SPACING;

/// ISO 8608's roughness class (`none` = 0, `A` … `H` = 1 … 8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum RoughnessClass {
    /// No rough ground (the layer is flat and holds no data).
    #[default]
    None = 0,
    A = 1,
    B = 2,
    C = 3,
    D = 4,
    E = 5,
    F = 6,
    G = 7,
    H = 8,
}

impl RoughnessClass {
    /// Every class in index order.
    pub const ALL: [RoughnessClass; 9] = [
        RoughnessClass::None,
        RoughnessClass::A,
        RoughnessClass::B,
        RoughnessClass::C,
        RoughnessClass::D,
        RoughnessClass::E,
        RoughnessClass::F,
        RoughnessClass::G,
        RoughnessClass::H,
    ];

    /// The class of an index 0 … 8, or `None` (the Option's) for any other integer.
    pub fn from_index(index: i32) -> Option<RoughnessClass> {
        usize::try_from(index)
            .ok()
            .and_then(|i| Self::ALL.get(i).copied())
    }

    /// The class's index (0 for `None`, 1 … 8 for A … H).
    pub fn index(self) -> i32 {
        self as i32
    }

    /// The class's name as ISO 8608 writes it (`none` for no rough ground).
    pub fn name(self) -> &'static str {
        match self {
            RoughnessClass::None => "none",
            RoughnessClass::A => "A",
            RoughnessClass::B => "B",
            RoughnessClass::C => "C",
            RoughnessClass::D => "D",
            RoughnessClass::E => "E",
            RoughnessClass::F => "F",
            RoughnessClass::G => "G",
            RoughnessClass::H => "H",
        }
    }

    /// Gd(n0), the class's geometric-mean displacement PSD at n0 (m³ = m²/(cycle/m));
    /// 0 for `None`.
    pub fn reference_psd(self) -> f64 {
        match self.index() {
            0 => 0.0,
            k => 16.0e-6 * f64::from(1u32 << (2 * (k - 1))),
        }
    }

    /// The class's one-sided displacement PSD of a longitudinal section, Gd(n) (m³), for n > 0.
    pub fn displacement_psd(self, spatial_frequency: f64) -> f64 {
        let ratio = REFERENCE_SPATIAL_FREQUENCY / spatial_frequency;
        self.reference_psd() * ratio * ratio
    }
}

/// A generated ISO 8608 surface: immutable, shared by an instance and its FMU-state copies.
#[derive(Clone, PartialEq)]
pub struct RoughGround {
    class: RoughnessClass,
    seed: i32,
    /// `NODES_PER_SIDE²` heights (m), row-major: `heights[j · N + i]` at (x, y) = (i, j)·SPACING.
    /// Empty for `RoughnessClass::None`.
    heights: Vec<f32>,
}

impl std::fmt::Debug for RoughGround {
    // The heights are millions of numbers: a debug print names the surface instead.
    fn fmt(&self, formatter: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        formatter
            .debug_struct("RoughGround")
            .field("class", &self.class)
            .field("seed", &self.seed)
            .field("nodes", &self.heights.len())
            .finish()
    }
}

impl RoughGround {
    /// Nodes along each side of the periodic patch (a power of two, for the FFT).
    pub const NODES_PER_SIDE: usize = 1024;
    /// Node spacing (m).
    pub const SPACING: f64 = 0.125;
    /// The patch's side (m): the surface repeats with this period along x and y.
    pub const PATCH_LENGTH: f64 = Self::NODES_PER_SIDE as f64 * Self::SPACING;

    /// The surface of `class` for `seed`: the same seed gives the same surface bit for bit on
    /// every platform. Costs one 1024² FFT (0.2–0.3 s in a release build); `RoughnessClass::None`
    /// costs nothing.
    pub fn generate(class: RoughnessClass, seed: i32) -> RoughGround {
        let heights = if class == RoughnessClass::None {
            Vec::new()
        } else {
            synthesize(class.reference_psd(), seed)
        };
        RoughGround {
            class,
            seed,
            heights,
        }
    }

    pub fn class(&self) -> RoughnessClass {
        self.class
    }

    pub fn seed(&self) -> i32 {
        self.seed
    }

    /// A 64-bit fingerprint of the class, seed and every height's bits (FNV-1a): a surface
    /// rebuilt from the parameters can be checked against the one a saved state was made on.
    pub fn fingerprint(&self) -> u64 {
        let start = Fingerprint::new()
            .word(self.class.index() as u64)
            .word(i64::from(self.seed) as u64);
        self.heights
            .iter()
            .fold(start, |print, height| {
                print.word(u64::from(height.to_bits()))
            })
            .value()
    }

    fn view(&self) -> GridView<'_, f32> {
        let n = if self.heights.is_empty() {
            0
        } else {
            Self::NODES_PER_SIDE
        };
        GridView {
            heights: &self.heights,
            columns: n,
            rows: n,
            edges: Edges::Periodic,
        }
    }
}

impl HeightField for RoughGround {
    fn sample(&self, x: f64, y: f64) -> SurfaceSample {
        let grid = self.view().sample(x / Self::SPACING, y / Self::SPACING);
        SurfaceSample {
            height: grid.height,
            slope_x: grid.slope_x / Self::SPACING,
            slope_y: grid.slope_y / Self::SPACING,
        }
    }

    fn memory_bytes(&self) -> usize {
        self.heights.capacity() * std::mem::size_of::<f32>()
    }
}

/// The signed frequency index of DFT bin `index` of `n`, or `None` for the Nyquist bin (whose
/// cosine and sine cannot both be represented, so it is left empty).
fn signed_frequency(index: usize, n: usize) -> Option<i64> {
    let half = n / 2;
    match index.cmp(&half) {
        std::cmp::Ordering::Less => Some(index as i64),
        std::cmp::Ordering::Equal => None,
        std::cmp::Ordering::Greater => Some(index as i64 - n as i64),
    }
}

/// The heights (f32) of one realization with ISO reference PSD `reference_psd` (m³).
fn synthesize(reference_psd: f64, seed: i32) -> Vec<f32> {
    let n = RoughGround::NODES_PER_SIDE;
    let frequency_step = 1.0 / RoughGround::PATCH_LENGTH;
    // S₂(ρ) = K ρ⁻³ with K = Gd(n0)·n0²/4 (module docs); |X| = √(S₂) Δn = √K ρ^−3/2 Δn.
    let k_root =
        (reference_psd * REFERENCE_SPATIAL_FREQUENCY * REFERENCE_SPATIAL_FREQUENCY / 4.0).sqrt();
    let mut spectrum = vec![Complex::default(); n * n];
    let mut generator = SplitMix64::new(i64::from(seed) as u64);
    for j in 0..n {
        let mirror_j = (n - j) % n;
        let Some(fy) = signed_frequency(j, n) else {
            continue;
        };
        for i in 0..n {
            let mirror_i = (n - i) % n;
            // Each ± wave-vector pair gets one phase, drawn when the scan meets its first member.
            if (mirror_j, mirror_i) < (j, i) {
                continue;
            }
            let Some(fx) = signed_frequency(i, n) else {
                continue;
            };
            let rho = frequency_step * (((fx * fx + fy * fy) as f64).sqrt());
            if !(LOWEST_FREQUENCY..HIGHEST_FREQUENCY).contains(&rho) {
                continue;
            }
            let amplitude = k_root * frequency_step / (rho * rho.sqrt());
            let (cos_phase, sin_phase) = generator.next_unit_phasor();
            let value = Complex::new(amplitude * cos_phase, amplitude * sin_phase);
            if let Some(slot) = spectrum.get_mut(j * n + i) {
                *slot = value;
            }
            if let Some(slot) = spectrum.get_mut(mirror_j * n + mirror_i) {
                *slot = Complex::new(value.re, -value.im);
            }
        }
    }
    inverse_2d(&mut spectrum, n);
    // The spectrum is Hermitian: the imaginary parts are rounding noise.
    spectrum.iter().map(|value| value.re as f32).collect()
}

/// In-place inverse 2-D DFT (no 1/n² factor) of an n × n row-major array.
fn inverse_2d(data: &mut [Complex], n: usize) {
    let Some(fft) = Fft::new(n) else {
        return;
    };
    for row in data.chunks_exact_mut(n) {
        fft.transform(row, Direction::Inverse);
    }
    let mut column = vec![Complex::default(); n];
    for i in 0..n {
        for (slot, value) in column.iter_mut().zip(data.iter().skip(i).step_by(n)) {
            *slot = *value;
        }
        fft.transform(&mut column, Direction::Inverse);
        for (slot, value) in data.iter_mut().skip(i).step_by(n).zip(&column) {
            *slot = *value;
        }
    }
}
