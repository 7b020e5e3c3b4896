//! The ground ahead and under the vehicle, mapped from the chassis' terrain scanner (issue 18).
//!
//! Each sample brings 16 heights per wheel track (`scanner.left/right.height[k]`, world z), at
//! d_k = `scanner.range`·(k − 1)/15 ahead of the front wheel on that side, along the heading. The
//! map files them against the path coordinate u (m along J's path, the `distance` input): point
//! k lies at u = distance + x_F + d_k, x_F = `geometry.frontAxle.x`, the front axle's lead over J
//! in the design pose. The reference places every wheel in the design pose too (MODEL.md §7.4 c:
//! the front wheel at distance + x_F, leg i's at distance + x_i), so the ground filed under the
//! front wheel is exactly where the reference looks for it. (Correcting the lead for the front
//! frame's pitch, x_F·cos θ_F + z_F·sin θ_F, moves the filed points by up to 9 cm while the front
//! frame noses over the obstacle at 2 m/s, against a reference that cannot know the future pitch;
//! it cut V1's peak by 0.7-1.3 points less.) Driving straight, every wheel on that side later
//! rolls over the same u.
//!
//! The map is a ring of nodes [`SPACING`] apart per track, each the weighted mean of every height
//! filed near it: a point adds to its two neighbouring nodes with linear weights (the points
//! sweep the ground as the vehicle moves, 3 mm per 7.5 ms step at 0.42 m/s, so every node gets
//! tens of direct hits: the mean also averages the scanner's noise), and the straight line
//! between consecutive points of a scan adds with a weight of [`INTERPOLATION_WEIGHT`], so that
//! a node between the points of the first scans has a value before any point reaches it, and
//! direct hits dominate once they exist. A node never scanned (behind the first scan, or ahead of
//! the range) reads the least-squares line through the first scan on its side: the ground at
//! the start is taken to continue as the scanner first saw it.
//!
//! The cost of a sample is bounded by the parameters only (the points' spacing over the node
//! spacing), never by the value of `distance`: nodes are addressed by index modulo the ring, and
//! a slot holding another node is simply reset.

use serde::{Deserialize, Serialize};

use crate::model::chassis::SCANNER_POINTS;

/// Node spacing of the map (m).
pub const SPACING: f64 = 0.005;
/// How far behind the newest scanned node the ring reaches (m), beyond the scanner's range: the
/// rear legs' wheels trail the front axle by 2.90 m, plus a tyre radius and the planning window.
pub const BEHIND: f64 = 8.0;
/// Largest |path coordinate| the map files or reads (m): node indices stay exact integers in an
/// f64 far beyond it. A vehicle past it (after 10⁹ km) maps nothing new; reads are clamped.
pub const MAX_PATH: f64 = 1e12;

/// Largest |height| filed (m): a scan beyond it on a track is not terrain (a broken input), and
/// its sums could overflow.
pub const MAX_HEIGHT: f64 = 1e6;

/// Weight of the straight line between a scan's consecutive points, against 1 for a point.
pub const INTERPOLATION_WEIGHT: f64 = 1e-4;

/// One node of the ring: which node it holds, and the weighted sums of the heights filed to it
/// and of their positions (relative to the node): the node stands for the point (ū, h̄), the
/// weighted mean position and height, which lies on any straight ground exactly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Slot {
    node: i64,
    sum: f64,
    offset_sum: f64,
    weight: f64,
}

impl Slot {
    const EMPTY: Slot = Slot {
        node: i64::MIN,
        sum: 0.0,
        offset_sum: 0.0,
        weight: 0.0,
    };

    /// Files `height` at u to node `node` with `weight` (the slot reset if it held another).
    fn add(&mut self, node: i64, u: f64, height: f64, weight: f64) {
        if self.node != node {
            *self = Slot {
                node,
                ..Slot::EMPTY
            };
        }
        self.sum += weight * height;
        self.offset_sum += weight * (u - node as f64 * SPACING);
        self.weight += weight;
    }
}

