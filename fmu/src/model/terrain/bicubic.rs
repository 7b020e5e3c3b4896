//! Bicubic (Catmull-Rom) interpolation of a regular grid of heights, with the slopes.
//!
//! Cubic convolution with a = −1/2 (Keys, "Cubic convolution interpolation for digital image
//! processing", IEEE Trans. ASSP 29(6), 1981) passes through every node, reproduces quadratics,
//! and its tensor product is C¹: heights and slopes are continuous, so the tyre contact's normal
//! does not jump at cell edges (bilinear interpolation would make it jump at every cell line).
//! The grid layers differ only in what lies beyond their nodes ([`Edges`]).

use super::field::{CurvedSample, SurfaceSample};

/// How an axis continues beyond its nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Edges {
    /// The nodes repeat with period n (a seamlessly tiling field).
    Periodic,
    /// Outside [0, n − 1] the edge value is kept; the ghost nodes of the interpolation mirror the
    /// interior about the edge node, so that the slope across the edge is zero there and the
    /// surface stays C¹ where it meets its flat continuation.
    MirroredEdge,
}

/// A row-major grid of `columns × rows` heights (`heights[row · columns + column]`, column along
/// x, row along y), node spacing 1 in grid units.
#[derive(Debug, Clone, Copy)]
pub(crate) struct GridView<'a, T> {
    pub heights: &'a [T],
    pub columns: usize,
    pub rows: usize,
    pub edges: Edges,
}

/// One axis's interpolation stencil: the four node indices and the weights of the value, of
/// its derivative (per grid unit) and of its second derivative (per grid unit²), and how far
/// (grid units) the point is from the nearest line where the second derivative jumps.
struct Stencil {
    nodes: [usize; 4],
    value: [f64; 4],
    derivative: [f64; 4],
    second: [f64; 4],
    reach: f64,
}

impl Stencil {
    /// The stencil at grid coordinate `u` on an axis of `n ≥ 1` nodes, or `None` for `n = 0`.
    fn new(u: f64, n: usize, edges: Edges) -> Option<Stencil> {
        if n == 0 {
            return None;
        }
        // The trait promises finite answers: a non-finite coordinate reads the first node.
        let u = if u.is_finite() { u } else { 0.0 };
        let raw = u;
        let last = (n - 1) as f64;
        let (u, clamped) = match edges {
            Edges::Periodic => {
                let wrapped = wrap(u, n);
                // rem_euclid can round up to n itself for a tiny negative u.
                (if wrapped >= n as f64 { 0.0 } else { wrapped }, false)
            }
            Edges::MirroredEdge => {
                if u <= 0.0 {
                    (0.0, u < 0.0)
                } else if u >= last {
                    (last, u > last)
                } else {
                    (u, false)
                }
            }
        };
        // u ∈ [0, n) here, so the truncation is the floor (exact; `f64::floor` is a libm call on
        // the x86-64 baseline, and this runs for every tyre-section sample).
        let base = u as i64;
        let t = u - base as f64;
        let index = |offset: i64| -> usize { node_index(base + offset, n, edges) };
        let nodes = [index(-1), index(0), index(1), index(2)];
        let t2 = t * t;
        let t3 = t2 * t;
        // Catmull-Rom basis: p(t) = ½[2p1 + (p2 − p0)t + (2p0 − 5p1 + 4p2 − p3)t² + (3p1 − p0 − 3p2 + p3)t³].
        let value = [
            0.5 * (-t + 2.0 * t2 - t3),
            0.5 * (2.0 - 5.0 * t2 + 3.0 * t3),
            0.5 * (t + 4.0 * t2 - 3.0 * t3),
            0.5 * (-t2 + t3),
        ];
        let derivative = if clamped {
            // Beyond the edge the layer keeps its edge value: no slope across it.
            [0.0; 4]
        } else {
            [
                0.5 * (-1.0 + 4.0 * t - 3.0 * t2),
                0.5 * (-10.0 * t + 9.0 * t2),
                0.5 * (1.0 + 8.0 * t - 9.0 * t2),
                0.5 * (-2.0 * t + 3.0 * t2),
            ]
        };
        // At a node line the second derivative jumps: it is the cell's on the side of the
        // larger coordinate (t = 0 of the cell starting there), and at the last node and
        // beyond, the edge value's continuation's, 0 (also of a periodic axis' seam: none).
        let beyond_last = matches!(edges, Edges::MirroredEdge) && u >= last;
        let second = if clamped || beyond_last {
            [0.0; 4]
        } else {
            [2.0 - 3.0 * t, -5.0 + 9.0 * t, 4.0 - 9.0 * t, -1.0 + 3.0 * t]
        };
        let reach = if clamped {
            // Beyond the edge (u was moved onto it): the distance back to the edge line.
            (raw - u).abs()
        } else {
            t.min(1.0 - t)
        };
        Some(Stencil {
            nodes,
            value,
            derivative,
            second,
            reach,
        })
    }
}

