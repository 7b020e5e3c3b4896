//! The rough ground's own samplers of its periodic Catmull-Rom surface (the same surface as
//! `bicubic.rs`'s `GridView` with periodic edges, which the dense contact search and the PSD
//! checks sample): the height alone (the wheel-clearance check and the outputs read it once per
//! wheel and evaluation) and the height with first and second derivatives (the curved contact's
//! Newton, `surface.rs`). Both are specialized to the power-of-two period: one wrap per axis,
//! the node indices by a mask, and the rows read as slices away from the seam.

use super::RoughGround;
use crate::model::terrain::bicubic::wrap;
use crate::model::terrain::field::CurvedSample;

const N: usize = RoughGround::NODES_PER_SIDE;
const MASK: usize = N - 1;

/// The cell and the fraction across it of grid coordinate `u` on the periodic axis.
#[inline(always)]
pub(super) fn locate(u: f64) -> (usize, f64) {
    if let Some(floor) = exact_floor(u) {
        // u − ⌊u⌋ is exact below 2⁵²; the two's-complement mask is the Euclidean remainder.
        return ((floor as usize) & MASK, u - floor as f64);
    }
    // Huge or non-finite (the layer's queries are finite for every input: NaN reads node 0).
    let u = if u.is_finite() { u } else { 0.0 };
    let wrapped = wrap(u, N);
    // wrap can round up to N itself for a tiny negative u.
    let wrapped = if wrapped >= N as f64 { 0.0 } else { wrapped };
    let base = wrapped as usize;
    (base & MASK, wrapped - base as f64)
}

/// ⌊u⌋ for |u| < 2⁵² (where the truncation is exact), without libm's `floor`; `None` beyond
/// and for NaN.
#[inline(always)]
pub(super) fn exact_floor(u: f64) -> Option<i64> {
    // Also false for NaN.
    let in_range = u.abs() < 4_503_599_627_370_496.0;
    if !in_range {
        return None;
    }
    let truncated = u as i64;
    Some(if truncated as f64 > u {
        truncated - 1
    } else {
        truncated
    })
}

/// The Catmull-Rom value weights at t.
#[inline(always)]
fn value_weights(t: f64) -> [f64; 4] {
    let t2 = t * t;
    let t3 = t2 * t;
    [
        0.5 * (-t + 2.0 * t2 - t3),
        0.5 * (2.0 - 5.0 * t2 + 3.0 * t3),
        0.5 * (t + 4.0 * t2 - 3.0 * t3),
        0.5 * (-t2 + t3),
    ]
}

/// The first-derivative weights at t (per grid unit).
#[inline(always)]
fn first_weights(t: f64) -> [f64; 4] {
    let t2 = t * t;
    [
        0.5 * (-1.0 + 4.0 * t - 3.0 * t2),
        0.5 * (-10.0 * t + 9.0 * t2),
        0.5 * (1.0 + 8.0 * t - 9.0 * t2),
        0.5 * (-2.0 * t + 3.0 * t2),
    ]
}

/// The second-derivative weights at t (per grid unit²).
#[inline(always)]
fn second_weights(t: f64) -> [f64; 4] {
    [2.0 - 3.0 * t, -5.0 + 9.0 * t, 4.0 - 9.0 * t, -1.0 + 3.0 * t]
}

/// The four nodes of row `row` (already masked) from column `base − 1` on, periodic.
#[inline(always)]
fn row_nodes(heights: &[f32], row: usize, base: usize) -> [f64; 4] {
    let start = row * N;
    if base >= 1 && base + 2 < N {
        if let Some(&[a, b, c, d]) = heights.get(start + base - 1..start + base + 3) {
            return [a.into(), b.into(), c.into(), d.into()];
        }
    }
    [N - 1, 0, 1, 2].map(|offset| {
        heights
            .get(start + ((base + offset) & MASK))
            .map_or(0.0, |&h| f64::from(h))
    })
}

/// The four stencil rows (masked) from row `base − 1` on.
#[inline(always)]
fn stencil_rows(base: usize) -> [usize; 4] {
    [N - 1, 0, 1, 2].map(|offset| (base + offset) & MASK)
}

/// The height at grid coordinates (u, v) of the N² `heights`.
pub(super) fn height(heights: &[f32], u: f64, v: f64) -> f64 {
    let (column, t) = locate(u);
    let (row, w) = locate(v);
    let along_x = value_weights(t);
    let along_y = value_weights(w);
    let mut height = 0.0;
    for (row, weight_y) in stencil_rows(row).into_iter().zip(along_y) {
        let nodes = row_nodes(heights, row, column);
        let value = along_x[0] * nodes[0]
            + along_x[1] * nodes[1]
            + along_x[2] * nodes[2]
            + along_x[3] * nodes[3];
        height += weight_y * value;
    }
    height
}

/// Height, slopes and second derivatives (per grid unit) at grid coordinates (u, v).
pub(super) fn curved(heights: &[f32], u: f64, v: f64) -> CurvedSample {
    let (column, t) = locate(u);
    let (row, w) = locate(v);
    let (value_x, first_x, second_x) = (value_weights(t), first_weights(t), second_weights(t));
    let [r0, r1, r2, r3] = stencil_rows(row).map(|row| row_nodes(heights, row, column));
    // Along x, for each row: the value, the first and the second derivative.
    let along = |weights: [f64; 4]| -> [f64; 4] {
        [r0, r1, r2, r3].map(|nodes| {
            weights[0] * nodes[0]
                + weights[1] * nodes[1]
                + weights[2] * nodes[2]
                + weights[3] * nodes[3]
        })
    };
    let (value, first, second) = (along(value_x), along(first_x), along(second_x));
    let across = |weights: [f64; 4], rows: [f64; 4]| {
        weights[0] * rows[0] + weights[1] * rows[1] + weights[2] * rows[2] + weights[3] * rows[3]
    };
    let (value_y, first_y, second_y) = (value_weights(w), first_weights(w), second_weights(w));
    CurvedSample {
        height: across(value_y, value),
        slope_x: across(value_y, first),
        slope_y: across(first_y, value),
        curvature_xx: across(value_y, second),
        curvature_xy: across(first_y, first),
        curvature_yy: across(second_y, value),
        // Grid units from the point to its cell's nearest edge.
        smooth_reach: t.min(1.0 - t).min(w.min(1.0 - w)),
    }
}