/// The mapped ground of both wheel tracks (0 left, 1 right).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScanMap {
    range: f64,
    front_axle_x: f64,
    tracks: [Vec<Slot>; 2],
    /// Per track, height = a + b·u from the first scan (None before it).
    trend: Option<[(f64, f64); 2]>,
}

/// Least-squares line (a, b) of height = a + b·u through the points.
fn line_fit(points: &[(f64, f64)]) -> (f64, f64) {
    let n = points.len() as f64;
    if n == 0.0 {
        return (0.0, 0.0);
    }
    let mean_u = points.iter().map(|p| p.0).sum::<f64>() / n;
    let mean_h = points.iter().map(|p| p.1).sum::<f64>() / n;
    let (mut suu, mut suh) = (0.0, 0.0);
    for (u, h) in points {
        suu += (u - mean_u) * (u - mean_u);
        suh += (u - mean_u) * (h - mean_h);
    }
    let slope = if suu > 0.0 { suh / suu } else { 0.0 };
    (mean_h - slope * mean_u, slope)
}

/// u within ±[`MAX_PATH`] (0 for NaN).
fn clamp_path(u: f64) -> f64 {
    if u.is_nan() {
        0.0
    } else {
        u.clamp(-MAX_PATH, MAX_PATH)
    }
}

/// The node index nearest below u (saturating for huge or non-finite u): ⌊u/SPACING⌋, by the
/// truncating conversion corrected downwards for negative fractions, which equals `floor` (as
/// i64, NaN 0) for every f64 and needs no library call on a processor without a rounding
/// instruction (the preview takes some 500 per sample).
fn node_below(u: f64) -> i64 {
    let x = u / SPACING;
    let truncated = x as i64;
    if (truncated as f64) > x {
        truncated.saturating_sub(1)
    } else {
        truncated
    }
}

impl ScanMap {
    pub fn new(range: f64, front_axle_x: f64) -> Self {
        let capacity = ((range + BEHIND) / SPACING).ceil() as usize + 2;
        Self {
            range,
            front_axle_x,
            tracks: [vec![Slot::EMPTY; capacity], vec![Slot::EMPTY; capacity]],
            trend: None,
        }
    }

    /// Whether a scan has been filed.
    pub fn has_scans(&self) -> bool {
        self.trend.is_some()
    }

    /// Path coordinate of each scan point at the sample (m).
    fn point_positions(&self, distance: f64) -> [f64; SCANNER_POINTS] {
        std::array::from_fn(|k| {
            distance + self.front_axle_x + self.range * k as f64 / (SCANNER_POINTS - 1) as f64
        })
    }

    fn add(&mut self, track: usize, node: i64, u: f64, height: f64, weight: f64) {
        let Some(slots) = self.tracks.get_mut(track) else {
            return;
        };
        let capacity = slots.len() as i64;
        if capacity == 0 {
            return;
        }
        if let Some(slot) = slots.get_mut(node.rem_euclid(capacity) as usize) {
            slot.add(node, u, height, weight);
        }
    }