/// `u.rem_euclid(n)`, bit for bit. For a power-of-two `n` (the rough ground's 1024 nodes)
/// without `fmod`: u/n and k·n are then exact, so u − ⌊u/n⌋·n is one rounding of the exact
/// Euclidean remainder, which is what `rem_euclid` returns (fmod is exact; a negative remainder
/// plus n is rounded once). Other `n` take `rem_euclid` itself.
#[inline]
pub(crate) fn wrap(u: f64, n: usize) -> f64 {
    let period = n as f64;
    if n.is_power_of_two() && u.abs() < 4503599627370496.0 {
        // |u| < 2⁵²: the quotient's truncation is exact, and the floor is it or one below.
        let quotient = u / period;
        let truncated = quotient as i64 as f64;
        let floor = if truncated > quotient {
            truncated - 1.0
        } else {
            truncated
        };
        let remainder = u - floor * period;
        // fmod's zero has the sign of u, and rem_euclid keeps it.
        if remainder == 0.0 {
            0.0_f64.copysign(u)
        } else {
            remainder
        }
    } else {
        u.rem_euclid(period)
    }
}

/// The node that stands for index `i` (possibly outside [0, n)) on an axis of `n ≥ 1` nodes.
#[inline]
fn node_index(i: i64, n: usize, edges: Edges) -> usize {
    let n_signed = n as i64;
    let mapped = match edges {
        // A power-of-two period (the rough ground's 1024 nodes): the two's-complement mask is
        // the Euclidean remainder, without a division.
        Edges::Periodic if n.is_power_of_two() => i & (n_signed - 1),
        Edges::Periodic => i.rem_euclid(n_signed),
        Edges::MirroredEdge => {
            let mirrored = if i < 0 {
                -i
            } else if i >= n_signed {
                2 * (n_signed - 1) - i
            } else {
                i
            };
            // A one- or two-node axis has no interior to mirror far enough.
            mirrored.clamp(0, n_signed - 1)
        }
    };
    mapped as usize
}

/// Σₖ |cₖ(t)| ≤ this for every t ∈ [0, 1], where the stencil's first derivative is
/// Σᵢ w′ᵢ(t)·pᵢ = Σₖ cₖ(t)·(pₖ₊₁ − pₖ) (c₀ = −w′₀, c₁ = −w′₀ − w′₁, c₂ = w′₃; the largest sum,
/// at t = ½, is 0.125 + 1.25 + 0.125; a test checks it over the cell).
pub(crate) const FIRST_DIFFERENCE_WEIGHT_SUM: f64 = 1.5;

/// The largest |p(t)| over t ∈ [0, 1] of the Catmull-Rom cubic through `nodes` (p(0) = nodes[1],
/// p(1) = nodes[2]): at an end or where p′ = 0.
pub(crate) fn catmull_rom_abs_max(nodes: [f64; 4]) -> f64 {
    let [a0, a1, a2, a3] = nodes;
    let c1 = 0.5 * (a2 - a0);
    let c2 = 0.5 * (2.0 * a0 - 5.0 * a1 + 4.0 * a2 - a3);
    let c3 = 0.5 * (3.0 * a1 - a0 - 3.0 * a2 + a3);
    let at = |t: f64| a1 + t * (c1 + t * (c2 + t * c3));
    let mut largest = a1.abs().max(a2.abs());
    // p′(t) = c1 + 2·c2·t + 3·c3·t².
    let (qa, qb, qc) = (3.0 * c3, 2.0 * c2, c1);
    let mut consider = |t: f64| {
        if t > 0.0 && t < 1.0 {
            largest = largest.max(at(t).abs());
        }
    };
    if qa.abs() > 1e-12 * (qb.abs() + qc.abs()) {
        let discriminant = qb * qb - 4.0 * qa * qc;
        if discriminant >= 0.0 {
            let root = discriminant.sqrt();
            consider((-qb + root) / (2.0 * qa));
            consider((-qb - root) / (2.0 * qa));
        }
    } else if qb != 0.0 {
        consider(-qc / qb);
    }
    largest
}

