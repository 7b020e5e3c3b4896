//! The ISO 8608 checks of issue 13: section PSD per octave band by Welch's method, coherence of
//! the left and right tracks, isotropy, determinism, variance and memory.

use super::welch::Welch;
use super::*;

/// The model's track width (MODEL.md §6: wheels at ±0.735 m).
const TRACK_WIDTH: f64 = 1.47;
/// Sample spacing of the sections (m): 256 samples per 16 m Welch segment.
const SAMPLE_SPACING: f64 = 1.0 / 16.0;
const SEGMENT_SAMPLES: usize = 256;
/// One patch period per section (128 m ≥ the 100 m the issue asks for).
const SECTION_SAMPLES: usize = 2048;
/// Parallel sections per seed, 16 m apart, off the node lines (y = 0.3 m is 2.4 nodes).
const TRACKS_PER_SEED: usize = 8;
const SEEDS: [i32; 3] = [1, 2, 3];
const OCTAVE_BANDS: [(f64, f64); 6] = [
    (0.05, 0.1),
    (0.1, 0.2),
    (0.2, 0.4),
    (0.4, 0.8),
    (0.8, 1.6),
    (1.6, 2.0 + 1e-9),
];

fn track_offset(track: usize) -> f64 {
    0.3 + 16.0 * track as f64
}

/// Heights along a line from (x0, y0) in direction (dx, dy).
fn section(ground: &RoughGround, x0: f64, y0: f64, dx: f64, dy: f64) -> Vec<f64> {
    (0..SECTION_SAMPLES)
        .map(|j| {
            let s = j as f64 * SAMPLE_SPACING;
            ground.sample(x0 + s * dx, y0 + s * dy).height
        })
        .collect()
}

/// Welch estimates over the seeds' tracks: along x (or y), and of the track pairs a track width
/// apart.
fn estimate(class: RoughnessClass, along_y: bool) -> Welch {
    let mut welch = Welch::new(SEGMENT_SAMPLES, SAMPLE_SPACING);
    for seed in SEEDS {
        let ground = RoughGround::generate(class, seed);
        for track in 0..TRACKS_PER_SEED {
            let offset = track_offset(track);
            let (left, right) = if along_y {
                (
                    section(&ground, offset, 0.0, 0.0, 1.0),
                    section(&ground, offset + TRACK_WIDTH, 0.0, 0.0, 1.0),
                )
            } else {
                (
                    section(&ground, 0.0, offset, 1.0, 0.0),
                    section(&ground, 0.0, offset + TRACK_WIDTH, 1.0, 0.0),
                )
            };
            welch.add_records(&left, &right);
        }
    }
    welch
}

/// Estimated over ISO band power, in dB, per octave band (both tracks' estimates pooled).
fn band_deviations(welch: &Welch, class: RoughnessClass, label: &str) -> Vec<f64> {
    println!(
        "{label}: class {}, {} segments",
        class.name(),
        welch.segments()
    );
    println!("  band (cycle/m)   bins   estimate/ISO (dB)");
    OCTAVE_BANDS
        .iter()
        .map(|&(low, high)| {
            let bins: Vec<usize> = welch.bins_in(low, high).collect();
            let estimate: f64 = bins
                .iter()
                .map(|&k| 0.5 * (welch.psd_a(k) + welch.psd_b(k)))
                .sum();
            let theory: f64 = bins
                .iter()
                .map(|&k| class.displacement_psd(welch.frequency(k)))
                .sum();
            let deviation = 10.0 * (estimate / theory).log10();
            println!(
                "  {low:5.2} - {high:4.2}      {:3}   {deviation:+6.2}",
                bins.len()
            );
            deviation
        })
        .collect()
}

#[test]
fn sections_along_x_have_the_class_psd_in_every_octave_band() {
    for class in [RoughnessClass::B, RoughnessClass::D, RoughnessClass::H] {
        let welch = estimate(class, false);
        assert_eq!(welch.segments(), SEEDS.len() * TRACKS_PER_SEED * 15);
        for (deviation, band) in band_deviations(&welch, class, "sections along x")
            .iter()
            .zip(OCTAVE_BANDS)
        {
            assert!(
                deviation.abs() <= 3.0,
                "class {class:?} band {band:?}: {deviation:+.2} dB"
            );
        }
    }
}