    /// Files one sample's scan (`left`, `right`: the 16 heights each, point 1 first).
    pub fn record(
        &mut self,
        distance: f64,
        left: &[f64; SCANNER_POINTS],
        right: &[f64; SCANNER_POINTS],
    ) {
        let positions = self.point_positions(distance);
        if !positions.iter().all(|u| u.abs() < MAX_PATH) {
            return;
        }
        for (track, heights) in [left, right].into_iter().enumerate() {
            if !heights.iter().all(|h| h.abs() <= MAX_HEIGHT) {
                continue;
            }
            for (&u, &height) in positions.iter().zip(heights) {
                let below = node_below(u);
                let share = u / SPACING - below as f64;
                self.add(track, below, u, height, 1.0 - share);
                self.add(track, below.saturating_add(1), u, height, share);
            }
            for (us, hs) in positions.windows(2).zip(heights.windows(2)) {
                let ([u0, u1], [h0, h1]) = (us, hs) else {
                    continue;
                };
                if u1 <= u0 {
                    // Rounded together (a distance beyond 1e15 m): nothing lies between.
                    continue;
                }
                let first = node_below(*u0).saturating_add(1);
                let last = node_below(*u1);
                let Some(slots) = self.tracks.get_mut(track) else {
                    continue;
                };
                let capacity = slots.len() as i64;
                if capacity == 0 || last < first {
                    continue;
                }
                // At most (range/15)/SPACING + 1 nodes (the points' spacing, a parameter), far
                // fewer than the ring holds: consecutive slots from the first node's on,
                // wrapping once at most, without a modulo per node.
                let count = last.saturating_sub(first).saturating_add(1).min(capacity);
                let start = (first.rem_euclid(capacity) as usize).min(slots.len());
                let (before_start, from_start) = slots.split_at_mut(start);
                let mut node = first;
                for slot in from_start
                    .iter_mut()
                    .chain(before_start)
                    .take(count as usize)
                {
                    let u = node as f64 * SPACING;
                    let along = ((u - u0) / (u1 - u0)).clamp(0.0, 1.0);
                    slot.add(node, u, h0 + along * (h1 - h0), INTERPOLATION_WEIGHT);
                    node = node.saturating_add(1);
                }
            }
        }
        if self.trend.is_none() {
            let fit = |heights: &[f64; SCANNER_POINTS]| {
                let points: Vec<(f64, f64)> = positions
                    .iter()
                    .zip(heights)
                    .map(|(&u, &h)| (u, if h.abs() <= MAX_HEIGHT { h } else { 0.0 }))
                    .collect();
                line_fit(&points)
            };
            self.trend = Some([fit(left), fit(right)]);
        }
    }

    /// The point (ū, h̄) node `node` of track `track` stands for: the weighted means of what was
    /// filed to it, or the node itself on the first scan's line if nothing was.
    fn node_point(&self, track: usize, node: i64) -> (f64, f64) {
        let at = node as f64 * SPACING;
        let mapped = self.tracks.get(track).and_then(|slots| {
            let capacity = slots.len() as i64;
            if capacity == 0 {
                return None;
            }
            slots
                .get(node.rem_euclid(capacity) as usize)
                .filter(|slot| slot.node == node && slot.weight > 0.0)
                .map(|slot| (at + slot.offset_sum / slot.weight, slot.sum / slot.weight))
        });
        mapped.unwrap_or_else(|| {
            let (a, b) = self
                .trend
                .and_then(|t| t.get(track).copied())
                .unwrap_or((0.0, 0.0));
            (at, a + b * at)
        })
    }

    /// The mapped ground height of track `track` at path coordinate u: linear between the
    /// points of the two nodes around u.
    pub fn height(&self, track: usize, u: f64) -> f64 {
        let u = clamp_path(u);
        let below = node_below(u);
        let (u0, h0) = self.node_point(track, below);
        let (u1, h1) = self.node_point(track, below.saturating_add(1));
        if u1 > u0 {
            h0 + (h1 - h0) * (u - u0) / (u1 - u0)
        } else {
            0.5 * (h0 + h1)
        }
    }

    /// Height of a rigid disk's centre of radius `radius` resting on the mapped profile of track
    /// `track` above path coordinate u: the largest node height + √(r² − (u_node − u)²) within
    /// reach (MODEL.md §6.3's envelope on the sampled profile). At most 2r/SPACING + 1 nodes.
    pub fn wheel_centre_envelope(&self, track: usize, u: f64, radius: f64) -> f64 {
        let u = clamp_path(u);
        let first = node_below(u - radius).saturating_add(1);
        let last = node_below(u + radius);
        let mut best = self.height(track, u) + radius;
        let mut node = first;
        while node <= last {
            let (at, height) = self.node_point(track, node);
            let dx = at - u;
            let reach = radius * radius - dx * dx;
            if reach > 0.0 {
                best = best.max(height + reach.sqrt());
            }
            node = node.saturating_add(1);
            if node == i64::MAX {
                break;
            }
        }
        best
    }
}