impl<T: Copy + Into<f64>> GridView<'_, T> {
    /// Height and slopes (per grid unit) at grid coordinates (u, v); zero for an empty grid.
    pub fn sample(&self, u: f64, v: f64) -> SurfaceSample {
        let (Some(along_x), Some(along_y)) = (
            Stencil::new(u, self.columns, self.edges),
            Stencil::new(v, self.rows, self.edges),
        ) else {
            return SurfaceSample::default();
        };
        let mut sample = SurfaceSample::default();
        for ((&row, &weight_y), &derivative_y) in along_y
            .nodes
            .iter()
            .zip(&along_y.value)
            .zip(&along_y.derivative)
        {
            let nodes = self.row_nodes(row, &along_x);
            let mut row_value = 0.0;
            let mut row_slope = 0.0;
            for ((&node, &weight_x), &derivative_x) in
                nodes.iter().zip(&along_x.value).zip(&along_x.derivative)
            {
                row_value += weight_x * node;
                row_slope += derivative_x * node;
            }
            sample.height += weight_y * row_value;
            sample.slope_x += weight_y * row_slope;
            sample.slope_y += derivative_y * row_value;
        }
        sample
    }

    /// The four nodes of `row` under the stencil `along_x`. Away from a wrap or an edge the
    /// four columns are adjacent: one slice (one bounds check instead of four); the same nodes
    /// in the same order either way.
    #[inline(always)]
    fn row_nodes(&self, row: usize, along_x: &Stencil) -> [f64; 4] {
        let row_start = row * self.columns;
        let [first_column, .., last_column] = along_x.nodes;
        let adjacent = last_column == first_column + 3;
        match self
            .heights
            .get(row_start + first_column..row_start + first_column + 4)
            .filter(|_| adjacent)
        {
            Some(&[a, b, c, d]) => [a.into(), b.into(), c.into(), d.into()],
            _ => along_x.nodes.map(|column| {
                self.heights
                    .get(row_start + column)
                    .copied()
                    .map_or(0.0, Into::into)
            }),
        }
    }

    /// Height, slopes and second derivatives (per grid unit and unit²) at grid coordinates
    /// (u, v), and the distance (grid units) to the nearest node line, where the second
    /// derivatives jump (Catmull-Rom is C¹: on a node line they are the cell's on the side of
    /// the larger coordinate, see `Stencil::new`); zero for an empty grid.
    pub fn curved(&self, u: f64, v: f64) -> CurvedSample {
        let (Some(along_x), Some(along_y)) = (
            Stencil::new(u, self.columns, self.edges),
            Stencil::new(v, self.rows, self.edges),
        ) else {
            return CurvedSample::default();
        };
        let mut sample = CurvedSample {
            smooth_reach: along_x.reach.min(along_y.reach),
            ..CurvedSample::default()
        };
        for (((&row, &weight), &derivative), &curvature) in along_y
            .nodes
            .iter()
            .zip(&along_y.value)
            .zip(&along_y.derivative)
            .zip(&along_y.second)
        {
            let nodes = self.row_nodes(row, &along_x);
            let along = |weights: &[f64; 4]| -> f64 {
                weights.iter().zip(&nodes).map(|(w, z)| w * z).sum()
            };
            let (value, first, second) = (
                along(&along_x.value),
                along(&along_x.derivative),
                along(&along_x.second),
            );
            sample.height += weight * value;
            sample.slope_x += weight * first;
            sample.slope_y += derivative * value;
            sample.curvature_xx += weight * second;
            sample.curvature_xy += derivative * first;
            sample.curvature_yy += curvature * value;
        }
        sample
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The division-free periodic wrap and node index are `rem_euclid`'s, bit for bit.
    #[test]
    fn the_fast_periodic_wrap_is_rem_euclid_bit_for_bit() {
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let specials = [
            0.0,
            -0.0,
            -1e-300,
            -1e-17,
            1e-17,
            1_023.999_999_999_999_9,
            1024.0,
            -1024.0,
            -2048.5,
            4.5e15,
            -4.5e15,
            1e300,
            -1e300,
        ];
        for n in [1_usize, 2, 1024, 1000, 7] {
            let period = n as f64;
            for &u in &specials {
                assert_eq!(
                    wrap(u, n).to_bits(),
                    u.rem_euclid(period).to_bits(),
                    "{u} mod {n}"
                );
            }
            for _ in 0..100_000 {
                let bits = next();
                // Uniform over ±3n and over the whole exponent range.
                let uniform = ((bits >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 6.0 * period;
                let any = f64::from_bits(bits);
                for u in [uniform, any] {
                    if u.is_finite() {
                        assert_eq!(
                            wrap(u, n).to_bits(),
                            u.rem_euclid(period).to_bits(),
                            "{u} mod {n}"
                        );
                    }
                }
                let i = (bits % (4 * n as u64 + 8)) as i64 - 2 * n as i64 - 4;
                assert_eq!(
                    node_index(i, n, Edges::Periodic),
                    i.rem_euclid(n as i64) as usize,
                    "{i} mod {n}"
                );
            }
        }
    }

    fn view(heights: &[f64], columns: usize, rows: usize, edges: Edges) -> GridView<'_, f64> {
        GridView {
            heights,
            columns,
            rows,
            edges,
        }
    }

    #[test]
    fn passes_through_every_node_and_reproduces_a_quadratic() {
        let (columns, rows) = (7, 5);
        let quadratic = |x: f64, y: f64| 0.3 + 0.2 * x - 0.1 * y + 0.05 * x * x - 0.02 * x * y;
        let heights: Vec<f64> = (0..rows)
            .flat_map(|r| (0..columns).map(move |c| quadratic(c as f64, r as f64)))
            .collect();
        let grid = view(&heights, columns, rows, Edges::MirroredEdge);
        for r in 0..rows {
            for c in 0..columns {
                let s = grid.sample(c as f64, r as f64);
                assert_eq!(s.height, heights[r * columns + c], "node ({c}, {r})");
            }
        }
        // Away from the mirrored edge cells, a quadratic is reproduced with its slopes.
        for &(u, v) in &[(2.3, 1.7), (3.5, 2.5), (4.9, 1.1)] {
            let s = grid.sample(u, v);
            assert!((s.height - quadratic(u, v)).abs() < 1e-12);
            assert!((s.slope_x - (0.2 + 0.1 * u - 0.02 * v)).abs() < 1e-12);
            assert!((s.slope_y - (-0.1 - 0.02 * u)).abs() < 1e-12);
        }
    }

    #[test]
    fn slopes_are_the_derivative_of_the_height_and_continuous_across_cells() {
        let heights: Vec<f64> = (0..36).map(|i| ((i * 7919) % 13) as f64 * 0.01).collect();
        for edges in [Edges::Periodic, Edges::MirroredEdge] {
            let grid = view(&heights, 6, 6, edges);
            let h = 1e-6;
            for &(u, v) in &[
                (1.3, 2.6),
                (2.0 - 1e-9, 3.2),
                (2.0 + 1e-9, 3.2),
                (0.5, 4.999),
            ] {
                let s = grid.sample(u, v);
                let dx = (grid.sample(u + h, v).height - grid.sample(u - h, v).height) / (2.0 * h);
                let dy = (grid.sample(u, v + h).height - grid.sample(u, v - h).height) / (2.0 * h);
                assert!((s.slope_x - dx).abs() < 1e-6, "{edges:?} ({u}, {v})");
                assert!((s.slope_y - dy).abs() < 1e-6, "{edges:?} ({u}, {v})");
            }
            let left = grid.sample(3.0 - 1e-12, 2.4);
            let right = grid.sample(3.0 + 1e-12, 2.4);
            assert!((left.slope_x - right.slope_x).abs() < 1e-9);
        }
    }

    #[test]
    fn the_derivative_bound_constants_hold_over_the_cell() {
        let mut largest = 0.0_f64;
        for k in 0..=10_000 {
            let t = f64::from(k) / 10_000.0;
            let w = [
                0.5 * (-1.0 + 4.0 * t - 3.0 * t * t),
                0.5 * (-10.0 * t + 9.0 * t * t),
                0.5 * (1.0 + 8.0 * t - 9.0 * t * t),
                0.5 * (-2.0 * t + 3.0 * t * t),
            ];
            let c = [-w[0], -w[0] - w[1], w[3]];
            largest = largest.max(c.iter().map(|c| c.abs()).sum());
        }
        assert!(largest <= FIRST_DIFFERENCE_WEIGHT_SUM + 1e-12, "{largest}");
        assert!(largest > FIRST_DIFFERENCE_WEIGHT_SUM - 1e-6, "{largest}");
        // The cubic's largest magnitude, against a fine scan.
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        for _ in 0..2000 {
            let mut node = || {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            let nodes = [node(), node(), node(), node()];
            let [a0, a1, a2, a3] = nodes;
            let scanned = (0..=2000)
                .map(|k| {
                    let t = f64::from(k) / 2000.0;
                    let value = 0.5
                        * (2.0 * a1
                            + (a2 - a0) * t
                            + (2.0 * a0 - 5.0 * a1 + 4.0 * a2 - a3) * t * t
                            + (3.0 * a1 - a0 - 3.0 * a2 + a3) * t * t * t);
                    value.abs()
                })
                .fold(0.0, f64::max);
            let exact = catmull_rom_abs_max(nodes);
            assert!(
                exact >= scanned - 1e-15 && exact <= scanned + 1e-6,
                "{nodes:?}"
            );
        }
    }

    #[test]
    fn periodic_axes_wrap_seamlessly() {
        let heights: Vec<f64> = (0..16).map(|i| (i as f64 * 0.7).sin()).collect();
        let grid = view(&heights, 4, 4, Edges::Periodic);
        for &(u, v) in &[(0.3, 0.9), (3.7, 2.2)] {
            let a = grid.sample(u, v);
            let b = grid.sample(u + 4.0, v - 8.0);
            assert!((a.height - b.height).abs() < 1e-12);
            assert!((a.slope_x - b.slope_x).abs() < 1e-12);
        }
        // Across the seam the surface is as smooth as anywhere.
        let before = grid.sample(4.0 - 1e-9, 1.5);
        let after = grid.sample(1e-9, 1.5);
        assert!((before.height - after.height).abs() < 1e-8);
        assert!((before.slope_x - after.slope_x).abs() < 1e-7);
    }

    #[test]
    fn mirrored_edges_keep_the_edge_value_with_a_continuous_slope() {
        let heights: Vec<f64> = (0..12).map(|i| i as f64 * 0.1 + (i % 3) as f64).collect();
        let grid = view(&heights, 4, 3, Edges::MirroredEdge);
        let at_edge = grid.sample(3.0, 1.4);
        assert_eq!(at_edge.slope_x, 0.0, "zero slope across the edge node");
        let beyond = grid.sample(50.0, 1.4);
        assert_eq!(beyond.height, at_edge.height);
        assert_eq!(beyond.slope_x, 0.0);
        assert!((beyond.slope_y - at_edge.slope_y).abs() < 1e-12);
        let just_inside = grid.sample(3.0 - 1e-7, 1.4);
        assert!(just_inside.slope_x.abs() < 1e-5);
        let corner = grid.sample(-5.0, -5.0);
        assert_eq!(corner.height, heights[0]);
        assert_eq!((corner.slope_x, corner.slope_y), (0.0, 0.0));
    }

    #[test]
    fn tiny_and_empty_grids_answer_finite_values() {
        let one = [0.25];
        let s = view(&one, 1, 1, Edges::MirroredEdge).sample(3.0, -2.0);
        assert_eq!(s.height, 0.25);
        let two = [0.0, 1.0];
        let s = view(&two, 2, 1, Edges::MirroredEdge).sample(0.5, 7.0);
        assert_eq!(s.height, 0.5);
        assert_eq!(
            view(&[], 0, 0, Edges::Periodic).sample(1.0, 1.0),
            SurfaceSample::default()
        );
    }
}
