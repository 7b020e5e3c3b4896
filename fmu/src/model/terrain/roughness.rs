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
//! holds nothing), with one f32 curvature bound per cell (4 MiB more, for the contact's fast
//! path, `surface.rs`); generation briefly needs a 16 MiB complex work array, then 12 MiB of f32
//! differences for the bounds.

mod fft;
mod periodic;
mod splitmix;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod welch;

use super::bicubic::{catmull_rom_abs_max, Edges, GridView, FIRST_DIFFERENCE_WEIGHT_SUM};
use super::field::{CurvedSample, HeightField, SurfaceSample};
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
    /// Per cell (row-major, the cell [i, i+1] × [j, j+1] at `j · N + i`): a bound on the
    /// surface's second derivative along any horizontal direction over the cell (1/m), rounded
    /// up to f32, derived from `heights` (`curvature_bounds`). Empty for `RoughnessClass::None`.
    curvature_bounds: Vec<f32>,
}

/// The most cells along either axis a curvature bound's segment may span (a longer one gets
/// no bound): 8 cells, 1 m, several tyre diameters.
const MAX_BOUNDED_CELLS: usize = 8;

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
        let curvature_bounds = curvature_bounds(&heights);
        RoughGround {
            class,
            seed,
            heights,
            curvature_bounds,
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
            + self.curvature_bounds.capacity() * std::mem::size_of::<f32>()
    }

    fn curvature_bound(&self, start: (f64, f64), end: (f64, f64)) -> Option<f64> {
        if self.heights.is_empty() {
            return Some(0.0);
        }
        const N: usize = RoughGround::NODES_PER_SIDE;
        // The cells of the segment's bounding box: first cell (before wrapping) and count.
        let span = |a: f64, b: f64| -> Option<(i64, i64)> {
            let first = periodic::exact_floor(a.min(b) / Self::SPACING)?;
            let last = periodic::exact_floor(a.max(b) / Self::SPACING)?;
            let cells = last - first + 1;
            (cells <= MAX_BOUNDED_CELLS as i64).then_some((first, cells))
        };
        let (first_column, columns) = span(start.0, end.0)?;
        let (first_row, rows) = span(start.1, end.1)?;
        let mask = (N - 1) as i64;
        let mut largest = 0.0_f32;
        for row in first_row..first_row + rows {
            let row_start = (row & mask) as usize * N;
            for column in first_column..first_column + columns {
                let bound = self
                    .curvature_bounds
                    .get(row_start + (column & mask) as usize)?;
                largest = largest.max(*bound);
            }
        }
        Some(f64::from(largest))
    }

    fn height(&self, x: f64, y: f64) -> f64 {
        if self.heights.is_empty() {
            return 0.0;
        }
        periodic::height(&self.heights, x / Self::SPACING, y / Self::SPACING)
    }

    fn curved_sample(&self, x: f64, y: f64) -> Option<CurvedSample> {
        if self.heights.is_empty() {
            return Some(CurvedSample {
                smooth_reach: f64::INFINITY,
                ..CurvedSample::default()
            });
        }
        let grid = periodic::curved(&self.heights, x / Self::SPACING, y / Self::SPACING);
        let per_metre = 1.0 / Self::SPACING;
        let per_square_metre = per_metre * per_metre;
        Some(CurvedSample {
            height: grid.height,
            slope_x: grid.slope_x * per_metre,
            slope_y: grid.slope_y * per_metre,
            curvature_xx: grid.curvature_xx * per_square_metre,
            curvature_xy: grid.curvature_xy * per_square_metre,
            curvature_yy: grid.curvature_yy * per_square_metre,
            smooth_reach: grid.smooth_reach * Self::SPACING,
        })
    }
}