/// Most nodes a [`Profile`] copies out of the map: its ring's capacity (a window wider than the
/// ring reads the map directly). Bounds a profile's cost by the parameters, whatever the speed.
fn profile_limit(map: &ScanMap, track: usize) -> usize {
    map.tracks.get(track).map_or(0, Vec::len)
}

/// The node points of one track over a stretch of path, copied out of the ring once, so that
/// the many envelopes one request evaluates there (every sample of the planning window, see
/// `preview.rs`) read a plain slice instead of addressing the ring modulo its capacity and
/// dividing the sums per node each time. Its results are those of the map to the bit: the same
/// node points by the same arithmetic; a node outside the stretch is read from the map.
#[derive(Debug, Clone)]
pub struct Profile<'a> {
    map: &'a ScanMap,
    track: usize,
    /// Node index of `points[0]`.
    first: i64,
    points: Vec<(f64, f64)>,
    /// The largest height of each [`BLOCK`] consecutive points from `points[0]` on.
    block_tops: Vec<f64>,
}

/// Points per block of [`Profile::block_tops`].
const BLOCK: usize = 8;

impl<'a> Profile<'a> {
    /// The node points of `track` for every node a wheel of radius `radius` reads anywhere in
    /// [`from`, `to`] (m of path); empty (everything read from the map) when they are more than
    /// the ring holds or the bounds are not finite.
    pub fn new(map: &'a ScanMap, track: usize, from: f64, to: f64, radius: f64) -> Self {
        let mut profile = Self {
            map,
            track,
            first: 0,
            points: Vec::new(),
            block_tops: Vec::new(),
        };
        let (from, to) = (clamp_path(from - radius), clamp_path(to + radius));
        if !(from.is_finite() && to.is_finite() && from <= to) {
            return profile;
        }
        // One node of margin either side: `height` reads the nodes below and above u.
        let first = node_below(from).saturating_sub(1);
        let last = node_below(to).saturating_add(2);
        let Ok(count) = usize::try_from(last.saturating_sub(first).saturating_add(1)) else {
            return profile;
        };
        let Some(slots) = map.tracks.get(track) else {
            return profile;
        };
        if count > profile_limit(map, track) || slots.is_empty() {
            return profile;
        }
        let capacity = slots.len() as i64;
        let start = first.rem_euclid(capacity) as usize;
        let (a, b) = map
            .trend
            .and_then(|t| t.get(track).copied())
            .unwrap_or((0.0, 0.0));
        profile.first = first;
        profile.points.reserve(count);
        // The ring from the first node's slot on, wrapping once: no modulo per node.
        let ring = slots
            .get(start..)
            .unwrap_or_default()
            .iter()
            .chain(slots.get(..start).unwrap_or_default());
        let mut node = first;
        for slot in ring.take(count) {
            // As `ScanMap::node_point`.
            let at = node as f64 * SPACING;
            profile
                .points
                .push(if slot.node == node && slot.weight > 0.0 {
                    (at + slot.offset_sum / slot.weight, slot.sum / slot.weight)
                } else {
                    (at, a + b * at)
                });
            node = node.saturating_add(1);
        }
        profile.block_tops = profile
            .points
            .chunks(BLOCK)
            .map(|block| block.iter().fold(f64::NEG_INFINITY, |top, p| top.max(p.1)))
            .collect();
        profile
    }

    /// Where node `node` is in `points`, if the profile holds it.
    fn index(&self, node: i64) -> Option<usize> {
        let index = usize::try_from(node.checked_sub(self.first)?).ok()?;
        (index < self.points.len()).then_some(index)
    }

    /// The points of nodes `first..=last` if the profile holds them all.
    fn stretch(&self, first: i64, last: i64) -> Option<&[(f64, f64)]> {
        let begin = usize::try_from(first.checked_sub(self.first)?).ok()?;
        let end = usize::try_from(last.checked_sub(self.first)?).ok()?;
        self.points.get(begin..=end)
    }

