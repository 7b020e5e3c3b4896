//! The root of a continuous function on a bracket, to a tolerance, in a bounded number of
//! evaluations: the dense section search's refinement of each closest point
//! (`disk_on_ground_densely`).
//!
//! The method: Anderson–Björck regula falsi (N. Anderson and Å. Björck, "A new high order
//! method of regula falsi type for computing a root of an equation", BIT 13, 1973), each step
//! projected as in ITP (I. F. D. Oliveira and R. H. C. Takahashi, "An Enhancement of the
//! Bisection Method Average Performance Preserving Minmax Optimality", ACM Trans. Math. Softw.
//! 47(1), 2021). Plain regula falsi keeps one end of the bracket on a convex function and
//! creeps toward the root from the other (eight steps left 10⁻⁵ m on a measured grid's ramp
//! edge); Anderson–Björck scales the value of an end kept twice in a row, so that the next
//! interpolation point crosses the root, and converges superlinearly where the function is
//! smooth. ITP's projection keeps each step within r = ε·2^(n_max − j) − w/2 of the bracket's
//! midpoint, so that after step j the bracket is at most ε·2^(n_max − j) wide whatever the
//! function does: at most n_max = ⌈log₂(w₀/2ε)⌉ + n₀ evaluations for any continuous function
//! (bisection's count plus n₀ = 4, [`SLACK_STEPS`]).
//!
//! Why not a crate: the root-finding crates on crates.io (`roots`' Brent, `root1d`'s TOMS 748)
//! evaluate the bracket's ends again (two more surface samples per bracket, of the ≈ 17 the
//! search takes per wheel), return the root without the sample taken there (which the contact
//! needs: one more sample), and Brent's worst case is its iteration cap, reported as an error.
//! This is thirty lines whose bound is the bisection's.

/// One end of a bracket: the argument, the function's value there, and what the evaluation
/// carried along (the section point and surface sample).
#[derive(Debug, Clone, Copy)]
pub(crate) struct End<P> {
    pub at: f64,
    pub value: f64,
    pub carried: P,
}

/// ITP's n₀: the steps allowed beyond bisection's count. ITP's own choice is 1; the section's
/// function on a grid's ramp edge (f′ from 1 to ≈ 50 within a millimetre) takes a few steps
/// before Anderson–Björck converges, and with 1 the projection then leaves only bisection: 5.9
/// samples per bracket on the obstacle grid against 3.8 with 4.
const SLACK_STEPS: usize = 4;
/// Anderson–Björck's scale where its own, 1 − f_new/f_replaced, is not positive (Illinois').
const ILLINOIS_SCALE: f64 = 0.5;

/// The most evaluations [`bracketed_root`] takes for a bracket of `width` and `tolerance`:
/// ⌈log₂(width / 2·tolerance)⌉ + [`SLACK_STEPS`] (0 for a bracket already within 2·tolerance).
pub(crate) fn evaluations_at_most(width: f64, tolerance: f64) -> usize {
    // Also 0 for a NaN width.
    if width.partial_cmp(&(2.0 * tolerance)) != Some(std::cmp::Ordering::Greater) {
        return 0;
    }
    let halvings = (width / (2.0 * tolerance)).log2().ceil();
    // Finite here: width is a finite bracket and tolerance > 0; the cast saturates anyway.
    halvings as usize + SLACK_STEPS
}