/// Per cell of the periodic `heights` (N² nodes): a bound on the second derivative along any
/// horizontal direction (1/m) over the cell; empty for no heights.
///
/// In a cell, the Catmull-Rom surface's ∂²z/∂x² is Σⱼ wⱼ(v)·gⱼ″(u) with gⱼ″ linear in u (the
/// stencil's second differences, `bicubic.rs`): its extremes over the cell lie at u = 0 or 1,
/// each a cubic in v whose largest magnitude is found exactly ([`catmull_rom_abs_max`]); ∂²z/∂y²
/// alike. ∂²z/∂x∂y = Σₖₗ cₖ(u)·cₗ(v)·(mixed differences) is at most 1.5² times the largest
/// mixed difference. A direction h's second derivative hₓ²z_xx + 2hₓhᵧz_xy + hᵧ²z_yy is at
/// most max(|z_xx|, |z_yy|) + |z_xy|.
fn curvature_bounds(heights: &[f32]) -> Vec<f32> {
    let n = RoughGround::NODES_PER_SIDE;
    if heights.len() != n * n {
        return Vec::new();
    }
    let at = |i: usize, j: usize| -> f64 {
        heights
            .get((j % n) * n + (i % n))
            .copied()
            .map_or(0.0, f64::from)
    };
    let before = |i: usize| (i + n - 1) % n;
    // Per node, as f32 (relative error 6·10⁻⁸, covered by the margin below): the second
    // differences along x and y at the node and the mixed difference of the square above right.
    let mut second_x = Vec::with_capacity(n * n);
    let mut second_y = Vec::with_capacity(n * n);
    let mut mixed = Vec::with_capacity(n * n);
    for j in 0..n {
        for i in 0..n {
            let centre = at(i, j);
            second_x.push((at(before(i), j) - 2.0 * centre + at(i + 1, j)) as f32);
            second_y.push((at(i, before(j)) - 2.0 * centre + at(i, j + 1)) as f32);
            mixed.push((at(i + 1, j + 1) - at(i + 1, j) - at(i, j + 1) + centre) as f32);
        }
    }
    let node = |values: &[f32], i: usize, j: usize| -> f64 {
        values
            .get((j % n) * n + (i % n))
            .copied()
            .map_or(f64::INFINITY, f64::from)
    };
    // The cubic's extremes at the cell's two ends of the linear direction.
    let ends = |[a0, a1, a2, a3]: [f64; 4], [b0, b1, b2, b3]: [f64; 4]| -> f64 {
        let at_start = [2.0 * a0 - b0, 2.0 * a1 - b1, 2.0 * a2 - b2, 2.0 * a3 - b3];
        let at_end = [2.0 * b0 - a0, 2.0 * b1 - a1, 2.0 * b2 - a2, 2.0 * b3 - a3];
        catmull_rom_abs_max(at_start).max(catmull_rom_abs_max(at_end))
    };
    let mut bounds = Vec::with_capacity(n * n);
    let per_square_metre = 1.0 / (RoughGround::SPACING * RoughGround::SPACING);
    for j in 0..n {
        let rows = [before(j), j, j + 1, j + 2];
        for i in 0..n {
            // Cell [i, i+1] × [j, j+1]; its stencil rows and columns are i−1 … i+2, j−1 … j+2.
            let columns = [before(i), i, i + 1, i + 2];
            let xx = ends(
                rows.map(|row| node(&second_x, i, row)),
                rows.map(|row| node(&second_x, i + 1, row)),
            );
            let yy = ends(
                columns.map(|column| node(&second_y, column, j)),
                columns.map(|column| node(&second_y, column, j + 1)),
            );
            let mut xy = 0.0_f64;
            for b in [before(j), j, j + 1] {
                for a in [before(i), i, i + 1] {
                    xy = xy.max(node(&mixed, a, b).abs());
                }
            }
            let bound = xx.max(yy) + FIRST_DIFFERENCE_WEIGHT_SUM * FIRST_DIFFERENCE_WEIGHT_SUM * xy;
            // A margin for the f32 differences and the rounding of the interpolation, then
            // rounded up to f32.
            bounds.push(round_up_to_f32(bound * per_square_metre * (1.0 + 1e-6)));
        }
    }
    bounds
}

/// The smallest f32 at or above the non-negative `value`.
fn round_up_to_f32(value: f64) -> f32 {
    let rounded = value as f32;
    if f64::from(rounded) < value {
        f32::from_bits(rounded.to_bits() + 1)
    } else {
        rounded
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