    /// [`ScanMap::height`] of this track.
    pub fn height(&self, u: f64) -> f64 {
        let u = clamp_path(u);
        let below = node_below(u);
        let Some(&[(u0, h0), (u1, h1)]) = self.stretch(below, below.saturating_add(1)) else {
            return self.map.height(self.track, u);
        };
        if u1 > u0 {
            h0 + (h1 - h0) * (u - u0) / (u1 - u0)
        } else {
            0.5 * (h0 + h1)
        }
    }

    /// [`ScanMap::wheel_centre_envelope`] of this track, to the bit.
    pub fn wheel_centre_envelope(&self, u: f64, radius: f64) -> f64 {
        let u = clamp_path(u);
        let first = node_below(u - radius).saturating_add(1);
        let last = node_below(u + radius);
        let start = self.height(u) + radius;
        if last < first {
            return start;
        }
        let (Some(begin), Some(end)) = (self.index(first), self.index(last)) else {
            return self.map.wheel_centre_envelope(self.track, u, radius);
        };
        if start.is_nan() {
            return self.map.wheel_centre_envelope(self.track, u, radius);
        }
        // No node lifts the wheel above its height plus the largest root the loop can take,
        // √(r·r) rounded (the reach never exceeds r·r rounded, and the root and the sum round
        // monotonically): a node whose height plus that does not exceed the best so far cannot
        // change the maximum, and its root is not taken. On even ground that is most nodes.
        let root_bound = (radius * radius).sqrt();
        // The same holds for a whole block by its top height.
        let mut best = start;
        let mut index = begin;
        while index <= end {
            if index % BLOCK == 0 && index + BLOCK - 1 <= end {
                let top = self.block_tops.get(index / BLOCK).copied();
                if top.is_some_and(|top| top + root_bound <= best) {
                    index += BLOCK;
                    continue;
                }
            }
            let Some(&(at, height)) = self.points.get(index) else {
                break;
            };
            index += 1;
            if height + root_bound <= best {
                continue;
            }
            let dx = at - u;
            let reach = radius * radius - dx * dx;
            if reach > 0.0 {
                let candidate = height + reach.sqrt();
                // `best` is a number here, so this is `best.max(candidate)`.
                if candidate > best {
                    best = candidate;
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Files scans of `ground` (per track) while J drives from 0 to `end` in steps of `stride`.
    fn drive(
        map: &mut ScanMap,
        end: f64,
        stride: f64,
        ground: impl Fn(usize, f64) -> f64,
        noise: impl Fn(usize) -> f64,
    ) {
        let mut distance = 0.0;
        let mut sample = 0;
        while distance <= end {
            let positions = map.point_positions(distance);
            let left = std::array::from_fn(|k| ground(0, positions[k]) + noise(sample * 32 + k));
            let right =
                std::array::from_fn(|k| ground(1, positions[k]) + noise(sample * 32 + 16 + k));
            map.record(distance, &left, &right);
            distance += stride;
            sample += 1;
        }
    }

    fn step_at(u: f64) -> f64 {
        if (2.0..2.3).contains(&u) {
            0.1
        } else {
            0.0
        }
    }

    #[test]
    fn a_grade_is_mapped_exactly_and_continued_behind_the_first_scan() {
        let mut map = ScanMap::new(3.0, 0.8);
        let grade = |_: usize, u: f64| 0.1 * u + 0.5;
        drive(&mut map, 2.0, 0.003, grade, |_| 0.0);
        for u in [-3.0, -1.0, 0.5, 1.3, 2.5, 4.0, 5.7] {
            assert!((map.height(0, u) - grade(0, u)).abs() < 1e-9, "{u}");
        }
    }

    #[test]
    fn a_step_is_resolved_to_the_node_spacing_though_the_points_are_200_mm_apart() {
        let mut map = ScanMap::new(3.0, 0.8);
        drive(&mut map, 1.0, 0.003, |_, u| step_at(u), |_| 0.0);
        // Within the plateau and off it, away from the edges by a node spacing.
        for u in [2.02, 2.15, 2.28] {
            assert!(
                (map.height(0, u) - 0.1).abs() < 2e-3,
                "{u}: {}",
                map.height(0, u)
            );
        }
        for u in [1.9, 1.97, 2.33, 2.5] {
            assert!(map.height(0, u).abs() < 2e-3, "{u}: {}", map.height(0, u));
        }
        // The envelope of a 0.1785 m disk on it: the plateau plus r on top.
        let top = map.wheel_centre_envelope(0, 2.15, 0.1785);
        assert!((top - 0.2785).abs() < 2e-3, "{top}");
    }

    #[test]
    fn repeated_scans_average_the_noise() {
        let mut map = ScanMap::new(3.0, 0.8);
        // ±10 mm uniform noise (r.m.s. 5.8 mm) from a fixed sequence.
        let mut state = 1u64;
        let noise: Vec<f64> = (0..40_000)
            .map(|_| {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.02
            })
            .collect();
        drive(
            &mut map,
            2.0,
            0.003,
            |_, _| 0.0,
            |i| noise.get(i).copied().unwrap_or(0.0),
        );
        let errors: Vec<f64> = (100..300).map(|i| map.height(1, i as f64 * 0.01)).collect();
        let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
        let worst = errors.iter().fold(0.0_f64, |m, e| m.max(e.abs()));
        // One scan's r.m.s. is 5.8 mm; the map's is a third of it or less.
        assert!(rms < 1.9e-3, "{rms}");
        assert!(worst < 6e-3, "{worst}");
    }

    /// [`ScanMap::record`] as first written: every node filed through `add` (a modulo each).
    fn record_node_by_node(
        map: &mut ScanMap,
        distance: f64,
        left: &[f64; SCANNER_POINTS],
        right: &[f64; SCANNER_POINTS],
    ) {
        let positions = map.point_positions(distance);
        if !positions.iter().all(|u| u.abs() < MAX_PATH) {
            return;
        }
        for (track, heights) in [left, right].into_iter().enumerate() {
            if !heights.iter().all(|h| h.abs() <= MAX_HEIGHT) {
                continue;
            }
            for (&u, &height) in positions.iter().zip(heights) {
                let below = node_below(u);
                let share = u / SPACING - below as f64;
                map.add(track, below, u, height, 1.0 - share);
                map.add(track, below.saturating_add(1), u, height, share);
            }
            for (us, hs) in positions.windows(2).zip(heights.windows(2)) {
                let ([u0, u1], [h0, h1]) = (us, hs) else {
                    continue;
                };
                if u1 <= u0 {
                    continue;
                }
                for node in node_below(*u0) + 1..=node_below(*u1) {
                    let u = node as f64 * SPACING;
                    let along = ((u - u0) / (u1 - u0)).clamp(0.0, 1.0);
                    map.add(track, node, u, h0 + along * (h1 - h0), INTERPOLATION_WEIGHT);
                }
            }
        }
        if map.trend.is_none() {
            let fit = |heights: &[f64; SCANNER_POINTS]| {
                let points: Vec<(f64, f64)> = positions
                    .iter()
                    .zip(heights)
                    .map(|(&u, &h)| (u, h))
                    .collect();
                line_fit(&points)
            };
            map.trend = Some([fit(left), fit(right)]);
        }
    }

    #[test]
    fn the_map_files_every_node_as_node_by_node_filing_does() {
        let mut fast = ScanMap::new(3.0, 0.8);
        let mut oracle = fast.clone();
        // Through a wrap of the ring, from behind the origin.
        let mut distance = -1.3;
        let mut k = 0u32;
        while distance < 15.0 {
            let ground = |track: usize, point: usize| {
                0.1 * f64::from(k % 7) * (point as f64 + track as f64).sin()
            };
            let left = std::array::from_fn(|point| ground(0, point));
            let right = std::array::from_fn(|point| ground(1, point));
            fast.record(distance, &left, &right);
            record_node_by_node(&mut oracle, distance, &left, &right);
            distance += 0.0137;
            k += 1;
        }
        assert_eq!(format!("{fast:?}"), format!("{oracle:?}"));
        assert!(fast == oracle);
    }

    #[test]
    fn node_below_is_the_floor() {
        let mut state = 3u64;
        for _ in 0..100_000 {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let u = f64::from_bits(state);
            assert_eq!(node_below(u), (u / SPACING).floor() as i64, "{u:e}");
        }
        for u in [
            0.0,
            -0.0,
            SPACING,
            -SPACING,
            -1e-300,
            1e-300,
            0.0049999,
            -0.0050001,
            1e12,
            -1e12,
            9.3e16,
            -9.3e16,
            1e300,
            -1e300,
            f64::MAX,
            f64::MIN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ] {
            assert_eq!(node_below(u), (u / SPACING).floor() as i64, "{u:e}");
        }
    }

    #[test]
    fn a_profile_reads_the_map_to_the_bit() {
        let mut map = ScanMap::new(3.0, 0.8);
        let mut state = 7u64;
        let noise: Vec<f64> = (0..40_000)
            .map(|_| {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.02
            })
            .collect();
        // A step on rough ground (left) and on even ground (right: whole blocks skipped), with
        // noise on the left; driven far enough that the ring has wrapped.
        let ground = |track: usize, u: f64| {
            step_at(u)
                + if track == 0 {
                    0.05 * (3.0 * u).sin()
                } else {
                    0.0
                }
        };
        drive(&mut map, 14.0, 0.0031, ground, |i| {
            if i % 32 < 16 {
                noise.get(i % 40_000).copied().unwrap_or(0.0)
            } else {
                0.0
            }
        });
        for track in 0..2 {
            for radius in [0.004, 0.1785, 0.5] {
                let profile = Profile::new(&map, track, 12.0, 12.4, radius);
                assert!(!profile.points.is_empty());
                // Inside the profile, across its edges and far outside (read from the map);
                // behind the ring's reach and ahead of the scans (the first scan's line).
                let mut u = 11.0;
                while u < 13.5 {
                    assert_eq!(
                        profile.wheel_centre_envelope(u, radius).to_bits(),
                        map.wheel_centre_envelope(track, u, radius).to_bits(),
                        "{track} {radius} {u}"
                    );
                    assert_eq!(profile.height(u).to_bits(), map.height(track, u).to_bits());
                    u += 0.000_731;
                }
                for u in [-5.0, 0.3, 19.0, 1e13, f64::NAN] {
                    assert_eq!(
                        profile.wheel_centre_envelope(u, radius).to_bits(),
                        map.wheel_centre_envelope(track, u, radius).to_bits()
                    );
                }
                // Behind the ring's reach, wider than the ring, and not finite: the map itself.
                for (from, to) in [(0.0, 0.5), (0.0, 40.0), (f64::NAN, 1.0)] {
                    let profile = Profile::new(&map, track, from, to, radius);
                    for u in [0.1, 0.4, 12.2] {
                        assert_eq!(
                            profile.wheel_centre_envelope(u, radius).to_bits(),
                            map.wheel_centre_envelope(track, u, radius).to_bits()
                        );
                    }
                }
            }
        }
        assert!(Profile::new(&map, 0, 0.0, 40.0, 0.2).points.is_empty());
    }

    #[test]
    fn huge_and_non_finite_distances_cost_nothing_and_break_nothing() {
        let mut map = ScanMap::new(3.0, 0.8);
        let flat = [0.0; SCANNER_POINTS];
        for distance in [
            1e300,
            -1e300,
            f64::MAX,
            f64::NAN,
            f64::INFINITY,
            5e-324,
            1e6,
        ] {
            map.record(distance, &flat, &flat);
            assert!(map.wheel_centre_envelope(0, distance, 0.2).is_finite());
            assert!(map.height(1, distance).is_finite());
        }
    }
}