#[test]
fn the_surface_is_isotropic_sections_along_y_have_the_same_psd() {
    let welch = estimate(RoughnessClass::D, true);
    for (deviation, band) in band_deviations(&welch, RoughnessClass::D, "sections along y")
        .iter()
        .zip(OCTAVE_BANDS)
    {
        assert!(deviation.abs() <= 3.0, "band {band:?}: {deviation:+.2} dB");
    }
}

/// The coherence of two parallel sections of an isotropic w = 2 surface b apart:
/// γ(n) = ∫ S₂ cos(2πmb) dm / ∫ S₂ dm with S₂ ∝ (n² + m²)^−3/2; with m = n·tan θ,
/// γ = ∫₀^{π/2} cos θ · cos(u tan θ) dθ, u = 2πnb (= u·K₁(u)). Simpson's rule.
fn isotropic_coherence(spatial_frequency: f64, distance: f64) -> f64 {
    let u = 2.0 * std::f64::consts::PI * spatial_frequency * distance;
    let intervals = 200_000;
    let h = std::f64::consts::FRAC_PI_2 / intervals as f64;
    let f = |theta: f64| theta.cos() * (u * theta.tan()).cos();
    let mut sum = f(0.0);
    for i in 1..intervals {
        sum += f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    // f(π/2) = 0.
    sum * h / 3.0
}

#[test]
fn the_coherence_quadrature_is_u_times_bessel_k1() {
    // K₁(1) = 0.601 907 230, K₁(2) = 0.139 865 882 (Abramowitz & Stegun, Table 9.8).
    let pi = std::f64::consts::PI;
    assert!((isotropic_coherence(1.0 / (2.0 * pi), 1.0) - 0.601_907_230).abs() < 1e-6);
    assert!((isotropic_coherence(2.0 / (2.0 * pi), 1.0) - 2.0 * 0.139_865_882).abs() < 1e-6);
    assert!((isotropic_coherence(1e-9, 1.0) - 1.0).abs() < 1e-6);
}

/// The two-sided PSD of a section of the generated spectrum (S₂ = Kρ⁻³ on LOWEST ≤ ρ < HIGHEST)
/// at section frequency f, and its cross-spectral density with the section `distance` beside
/// it: ∫ S₂(√(f² + m²))·{1, cos(2πm·distance)} dm. With m = |f|·sinh t the integrand is
/// K f⁻² sech² t {1, cos(2π·distance·|f| sinh t)}, smooth for Simpson's rule.
fn section_spectra(k: f64, f: f64, distance: f64) -> (f64, f64) {
    let f = f.abs().max(1e-9);
    if f >= HIGHEST_FREQUENCY {
        return (0.0, 0.0);
    }
    let m_low = (LOWEST_FREQUENCY * LOWEST_FREQUENCY - f * f)
        .max(0.0)
        .sqrt();
    let m_high = (HIGHEST_FREQUENCY * HIGHEST_FREQUENCY - f * f).sqrt();
    let (t0, t1) = ((m_low / f).asinh(), (m_high / f).asinh());
    let intervals = 400;
    let h = (t1 - t0) / intervals as f64;
    let (mut power, mut cross) = (0.0, 0.0);
    for i in 0..=intervals {
        let t = t0 + i as f64 * h;
        let weight = if i == 0 || i == intervals {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let sech = 1.0 / t.cosh();
        let value = weight * sech * sech;
        power += value;
        cross += value * (2.0 * std::f64::consts::PI * distance * f * t.sinh()).cos();
    }
    // Both signs of m.
    let scale = 2.0 * k / (f * f) * h / 3.0;
    (power * scale, cross * scale)
}

/// What Welch's estimator returns on average at bin k for the section spectra above: the
/// spectra smoothed by the Hann window's spectral window,
/// E[P_k] = 2Δs/Σw² ∫ S(f)·|Σ_j w_j e^{−2πij(k/N − fΔs)}|² df (the leakage of a 16 m window
/// on a spectrum as steep as n⁻² is a few tenths of a dB to over 1 dB in the lowest bands).
fn expected_welch(k_spectrum: f64, bin: usize, distance: f64) -> (f64, f64) {
    let n = SEGMENT_SAMPLES;
    let window: Vec<f64> = (0..n)
        .map(|j| (std::f64::consts::PI * j as f64 / n as f64).sin().powi(2))
        .collect();
    let window_power: f64 = window.iter().map(|w| w * w).sum();
    let bin_width = 1.0 / (n as f64 * SAMPLE_SPACING);
    let centre = bin as f64 * bin_width;
    // ±12 bins around the bin (the Hann side lobes beyond are below −90 dB), including the
    // negative frequencies that the lowest bins' main lobes reach.
    let steps = 24 * 32;
    let df = 24.0 * bin_width / steps as f64;
    let (mut power, mut cross) = (0.0, 0.0);
    for i in 0..steps {
        let f = centre - 12.0 * bin_width + (i as f64 + 0.5) * df;
        let nu = bin as f64 / n as f64 - f * SAMPLE_SPACING;
        let (re, im) = window
            .iter()
            .enumerate()
            .fold((0.0, 0.0), |(re, im), (j, w)| {
                let angle = -2.0 * std::f64::consts::PI * j as f64 * nu;
                (re + w * angle.cos(), im + w * angle.sin())
            });
        let kernel = re * re + im * im;
        let (s, c) = section_spectra(k_spectrum, f, distance);
        power += s * kernel * df;
        cross += c * kernel * df;
    }
    let scale = 2.0 * SAMPLE_SPACING / window_power;
    (power * scale, cross * scale)
}

#[test]
fn the_expected_welch_estimate_of_the_ideal_section_is_the_iso_psd_within_the_leakage() {
    // The section spectrum itself is the ISO PSD (one-sided = 2 × two-sided) above ρ_low…
    let class = RoughnessClass::D;
    let k = class.reference_psd() * REFERENCE_SPATIAL_FREQUENCY.powi(2) / 4.0;
    for f in [0.05, 0.3, 1.0] {
        let (power, _) = section_spectra(k, f, 0.0);
        let ratio = 2.0 * power / class.displacement_psd(f);
        let cutoff = (1.0 - (f / HIGHEST_FREQUENCY).powi(2)).sqrt();
        assert!((ratio - cutoff).abs() < 1e-6, "{f}: {ratio}");
    }
    // …and the estimator's own bias per band, for the record.
    let welch = Welch::new(SEGMENT_SAMPLES, SAMPLE_SPACING);
    println!("Welch (16 m Hann) expected estimate of the ideal surface against ISO, per band:");
    for (low, high) in OCTAVE_BANDS {
        let bins: Vec<usize> = welch.bins_in(low, high).collect();
        let expected: f64 = bins.iter().map(|&b| expected_welch(k, b, 0.0).0).sum();
        let iso: f64 = bins
            .iter()
            .map(|&b| class.displacement_psd(welch.frequency(b)))
            .sum();
        let bias = 10.0 * (expected / iso).log10();
        println!("  {low:5.2} - {high:4.2}   {bias:+6.2} dB");
        assert!(bias.abs() < 3.0);
    }
}

#[test]
fn left_and_right_tracks_are_correlated_as_on_an_isotropic_surface() {
    let class = RoughnessClass::D;
    let k = class.reference_psd() * REFERENCE_SPATIAL_FREQUENCY.powi(2) / 4.0;
    let welch = estimate(class, false);
    println!("coherence of tracks {TRACK_WIDTH} m apart (class D, 3 seeds, Welch 16 m Hann)");
    println!("  band (cycle/m)   estimate   expected estimate   isotropic u·K1(u)");
    for (low, high) in OCTAVE_BANDS {
        let bins: Vec<usize> = welch.bins_in(low, high).collect();
        let cross: f64 = bins.iter().map(|&b| welch.cross_real(b)).sum();
        let left: f64 = bins.iter().map(|&b| welch.psd_a(b)).sum();
        let right: f64 = bins.iter().map(|&b| welch.psd_b(b)).sum();
        let estimate = cross / (left * right).sqrt();
        // What the estimator returns on average for the isotropic surface (window leakage
        // included), and the coherence of the ideal spectrum weighted by each bin's PSD.
        let (power, expected_cross) = bins.iter().fold((0.0, 0.0), |(p, c), &b| {
            let (pb, cb) = expected_welch(k, b, TRACK_WIDTH);
            (p + pb, c + cb)
        });
        let expected = expected_cross / power;
        let weights: Vec<f64> = bins
            .iter()
            .map(|&b| class.displacement_psd(welch.frequency(b)))
            .collect();
        let ideal = bins
            .iter()
            .zip(&weights)
            .map(|(&b, w)| w * isotropic_coherence(welch.frequency(b), TRACK_WIDTH))
            .sum::<f64>()
            / weights.iter().sum::<f64>();
        println!("  {low:5.2} - {high:4.2}      {estimate:+.3}      {expected:+.3}             {ideal:+.3}");
        assert!(
            (estimate - expected).abs() < 0.06,
            "band ({low}, {high}): {estimate:.3} against {expected:.3}"
        );
    }
    // Independent tracks would have a coherence near 0 in the lowest band.
    assert!(isotropic_coherence(0.0625, TRACK_WIDTH) > 0.75);
}

#[test]
fn the_same_seed_gives_the_same_surface_bit_for_bit() {
    let first = RoughGround::generate(RoughnessClass::D, 2026);
    let second = RoughGround::generate(RoughnessClass::D, 2026);
    assert!(first == second);
    assert_eq!(first.fingerprint(), second.fingerprint());
    assert_ne!(
        first.fingerprint(),
        RoughGround::generate(RoughnessClass::C, 2026).fingerprint()
    );
    assert_ne!(first, RoughGround::generate(RoughnessClass::D, 2027));
    assert_ne!(first, RoughGround::generate(RoughnessClass::D, -2026));
    // Pinned on linux x86-64: the same bits on every platform (only correctly rounded IEEE
    // operations are used; see the module docs). A change here changes every user's surface.
    let print = first.fingerprint();
    println!("fingerprint of class D, seed 2026: {print:#018x}");
    assert_eq!(print, PINNED_FINGERPRINT);
    let sample = first.sample(10.3, -4.7);
    println!("class D, seed 2026 at (10.3, −4.7): {sample:?}");
}

const PINNED_FINGERPRINT: u64 = 0x6686_57cd_dcb2_55e6;

#[test]
fn the_patch_variance_is_the_spectrum_s_and_the_classes_scale_by_four() {
    let n0 = REFERENCE_SPATIAL_FREQUENCY;
    let n = RoughGround::NODES_PER_SIDE as i64;
    let step = 1.0 / RoughGround::PATCH_LENGTH;
    let reference = RoughGround::generate(RoughnessClass::A, 5);
    for class in RoughnessClass::ALL.into_iter().skip(1) {
        let ground = RoughGround::generate(class, 5);
        let mean_square = ground
            .heights
            .iter()
            .map(|&h| f64::from(h).powi(2))
            .sum::<f64>()
            / ground.heights.len() as f64;
        // Parseval: the mean square of the nodes is Σ|X|² = Σ S₂(ρ)·Δn² over the annulus.
        let k = class.reference_psd() * n0 * n0 / 4.0;
        let mut discrete = 0.0;
        for fy in (-n / 2 + 1)..(n / 2) {
            for fx in (-n / 2 + 1)..(n / 2) {
                let rho = step * ((fx * fx + fy * fy) as f64).sqrt();
                if (LOWEST_FREQUENCY..HIGHEST_FREQUENCY).contains(&rho) {
                    discrete += k * step * step / rho.powi(3);
                }
            }
        }
        // The continuous spectrum's ∫∫ S₂ = 2πK(1/ρ_low − 1/ρ_high): the grid's Riemann sum is
        // coarse near ρ_low (5 frequency steps), so it agrees only to a few per cent.
        let continuous =
            2.0 * std::f64::consts::PI * k * (1.0 / LOWEST_FREQUENCY - 1.0 / HIGHEST_FREQUENCY);
        println!(
            "class {}: Gd(n0) = {:.0}e-6 m³, rms height {:.4} m (continuous spectrum {:.4} m), \
             {} bytes",
            class.name(),
            class.reference_psd() * 1e6,
            mean_square.sqrt(),
            continuous.sqrt(),
            ground.memory_bytes()
        );
        assert!(
            (mean_square / discrete - 1.0).abs() < 1e-6,
            "{mean_square} {discrete}"
        );
        assert!(
            (mean_square / continuous - 1.0).abs() < 0.15,
            "{mean_square} {continuous}"
        );
        // Same seed, same phases: every class is the class-A surface times 2^(k−1).
        let factor = f64::from(1u32 << (class.index() - 1));
        for (h, a) in ground.heights.iter().zip(&reference.heights).step_by(997) {
            let (h, a) = (f64::from(*h), f64::from(*a));
            assert!((h - factor * a).abs() <= 1e-6 * h.abs() + 1e-12);
        }
        // 4 MiB of f32 heights and 4 MiB of f32 curvature bounds (one per cell).
        assert_eq!(ground.memory_bytes(), 8 * 1024 * 1024);
    }
}

#[test]
fn classes_indices_and_reference_psds() {
    let expected = [
        0.0, 16.0, 64.0, 256.0, 1024.0, 4096.0, 16384.0, 65536.0, 262144.0,
    ];
    for (index, psd) in expected.iter().enumerate() {
        let class = RoughnessClass::from_index(index as i32).unwrap();
        assert_eq!(class.index(), index as i32);
        assert_eq!(class.reference_psd(), psd * 1e-6);
    }
    assert_eq!(RoughnessClass::from_index(9), None);
    assert_eq!(RoughnessClass::from_index(-1), None);
    assert_eq!(RoughnessClass::D.displacement_psd(0.2), 256e-6);
    let none = RoughGround::generate(RoughnessClass::None, 1);
    assert_eq!(none.memory_bytes(), 0);
    assert_eq!(none.sample(3.0, 4.0), SurfaceSample::default());
}

#[test]
fn the_surface_tiles_the_plane_passes_through_its_nodes_and_stays_finite() {
    let ground = RoughGround::generate(RoughnessClass::E, 11);
    let period = RoughGround::PATCH_LENGTH;
    for &(x, y) in &[(3.21, 7.65), (-0.01, 127.99), (64.0, -64.0)] {
        let here = ground.sample(x, y);
        let there = ground.sample(x + period, y - 3.0 * period);
        assert!((here.height - there.height).abs() < 1e-12);
        assert!((here.slope_x - there.slope_x).abs() < 1e-9);
        assert!((here.slope_y - there.slope_y).abs() < 1e-9);
    }
    let n = RoughGround::NODES_PER_SIDE;
    for &(i, j) in &[(0usize, 0usize), (5, 900), (1023, 17)] {
        let node = ground.sample(
            i as f64 * RoughGround::SPACING,
            j as f64 * RoughGround::SPACING,
        );
        assert_eq!(node.height, f64::from(ground.heights[j * n + i]));
    }
    for &(x, y) in &[(f64::NAN, 1.0), (f64::INFINITY, 0.0), (1e300, -1e300)] {
        let s = ground.sample(x, y);
        assert!(s.height.is_finite() && s.slope_x.is_finite() && s.slope_y.is_finite());
    }
}

/// The curvature bound holds: at random points of random segments of up to a tyre's diameter
/// and in random directions, the surface's second derivative along the direction is within the
/// segment's bound; and the bound is tight enough for the contact's fast path (class D: a few
/// 1/m).
#[test]
fn the_curvature_bound_holds_along_its_segment() {
    for class in [RoughnessClass::D, RoughnessClass::H] {
        let ground = RoughGround::generate(class, 4);
        let mut generator = SplitMix64::new(99);
        let mut uniform = || (generator.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let (mut tightest, mut largest_bound, mut sum) = (0.0_f64, 0.0_f64, 0.0);
        let trials = 20_000;
        for _ in 0..trials {
            let (x, y) = (uniform() * 400.0 - 200.0, uniform() * 400.0 - 200.0);
            let angle = uniform() * std::f64::consts::TAU;
            let half = uniform() * 0.2;
            let (dx, dy) = (half * angle.cos(), half * angle.sin());
            let Some(bound) = ground.curvature_bound((x - dx, y - dy), (x + dx, y + dy)) else {
                panic!("no bound at ({x}, {y})");
            };
            let along = 2.0 * uniform() - 1.0;
            let (px, py) = (x + along * dx, y + along * dy);
            let direction = uniform() * std::f64::consts::TAU;
            let (hx, hy) = (direction.cos(), direction.sin());
            let Some(s) = ground.curved_sample(px, py) else {
                panic!("no curved sample");
            };
            let second = hx * hx * s.curvature_xx
                + 2.0 * hx * hy * s.curvature_xy
                + hy * hy * s.curvature_yy;
            assert!(
                second.abs() <= bound,
                "{class:?} at ({px}, {py}): {second} > {bound}"
            );
            tightest = tightest.max(second.abs() / bound);
            largest_bound = largest_bound.max(bound);
            sum += bound;
        }
        let mean = sum / f64::from(trials);
        println!(
            "class {class:?}: bound mean {mean:.2} 1/m, largest {largest_bound:.2} 1/m; largest \
             |z''|/bound {tightest:.3}"
        );
        if class == RoughnessClass::D {
            assert!(mean < 3.0 && largest_bound < 6.0, "{mean} {largest_bound}");
        }
    }
    // A segment over more than 8 cells gets none.
    let ground = RoughGround::generate(RoughnessClass::D, 1);
    assert_eq!(ground.curvature_bound((0.0, 0.0), (1.2, 0.0)), None);
    assert!(ground.curvature_bound((-0.1, -0.1), (0.1, 0.1)).is_some());
}

/// The rough ground's own samplers give the surface the generic periodic grid view gives, and
/// the second derivatives are the slopes' derivatives.
#[test]
fn the_periodic_samplers_are_the_grid_view_s_surface() {
    let ground = RoughGround::generate(RoughnessClass::E, 8);
    let h = 1e-6;
    for &(x, y) in &[
        (3.21, 7.65),
        (-0.01, 127.99),
        (64.03, -63.97),
        (0.06, 0.07),
        (127.9, 0.2),
        (-300.3, 411.1),
    ] {
        let plain = ground.sample(x, y);
        let Some(curved) = ground.curved_sample(x, y) else {
            panic!("no curved sample");
        };
        assert!((HeightField::height(&ground, x, y) - plain.height).abs() < 1e-15);
        assert!((curved.height - plain.height).abs() < 1e-15, "({x}, {y})");
        assert!((curved.slope_x - plain.slope_x).abs() < 1e-13, "({x}, {y})");
        assert!((curved.slope_y - plain.slope_y).abs() < 1e-13, "({x}, {y})");
        let xx = (ground.sample(x + h, y).slope_x - ground.sample(x - h, y).slope_x) / (2.0 * h);
        let xy = (ground.sample(x, y + h).slope_x - ground.sample(x, y - h).slope_x) / (2.0 * h);
        let yy = (ground.sample(x, y + h).slope_y - ground.sample(x, y - h).slope_y) / (2.0 * h);
        let scale = 1e-6 * (1.0 + xx.abs() + yy.abs() + xy.abs());
        assert!(
            (curved.curvature_xx - xx).abs() < scale,
            "({x}, {y}) {curved:?} {xx}"
        );
        assert!(
            (curved.curvature_xy - xy).abs() < scale,
            "({x}, {y}) {curved:?} {xy}"
        );
        assert!(
            (curved.curvature_yy - yy).abs() < scale,
            "({x}, {y}) {curved:?} {yy}"
        );
    }
    let none = RoughGround::generate(RoughnessClass::None, 1);
    assert_eq!(HeightField::height(&none, 1.0, 2.0), 0.0);
    assert_eq!(
        none.curved_sample(1.0, 2.0),
        Some(CurvedSample {
            smooth_reach: f64::INFINITY,
            ..CurvedSample::default()
        })
    );
    assert_eq!(none.curvature_bound((1.0, 2.0), (1.2, 2.0)), Some(0.0));
}