/// A root of `f` in the bracket from `low` (value < 0) to `high` (value ≥ 0), `low.at <
/// high.at`, to `tolerance` (> 0): the bracket is narrowed until it is at most 2·tolerance wide
/// (or a value is exactly 0), in at most [`evaluations_at_most`] evaluations, and the end with
/// the smaller |value| is returned (within 2·tolerance of a root of a continuous `f`). `f` returns the value and what it carries; a NaN value counts
/// as ≥ 0, as the search's sign test takes it.
pub(crate) fn bracketed_root<P: Copy>(
    mut low: End<P>,
    mut high: End<P>,
    tolerance: f64,
    mut f: impl FnMut(f64) -> (f64, P),
) -> End<P> {
    let most = evaluations_at_most(high.at - low.at, tolerance);
    // The values the interpolation uses: the ends' own, or an end's scaled while it is kept.
    let (mut low_weight, mut high_weight) = (low.value, high.value);
    // Whether the last evaluation replaced the high end (None before the first).
    let mut last_replaced_high = None;
    let mut evaluations = 0;
    while evaluations < most && high.value != 0.0 && high.at - low.at > 2.0 * tolerance {
        let width = high.at - low.at;
        let middle = low.at + 0.5 * width;
        let interpolated = low.at - low_weight * width / (high_weight - low_weight);
        // The midpoint where the values give no point inside (NaN, rounding at an end); at
        // least ε inside either end, so that an end within ε of the root is followed by a point
        // beyond it, which closes the bracket (a regula falsi converging from one side would
        // otherwise leave the far end where it is).
        let interpolated = if interpolated > low.at && interpolated < high.at {
            interpolated.clamp(low.at + tolerance, high.at - tolerance)
        } else {
            middle
        };
        // Projection onto bisection's bound: after this step the bracket is at most
        // ε·2^(n_max − j) wide (j the steps taken before it).
        let reach = (tolerance * 2f64.powi((most - evaluations) as i32) - 0.5 * width).max(0.0);
        let next = interpolated.clamp(middle - reach, middle + reach);
        let (value, carried) = f(next);
        evaluations += 1;
        let end = End {
            at: next,
            value,
            carried,
        };
        // A NaN value counts as ≥ 0.
        let replaces_high = value.partial_cmp(&0.0) != Some(std::cmp::Ordering::Less);
        let replaced = if replaces_high { high } else { low };
        if last_replaced_high == Some(replaces_high) {
            // The other end is kept a second time: scale its value (Anderson–Björck).
            let scale = 1.0 - value / replaced.value;
            let scale = if scale > 0.0 { scale } else { ILLINOIS_SCALE };
            if replaces_high {
                low_weight *= scale;
            } else {
                high_weight *= scale;
            }
        }
        if replaces_high {
            (high, high_weight) = (end, value);
        } else {
            (low, low_weight) = (end, value);
        }
        last_replaced_high = Some(replaces_high);
    }
    // The low end also where the high end's value is NaN.
    if high.value.abs() <= low.value.abs() {
        high
    } else {
        low
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn end(f: &impl Fn(f64) -> f64, at: f64) -> End<()> {
        End {
            at,
            value: f(at),
            carried: (),
        }
    }

    /// The root found and the evaluations it took.
    struct Found {
        end: End<()>,
        evaluations: usize,
    }

    fn solve(f: impl Fn(f64) -> f64, low: f64, high: f64, tolerance: f64) -> Found {
        let mut evaluations = 0;
        let end = bracketed_root(end(&f, low), end(&f, high), tolerance, |s| {
            evaluations += 1;
            (f(s), ())
        });
        Found { end, evaluations }
    }

    /// The worst case: the bound holds, and a function that defeats interpolation (a step's
    /// worth of values at one end) still converges to the tolerance within it.
    #[test]
    fn the_evaluations_are_bounded_by_bisections_count_plus_four() {
        let width = 2.0 * 0.1785 / 16.0;
        assert_eq!(evaluations_at_most(width, 1e-9), 28);
        assert_eq!(evaluations_at_most(width, 1e-12), 38);
        assert_eq!(evaluations_at_most(width, 1e-15), 48);
        assert_eq!(evaluations_at_most(1e-9, 1e-9), 0);
        let root = 0.004_321_987_654;
        // Nearly flat below the root, a cliff above: regula falsi alone would creep.
        let cliff = |s: f64| {
            if s < root {
                -1e-12 * (root - s)
            } else {
                1e6 * (s - root) + 1e-300
            }
        };
        let steep_kink = |s: f64| (s - root).signum() * (s - root).abs().powf(0.1);
        for f in [&cliff as &dyn Fn(f64) -> f64, &steep_kink] {
            let found = solve(f, -width / 2.0, width / 2.0, 1e-9);
            assert!(found.evaluations <= 28, "{}", found.evaluations);
            assert!((found.end.at - root).abs() <= 2e-9, "{:?}", found.end);
        }
    }

    /// A convex function on which plain regula falsi keeps one end: the ramp's top edge of a
    /// 2 mm-cell grid seen from a wheel (f′ from 1 to 50 across 1 mm inside a 22 mm bracket).
    /// Eight regula falsi steps stop a millimetre short; this method converges within its bound.
    #[test]
    fn it_converges_on_a_high_curvature_edge_where_regula_falsi_stalls() {
        let edge = 0.0031;
        // f(s) = s − 0.17·z′(s) with z′ = 0.58 below the edge, rounding to 0 over 1 mm.
        let slope = |s: f64| {
            let t = ((s - edge) / 0.001).clamp(0.0, 1.0);
            0.58 * (1.0 - t * t * (3.0 - 2.0 * t))
        };
        let f = |s: f64| s - 0.17 * slope(s) + 0.09;
        let (low, high) = (-0.011, 0.011);
        let mut regula_falsi = (end(&f, low), end(&f, high));
        for _ in 0..8 {
            let (a, b) = regula_falsi;
            let next = a.at - a.value * (b.at - a.at) / (b.value - a.value);
            let e = end(&f, next);
            regula_falsi = if e.value < 0.0 { (e, b) } else { (a, e) };
        }
        let reference = solve(f, low, high, 1e-15).end.at;
        let stalled = (regula_falsi.0.at - reference)
            .abs()
            .min((regula_falsi.1.at - reference).abs());
        assert!(stalled > 1e-6, "{stalled}");
        let found = solve(f, low, high, 1e-9);
        println!(
            "edge: 8 regula falsi steps off by {stalled:e} m; {} evaluations, off by {:e} m",
            found.evaluations,
            (found.end.at - reference).abs()
        );
        assert!((found.end.at - reference).abs() <= 2e-9, "{:?}", found.end);
        assert!(found.evaluations <= 28);
    }

    /// On smooth functions it converges superlinearly, to the same root as a fully converged
    /// search, and a bracket end that is the root is taken without an evaluation.
    #[test]
    fn on_smooth_functions_it_finds_the_same_root_in_few_evaluations() {
        let cases: [(&dyn Fn(f64) -> f64, f64); 3] = [
            (&|s: f64| s - 0.001, 0.001),
            (&|s: f64| (s - 0.002) * (1.0 + 30.0 * s * s), 0.002),
            (&|s: f64| (40.0 * (s - 0.003)).sinh(), 0.003),
        ];
        for (f, root) in cases {
            let found = solve(f, -0.011, 0.011, 1e-9);
            println!(
                "smooth: {} evaluations, off by {:e}",
                found.evaluations,
                found.end.at - root
            );
            assert!((found.end.at - root).abs() <= 1e-12, "{:?}", found.end);
            assert!(found.evaluations <= 8, "{}", found.evaluations);
        }
        let at_end = solve(|s| s - 0.011, -0.011, 0.011, 1e-9);
        assert_eq!((at_end.end.at, at_end.evaluations), (0.011, 0));
    }
}
