//! Terrain: flat ground (z = 0) plus one obstacle whose edges are perpendicular to world x
//! (MODEL.md §6.3), and disk-versus-polyline contact (MODEL.md §6.1).
//!
//! The obstacle is a profile z(x) (an open polyline), extruded along y over the whole width or
//! only over y ≥ 0. A wheel is a rigid disk of the tyre radius in the vertical plane through its
//! centre along its heading; the contact is computed in that plane against the terrain's section
//! (see docs/chassis-model.md for why camber is neglected).

mod bicubic;
mod field;
mod fingerprint;
mod grid;
mod ground_scalar;
mod roughness;
mod surface;

pub use ground_scalar::{GroundPoint, GroundScalar};

pub use field::{HeightField, SurfaceSample};
pub use grid::{
    paper_obstacle_grid, resolve_terrain_file, write_profile_grid, GridError, GridErrorKind,
    GridPlacement, MeasuredGrid, MAX_GRID_CELLS,
};
/// The rough ground's seeded generator, also the scanner's counter-based noise (issue 18).
pub(crate) use roughness::SplitMix64;
pub use roughness::{
    RoughGround, RoughnessClass, HIGHEST_FREQUENCY, LOWEST_FREQUENCY, REFERENCE_SPATIAL_FREQUENCY,
    WAVINESS,
};
pub use surface::{surface_normal, BasePlane, Ground, LayerSpec, MAX_SLOPE};

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::model::scalar::{constant, Spatial};

/// The obstacle's cross-section.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ObstacleShape {
    /// Ramp up, plateau, ramp down (MODEL.md §6.3, default).
    Trapezoid,
    /// Vertical faces.
    Box,
}

/// Which terrain features a wheel can touch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum ContactRule {
    /// MODEL.md §6.1 as written (default, the rule of the §11 prototype): the closest point of
    /// every segment, contacts at the same vertex merged. Near a convex corner the corner and the
    /// next face both push; near a concave corner a deep ground penetration also pushes through
    /// the corner.
    #[default]
    ClosestPointPerSegment,
    /// Segment interiors, and convex vertices only while the centre is in the vertex's Voronoi
    /// region: every penetration is counted once.
    Voronoi,
}

/// The obstacle's parameters (SI).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Obstacle {
    pub shape: ObstacleShape,
    /// Height above the ground (m); 0 means flat ground.
    pub height: f64,
    /// World x where the obstacle begins (m).
    pub start_x: f64,
    /// Length of the plateau (m).
    pub top_length: f64,
    /// Ramp angle of the trapezoid (rad, in (0, π/2)); unused for a box.
    pub ramp_angle: f64,
    /// Whether the obstacle spans the whole width; otherwise only y ≥ 0 (under the left wheels).
    pub full_width: bool,
}

impl Default for Obstacle {
    fn default() -> Self {
        Self {
            shape: ObstacleShape::Trapezoid,
            height: 0.1,
            start_x: 1.6438,
            top_length: 0.15,
            ramp_angle: 30f64.to_radians(),
            full_width: true,
        }
    }
}

/// Most vertices a profile has: far ground, foot, top, top, foot, far ground.
const MAX_VERTICES: usize = 6;
/// Most contacts a wheel can have: one per segment (the literal rule), or segment interiors plus
/// convex vertices, of which a disk can reach at most this many at once.
pub const MAX_CONTACTS: usize = MAX_VERTICES;
/// Most segments a profile has.
pub const SEGMENTS: usize = MAX_VERTICES - 1;
/// Switching functions per wheel of its reach meeting the obstacle ([`Terrain::reach_indicators`]).
pub const REACH_INDICATORS: usize = 3;
/// How far the flat ground extends on each side of the obstacle (m).
const FAR: f64 = 1.0e6;

/// One disk-versus-terrain contact.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Contact<T: Spatial = f64> {
    /// Closest terrain point (world).
    pub point: Vector3<T>,
    /// Unit normal from the terrain toward the wheel centre (world).
    pub normal: Vector3<T>,
    /// Unit tangent along the surface, forward along the wheel's heading (world).
    pub tangent: Vector3<T>,
    /// Unit lateral direction normal × tangent (to the wheel's left).
    pub lateral: Vector3<T>,
    /// Penetration r − |W − P| (> 0).
    pub depth: T,
}

/// Which feature of a section segment is closest to a wheel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Feature {
    /// Its first vertex.
    Start,
    /// Its last vertex.
    End,
    /// A point strictly inside.
    Interior,
    /// None of these: the section or the wheel is not finite.
    Undecided,
}

/// A fixed-capacity list of contacts (no heap).
#[derive(Debug, Clone, Copy, Default)]
pub struct Contacts {
    items: [Contact; MAX_CONTACTS],
    len: usize,
}

impl Contacts {
    fn push(&mut self, contact: Contact) {
        if let Some(slot) = self.items.get_mut(self.len) {
            *slot = contact;
            self.len += 1;
        }
    }

    pub fn as_slice(&self) -> &[Contact] {
        self.items.get(..self.len).unwrap_or(&[])
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// The terrain: ground plus the obstacle's profile.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Terrain {
    obstacle: Obstacle,
    rule: ContactRule,
    /// Profile vertices (x, z), increasing x (non-decreasing for a box).
    vertices: [Vector2<f64>; MAX_VERTICES],
    count: usize,
    /// World x range of the obstacle (empty for flat ground): a wheel farther away touches
    /// only the flat ground.
    obstacle_begin: f64,
    obstacle_end: f64,
}

/// The contact of a disk of radius `radius` centred at `wheel` in the vertical plane along
/// `heading3` through `centre` (section coordinates: s along the heading, z) with the section
/// point `point`, if it penetrates. Inlined into the contact visitors (out of line, it cost
/// 0.8 M instructions of P3 in calls).
#[inline(always)]
fn section_contact<T: Spatial>(
    centre: &Vector3<T>,
    heading3: &Vector3<T>,
    radius: f64,
    point: Vector2<T>,
    wheel: &Vector2<T>,
) -> Option<Contact<T>> {
    let offset = wheel - point;
    let distance = T::norm2(&offset);
    let depth = -distance + radius;
    if !(depth > 0.0 && distance > 0.0) {
        return None;
    }
    let n = offset / distance;
    let normal = heading3 * n.x + Vector3::z() * n.y;
    let tangent = heading3 * n.y - Vector3::z() * n.x;
    Some(Contact {
        point: Vector3::new(centre.x, centre.y, T::zero())
            + heading3 * point.x
            + Vector3::z() * point.y,
        normal,
        tangent,
        lateral: normal.cross(&tangent),
        depth,
    })
}

impl Terrain {
    /// Builds the profile. The caller validates the obstacle's numbers (see the chassis
    /// parameters); a zero height gives flat ground.
    pub fn new(obstacle: &Obstacle) -> Self {
        let mut vertices = [Vector2::zeros(); MAX_VERTICES];
        let h = obstacle.height;
        let x0 = obstacle.start_x;
        let count = if h > 0.0 {
            let run = match obstacle.shape {
                ObstacleShape::Trapezoid => h / obstacle.ramp_angle.tan(),
                ObstacleShape::Box => 0.0,
            };
            let top_end = x0 + run + obstacle.top_length;
            vertices = [
                Vector2::new(x0 - FAR, 0.0),
                Vector2::new(x0, 0.0),
                Vector2::new(x0 + run, h),
                Vector2::new(top_end, h),
                Vector2::new(top_end + run, 0.0),
                Vector2::new(top_end + run + FAR, 0.0),
            ];
            MAX_VERTICES
        } else {
            let [first, second, ..] = &mut vertices;
            *first = Vector2::new(x0 - FAR, 0.0);
            *second = Vector2::new(x0 + FAR, 0.0);
            2
        };
        let (obstacle_begin, obstacle_end) = if count > 2 {
            let inner = vertices.get(1..count - 1).unwrap_or(&[]);
            inner
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(low, high), v| {
                    (low.min(v.x), high.max(v.x))
                })
        } else {
            (f64::INFINITY, f64::NEG_INFINITY)
        };
        Self {
            obstacle: *obstacle,
            rule: ContactRule::default(),
            vertices,
            count,
            obstacle_begin,
            obstacle_end,
        }
    }

    /// The same terrain with another contact rule.
    pub fn with_rule(mut self, rule: ContactRule) -> Self {
        self.rule = rule;
        self
    }

    pub fn obstacle(&self) -> &Obstacle {
        &self.obstacle
    }

    fn profile(&self) -> &[Vector2<f64>] {
        self.vertices.get(..self.count).unwrap_or(&[])
    }

    /// Whether a wheel whose centre is at lateral position `y` sees the obstacle.
    pub fn obstacle_under(&self, y: f64) -> bool {
        self.obstacle.full_width || y >= 0.0
    }

    /// Switching functions of a wheel's reach meeting the obstacle, for an importer's
    /// variable-step integrator (Model Exchange): the front of the section reach past the
    /// obstacle's first vertex, x + r·|h_x| − x_begin; its back past the last one,
    /// x − r·|h_x| − x_end; and, for an obstacle under half the width, the centre's lateral
    /// position y (the obstacle is under it for y ≥ 0). Each changes sign exactly where
    /// [`Terrain::for_each_contact_with_gaps`] starts or stops seeing the obstacle, and the
    /// first two are monotone along a straight run, so a step however long that carries the
    /// wheel onto, over or past the obstacle crosses one of them: on flat ground before the
    /// obstacle the motion is steady, an implicit integrator's step grows to seconds, and the
    /// segment gaps alone (positive before and after the obstacle) let such a step jump over
    /// it. Constant 1 (never a root) where the terrain has no such boundary.
    pub fn reach_indicators(
        &self,
        centre: &Vector3<f64>,
        heading: &Vector2<f64>,
        radius: f64,
    ) -> [f64; REACH_INDICATORS] {
        if self.count <= 2 {
            return [1.0; REACH_INDICATORS];
        }
        let reach = radius * heading.x.abs();
        let lateral = if self.obstacle.full_width {
            1.0
        } else {
            centre.y
        };
        [
            centre.x + reach - self.obstacle_begin,
            centre.x - reach - self.obstacle_end,
            lateral,
        ]
    }

    /// Ground height at (x, y) (the obstacle's top for a point on a vertical face).
    pub fn height<T: Spatial>(&self, x: T, y: T) -> T {
        if !self.obstacle_under(y.value()) || x < self.obstacle_begin || x > self.obstacle_end {
            return T::zero();
        }
        let mut height = T::zero();
        for pair in self.profile().windows(2) {
            if let [a, b] = pair {
                if x >= a.x && x <= b.x {
                    let z = if b.x > a.x {
                        (x - a.x) * (b.y - a.y) / (b.x - a.x) + a.y
                    } else {
                        constant(a.y.max(b.y))
                    };
                    height = height.maximum(z);
                }
            }
        }
        height
    }

    /// Contacts of a disk of radius `radius` centred at `centre`, lying in the vertical plane
    /// along the horizontal unit `heading`, against the terrain's section in that plane
    /// (collected from [`Terrain::for_each_contact`]).
    pub fn disk_contacts(
        &self,
        centre: &Vector3<f64>,
        heading: &Vector2<f64>,
        radius: f64,
    ) -> Contacts {
        let mut contacts = Contacts::default();
        self.for_each_contact(centre, heading, radius, |contact| contacts.push(*contact));
        contacts
    }

    /// Calls `visit` with every contact of a disk of radius `radius` centred at `centre`, lying
    /// in the vertical plane along the horizontal unit `heading`, against the terrain's section
    /// in that plane.
    ///
    /// With [`ContactRule::Voronoi`], features are the segments' interiors and the convex
    /// vertices; a vertex counts only when the centre lies in its Voronoi region (beyond both
    /// adjacent segments), so a convex corner counts once and a concave corner never adds a
    /// second contact for the same penetration. A disk whose section reach (±radius along the
    /// heading) misses the obstacle touches only the flat ground below its centre.
    pub fn for_each_contact(
        &self,
        centre: &Vector3<f64>,
        heading: &Vector2<f64>,
        radius: f64,
        visit: impl FnMut(&Contact),
    ) {
        let mut gaps = [f64::INFINITY; SEGMENTS];
        self.for_each_contact_with_gaps(centre, heading, radius, &mut gaps, visit);
    }

    /// [`Terrain::for_each_contact`], also writing each profile segment's gap (distance from the
    /// centre to the segment's closest point, minus `radius`; negative while it penetrates) into
    /// `gaps`, indexed along the profile in world x. Segments out of reach are +∞. These are
    /// the switching functions of touchdown and lift-off (the integrator's events): each is
    /// continuous in the wheel centre, and the ones out of reach stay positive when they come
    /// within reach.
    pub fn for_each_contact_with_gaps<T: Spatial>(
        &self,
        centre: &Vector3<T>,
        heading: &Vector2<T>,
        radius: f64,
        gaps: &mut [f64; SEGMENTS],
        mut visit: impl FnMut(&Contact<T>),
    ) {
        *gaps = [f64::INFINITY; SEGMENTS];
        let zero = T::zero();
        let heading3 = Vector3::new(heading.x, heading.y, zero);
        let reach = radius * heading.x.value().abs();
        let (centre_x, centre_y) = (centre.x.value(), centre.y.value());
        let clear_of_obstacle = !self.obstacle_under(centre_y)
            || centre_x + reach < self.obstacle_begin
            || centre_x - reach > self.obstacle_end;
        if clear_of_obstacle {
            // Flat ground at z = 0: one contact straight below (or above) the centre.
            let distance = centre.z.abs();
            let depth = -distance + radius;
            // Section order is world x: the ground before the obstacle is the first segment.
            let below = if !self.obstacle_under(centre_y) || centre_x < self.obstacle_begin {
                0
            } else {
                self.count.saturating_sub(2)
            };
            if let Some(gap) = gaps.get_mut(below) {
                *gap = -depth.value();
            }
            if depth > 0.0 && distance > 0.0 {
                let up = constant::<T>(centre.z.value().signum());
                visit(&Contact {
                    point: Vector3::new(centre.x, centre.y, zero),
                    normal: Vector3::new(zero, zero, up),
                    tangent: heading3 * up,
                    lateral: Vector3::new(-heading.y, heading.x, zero),
                    depth,
                });
            }
            return;
        }
        let add = |point: Vector2<T>, wheel: &Vector2<T>| {
            if let Some(contact) = section_contact(centre, &heading3, radius, point, wheel) {
                visit(&contact);
            }
        };
        // Section coordinates (s along the heading from the centre, z); vertex x → s.
        let mut section = [Vector2::new(zero, zero); MAX_VERTICES];
        let count = if self.obstacle_under(centre_y) && heading.x.value().abs() > 1e-9 {
            for (slot, vertex) in section.iter_mut().zip(self.profile()) {
                *slot = Vector2::new((-centre.x + vertex.x) / heading.x, constant(vertex.y));
            }
            if heading.x < 0.0 {
                if let Some(used) = section.get_mut(..self.count) {
                    used.reverse();
                }
            }
            self.count
        } else {
            // Flat section at the local height (no obstacle on this side, or driving along it:
            // the plateau, or a ramp's height at the centre, which moves with centre x).
            let z = self.height(centre.x, centre.y);
            let [first, second, ..] = &mut section;
            *first = Vector2::new(constant(-FAR), z);
            *second = Vector2::new(constant(FAR), z);
            2
        };
        let section = section.get(..count).unwrap_or(&[]);
        let wheel = Vector2::new(zero, centre.z);
        let reversed = count > 2 && heading.x < 0.0;
        self.visit_section_features(
            section,
            &wheel,
            reversed,
            gaps,
            |point, wheel| (T::norm2(&(wheel - point)) - radius).value(),
            add,
        );
    }

    /// Ground height (all layers) plus the obstacle's height at (x, y).
    pub fn height_on<T: GroundScalar>(&self, ground: &Ground, x: T, y: T) -> T {
        if ground.is_flat() {
            return self.height(x, y);
        }
        T::ground_height(ground, x, y) + self.height(x, y)
    }

    /// [`Terrain::for_each_contact_with_gaps`] on the obstacle standing on `ground`, for a disk in
    /// the plane with unit normal `axle` (the wheel's axle, world).
    ///
    /// On flat ground this is exactly the planar contact (the disk in the vertical plane along
    /// `heading`), bit for bit. Otherwise, clear of the obstacle, the disk touches the smooth
    /// ground in its own (tilted) plane: contact points and normals from the local tangent
    /// planes at the closest points of the ground's section ([`surface::disk_on_ground`]). Within reach of the obstacle, its profile keeps the exact
    /// polyline contact (sharp edges): the section's vertices are lifted by the ground's height
    /// along the section (the far ground trimmed to the wheel's reach, so that each ground
    /// segment is a chord of the ground there), each feature's normal gets the ground's slope
    /// across the section, and the depth is the tilted disk's against that feature's tangent
    /// plane. For the base plane this is exact; on a curved layer the ground next to the
    /// obstacle is its chords over about 3 tyre radii.
    #[allow(clippy::too_many_arguments)]
    pub fn for_each_contact_on<T: GroundScalar>(
        &self,
        ground: &Ground,
        centre: &Vector3<T>,
        heading: &Vector2<T>,
        axle: &Vector3<T>,
        radius: f64,
        gaps: &mut [f64; SEGMENTS],
        mut visit: impl FnMut(&Contact<T>),
    ) {
        if ground.is_flat() {
            self.for_each_contact_with_gaps(centre, heading, radius, gaps, visit);
            return;
        }
        *gaps = [f64::INFINITY; SEGMENTS];
        let reach = radius * heading.x.value().abs();
        let (centre_x, centre_y) = (centre.x.value(), centre.y.value());
        let under = self.obstacle_under(centre_y);
        let clear_of_obstacle = !under
            || centre_x + reach < self.obstacle_begin
            || centre_x - reach > self.obstacle_end
            || heading.x.value().abs() <= 1e-9;
        if clear_of_obstacle {
            // The plateau's height when driving along the obstacle, else 0 (a constant).
            let extra = self.height(centre_x, centre_y);
            let gap = T::disk_on_ground(ground, extra, centre, heading, axle, radius, &mut visit);
            let below = if !under || centre_x < self.obstacle_begin {
                0
            } else {
                self.count.saturating_sub(2)
            };
            if let Some(slot) = gaps.get_mut(below) {
                *slot = gap;
            }
            return;
        }
        let zero = T::zero();
        let heading3 = Vector3::new(heading.x, heading.y, zero);
        let across = Vector3::new(-heading.y, heading.x, zero);
        let at_centre = T::ground_at(ground, centre.x, centre.y);
        // The ground's slope across the section (along `across`), at the wheel.
        let cross_slope = across.x * at_centre.slope_x + across.y * at_centre.slope_y;
        let mut section = [Vector2::new(zero, zero); MAX_VERTICES];
        for (slot, vertex) in section.iter_mut().zip(self.profile()) {
            *slot = Vector2::new((-centre.x + vertex.x) / heading.x, constant(vertex.y));
        }
        let count = self.count;
        if heading.x < 0.0 {
            if let Some(used) = section.get_mut(..count) {
                used.reverse();
            }
        }
        let reversed = count > 2 && heading.x < 0.0;
        let section = section.get_mut(..count).unwrap_or(&mut []);
        // Trim the far ground to a little beyond the wheel's reach on either side.
        let trim = constant::<T>(2.0 * radius);
        if let [first, second, ..] = section {
            first.x = second.x.minimum(-trim) - radius;
        }
        if let [.., before_last, last] = section {
            last.x = before_last.x.maximum(trim) + radius;
        }
        for vertex in section.iter_mut() {
            let world = centre + heading3 * vertex.x;
            vertex.y += T::ground_height(ground, world.x, world.y);
        }
        let to_world = |point: &Vector2<T>, wheel: &Vector2<T>| {
            let offset = wheel - point;
            let distance = T::norm2(&offset);
            let point3 = Vector3::new(centre.x, centre.y, zero)
                + heading3 * point.x
                + Vector3::z() * point.y;
            let section_normal = if distance > 0.0 {
                offset / distance
            } else {
                Vector2::new(zero, T::one())
            };
            let normal = heading3 * section_normal.x - across * (cross_slope * section_normal.y)
                + Vector3::z() * section_normal.y;
            let normal = normal / T::norm3(&normal);
            surface::disk_on_plane(centre, axle, radius, &point3, &normal)
        };
        let wheel = Vector2::new(zero, centre.z);
        self.visit_section_features(
            section,
            &wheel,
            reversed,
            gaps,
            |point, wheel| to_world(&point, wheel).0,
            |point, wheel| {
                if let (_, Some(contact)) = to_world(&point, wheel) {
                    visit(&contact);
                }
            },
        );
    }

    /// The contact rule over a wheel's section (s along the heading, z; `wheel` the centre in
    /// it): writes each segment's gap (`gap_of(closest point, wheel)`, indexed in world order,
    /// `reversed` when the section runs against world x) and calls `add(point, wheel)` for every
    /// feature point the rule counts (closest points of segments, convex vertices).
    fn visit_section_features<T: Spatial>(
        &self,
        section: &[Vector2<T>],
        wheel: &Vector2<T>,
        reversed: bool,
        gaps: &mut [f64; SEGMENTS],
        gap_of: impl Fn(Vector2<T>, &Vector2<T>) -> f64,
        mut add: impl FnMut(Vector2<T>, &Vector2<T>),
    ) {
        let count = section.len();
        let wheel = *wheel;
        // Each segment's closest point to the wheel and which feature it is, found once for
        // the gaps and the contact rule.
        let zero = Vector2::new(T::zero(), T::zero());
        let mut closest = [(zero, Feature::Interior); SEGMENTS];
        for (k, (pair, slot)) in section.windows(2).zip(closest.iter_mut()).enumerate() {
            if let [a, b] = pair {
                let d = b - a;
                let length_squared = d.dot(&d);
                let along = (wheel - a).dot(&d);
                *slot = if length_squared <= 0.0 || along <= 0.0 {
                    (*a, Feature::Start)
                } else if along >= length_squared {
                    (*b, Feature::End)
                } else if length_squared > 0.0 && along > 0.0 && along < length_squared {
                    (a + d * (along / length_squared), Feature::Interior)
                } else {
                    // NaN in the section: a point (NaN too), but not the segment's interior.
                    (a + d * (along / length_squared), Feature::Undecided)
                };
                let index = if reversed { count - 2 - k } else { k };
                if let Some(gap) = gaps.get_mut(index) {
                    *gap = gap_of(slot.0, &wheel);
                }
            }
        }
        let closest = closest.get(..count.saturating_sub(1)).unwrap_or(&[]);
        if self.rule == ContactRule::ClosestPointPerSegment {
            let mut last_vertex = None;
            for (k, (point, feature)) in closest.iter().enumerate() {
                let vertex = match feature {
                    Feature::Start => Some(k),
                    Feature::End => Some(k + 1),
                    Feature::Interior | Feature::Undecided => None,
                };
                if vertex.is_none() || vertex != last_vertex {
                    add(*point, &wheel);
                }
                last_vertex = vertex;
            }
            return;
        }
        for (point, feature) in closest {
            if *feature == Feature::Interior {
                add(*point, &wheel);
            }
        }
        for triple in section.windows(3) {
            if let [a, v, b] = triple {
                let incoming = v - a;
                let outgoing = b - v;
                let convex = incoming.x * outgoing.y - incoming.y * outgoing.x < 0.0;
                let offset = wheel - v;
                if convex && offset.dot(&incoming) >= 0.0 && offset.dot(&outgoing) <= 0.0 {
                    add(*v, &wheel);
                }
            }
        }
    }

    /// Height of a rigid disk's centre resting on the profile at world x (MODEL.md §6.3's
    /// envelope z_c(x)) and its slope dz_c/dx, for a wheel on the side `y`.
    #[inline(always)]
    pub fn wheel_centre_envelope(&self, x: f64, y: f64, radius: f64) -> (f64, f64) {
        let (height, slope, _) = self.envelope_piece(x, y, radius);
        (height, slope)
    }

    /// [`Self::wheel_centre_envelope`] and its curvature d²z_c/dx²: −r²/√(r² − Δx²)³ on a
    /// vertex's arc, 0 on a segment's parallel and on the flat (the slope's derivative, which
    /// the terrain-following legs' exact partial derivatives need).
    pub fn wheel_centre_envelope_curvature(&self, x: f64, y: f64, radius: f64) -> (f64, f64, f64) {
        let (height, slope, root) = self.envelope_piece(x, y, radius);
        let curvature = root.map_or(0.0, |root| -(radius * radius) / (root * root * root));
        (height, slope, curvature)
    }

    /// The envelope's height and slope at x, and the arc's √(r² − Δx²) when a vertex's arc
    /// gives them (`None`: a segment's parallel, or the flat).
    #[inline(always)]
    fn envelope_piece(&self, x: f64, y: f64, radius: f64) -> (f64, f64, Option<f64>) {
        let mut best = (radius, 0.0, None);
        if !self.obstacle_under(y) {
            return best;
        }
        let mut consider = |candidate: (f64, f64, Option<f64>)| {
            if candidate.0 > best.0 {
                best = candidate;
            }
        };
        let profile = self.profile();
        for vertex in profile {
            let dx = x - vertex.x;
            if dx.abs() < radius {
                let root = (radius * radius - dx * dx).sqrt();
                consider((vertex.y + root, -dx / root, Some(root)));
            }
        }
        for pair in profile.windows(2) {
            if let [a, b] = pair {
                let d = b - a;
                if d.x <= 0.0 {
                    continue;
                }
                let length = d.norm();
                // Upward unit normal and the tangent point of a disk centred above x.
                let normal = Vector2::new(-d.y, d.x) / length;
                let contact_x = x - radius * normal.x;
                if contact_x > a.x && contact_x < b.x {
                    let slope = d.y / d.x;
                    consider((
                        a.y + slope * (contact_x - a.x) + radius * normal.y,
                        slope,
                        None,
                    ));
                }
            }
        }
        best
    }

    /// Horizontal distance ahead of the obstacle's start at which an undeflected wheel of radius
    /// `radius` first touches it (MODEL.md §6.3): r(1 − cos θ)/sin θ for a ramp of angle θ,
    /// √(r² − (r − h)²) for a box (r when h ≥ r). Zero for flat ground.
    pub fn first_contact_offset(&self, radius: f64) -> f64 {
        let h = self.obstacle.height;
        if h <= 0.0 {
            return 0.0;
        }
        match self.obstacle.shape {
            ObstacleShape::Trapezoid => {
                let (sin, cos) = self.obstacle.ramp_angle.sin_cos();
                radius * (1.0 - cos) / sin
            }
            ObstacleShape::Box => {
                let rise = (radius - h).max(0.0);
                (radius * radius - rise * rise).sqrt()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RADIUS: f64 = 0.1785;

    fn trapezoid_at(x: f64) -> Terrain {
        Terrain::new(&Obstacle {
            start_x: x,
            ..Obstacle::default()
        })
    }

    #[test]
    fn two_contacts_at_the_ramp_foot_match_model_md_10_6() {
        for rule in [ContactRule::ClosestPointPerSegment, ContactRule::Voronoi] {
            let terrain = trapezoid_at(10.0).with_rule(rule);
            let contacts =
                terrain.disk_contacts(&Vector3::new(9.95, 0.3, 0.17), &Vector2::x(), RADIUS);
            let list = contacts.as_slice();
            assert_eq!(list.len(), 2, "{rule:?}");
            let ground = list.iter().find(|c| c.normal.z > 0.99);
            let ramp = list.iter().find(|c| c.normal.z < 0.99);
            let (Some(ground), Some(ramp)) = (ground, ramp) else {
                panic!("expected a ground and a ramp contact: {list:?}");
            };
            assert!((ground.point - Vector3::new(9.95, 0.3, 0.0)).norm() < 1e-9);
            assert!((ground.depth - 0.0085).abs() < 5e-7);
            assert!((ramp.point.x - 10.036112).abs() < 5e-7);
            assert!((ramp.point.z - 0.020849).abs() < 5e-7);
            assert!((ramp.normal.x + 0.5).abs() < 5e-7 && (ramp.normal.z - 0.866025).abs() < 5e-7);
            assert!((ramp.depth - 0.006276).abs() < 5e-7);
            // Tangent runs up the ramp, forward; lateral is the wheel's left.
            assert!(ramp.tangent.x > 0.0 && ramp.tangent.z > 0.0);
            assert!((ramp.lateral - Vector3::y()).norm() < 1e-12);
        }
    }

    fn top_start() -> f64 {
        10.0 + 0.1 / 30f64.to_radians().tan()
    }

    #[test]
    fn convex_corner_counts_once_in_its_voronoi_region() {
        for rule in [ContactRule::ClosestPointPerSegment, ContactRule::Voronoi] {
            let terrain = trapezoid_at(10.0).with_rule(rule);
            let centre = Vector3::new(top_start() - 0.02, 0.0, 0.25);
            let corner = terrain.disk_contacts(&centre, &Vector2::x(), RADIUS);
            assert_eq!(corner.len(), 1, "{rule:?}");
            let c = corner.as_slice().first().copied().unwrap_or_default();
            assert!((c.point.x - top_start()).abs() < 1e-12 && (c.point.z - 0.1).abs() < 1e-12);
        }
    }

    #[test]
    fn plateau_edge_pushes_twice_only_with_the_literal_rule() {
        let centre = Vector3::new(top_start() + 0.01, 0.0, 0.27);
        let literal = trapezoid_at(10.0).disk_contacts(&centre, &Vector2::x(), RADIUS);
        assert_eq!(literal.len(), 2);
        let voronoi = trapezoid_at(10.0)
            .with_rule(ContactRule::Voronoi)
            .disk_contacts(&centre, &Vector2::x(), RADIUS);
        assert_eq!(voronoi.len(), 1);
        let p = voronoi.as_slice().first().copied().unwrap_or_default();
        assert!((p.depth - (RADIUS - 0.17)).abs() < 1e-12);
    }

    #[test]
    fn concave_foot_pushes_through_the_corner_only_with_the_literal_rule() {
        let centre = Vector3::new(9.90, 0.0, 0.13);
        let literal = trapezoid_at(10.0).disk_contacts(&centre, &Vector2::x(), RADIUS);
        assert_eq!(literal.len(), 2);
        let voronoi = trapezoid_at(10.0)
            .with_rule(ContactRule::Voronoi)
            .disk_contacts(&centre, &Vector2::x(), RADIUS);
        assert_eq!(voronoi.len(), 1);
    }

    #[test]
    fn half_width_obstacle_is_only_on_the_left() {
        let terrain = Terrain::new(&Obstacle {
            start_x: 10.0,
            full_width: false,
            ..Obstacle::default()
        });
        let right = terrain.disk_contacts(&Vector3::new(10.3, -0.7, 0.17), &Vector2::x(), RADIUS);
        let left = terrain.disk_contacts(&Vector3::new(10.3, 0.7, 0.27), &Vector2::x(), RADIUS);
        assert_eq!(right.len(), 1);
        assert!(right.as_slice().iter().all(|c| c.point.z.abs() < 1e-12));
        assert!(left
            .as_slice()
            .iter()
            .all(|c| (c.point.z - 0.1).abs() < 1e-12));
        assert!((terrain.height(10.3, 0.5) - 0.1).abs() < 1e-12);
        assert_eq!(terrain.height(10.3, -0.5), 0.0);
    }

    /// Driving along the obstacle (heading ⟂ x) on its ramp: the section is flat at the ramp's
    /// height below the centre, which rises with the centre's x, so the dual depth has
    /// ∂depth/∂x = tan 30° (it was taken as a constant).
    #[test]
    fn along_the_ramp_the_depth_moves_with_the_centre_x() {
        use crate::model::scalar::{seeded, Dual64};
        let terrain = trapezoid_at(10.0);
        let centre = Vector3::new(seeded(10.1, 1.0), seeded(0.0, 0.0), seeded(0.2, 0.0));
        let heading = Vector2::new(seeded(0.0, 0.0), seeded(1.0, 0.0));
        let mut gaps = [f64::INFINITY; SEGMENTS];
        let mut depths: Vec<Dual64> = Vec::new();
        terrain.for_each_contact_with_gaps(&centre, &heading, RADIUS, &mut gaps, |c| {
            depths.push(c.depth)
        });
        let [depth] = depths.as_slice() else {
            panic!("expected one contact: {depths:?}");
        };
        let slope = 30f64.to_radians().tan();
        assert!(
            (depth.re - (RADIUS - 0.2 + 0.1 * slope)).abs() < 1e-12,
            "{depth:?}"
        );
        assert!((depth.eps - slope).abs() < 1e-12, "{depth:?}");
    }

    #[test]
    fn yawed_heading_stretches_the_section() {
        let terrain = trapezoid_at(10.0);
        let yaw: f64 = 0.5;
        let heading = Vector2::new(yaw.cos(), yaw.sin());
        // On the ramp the section slope is tan30°·cos(yaw).
        let contacts = terrain.disk_contacts(&Vector3::new(10.1, 0.0, 0.2), &heading, RADIUS);
        let ramp = contacts.as_slice().first().copied().unwrap_or_default();
        let slope = -ramp.normal.dot(&Vector3::new(heading.x, heading.y, 0.0)) / ramp.normal.z;
        assert!((slope - 30f64.to_radians().tan() * yaw.cos()).abs() < 1e-12);
    }

    #[test]
    fn envelope_matches_model_md_6_3() {
        let terrain = trapezoid_at(10.0);
        let table = [
            (9.90, 0.178500),
            (9.98, 0.194567),
            (10.05, 0.234982),
            (10.10, 0.262798),
            (10.20, 0.278500),
            (10.30, 0.278500),
            (10.40, 0.261136),
            (10.50, 0.204041),
            (10.60, 0.178500),
        ];
        for (x, z) in table {
            let (height, slope) = terrain.wheel_centre_envelope(x, 0.0, RADIUS);
            assert!((height - z).abs() < 5e-7, "x = {x}: {height} vs {z}");
            let step = 1e-6;
            let numeric = (terrain.wheel_centre_envelope(x + step, 0.0, RADIUS).0
                - terrain.wheel_centre_envelope(x - step, 0.0, RADIUS).0)
                / (2.0 * step);
            assert!(
                (slope - numeric).abs() < 1e-5,
                "x = {x}: {slope} vs {numeric}"
            );
        }
    }

    #[test]
    fn envelope_curvature_is_the_slope_derivative() {
        let terrain = trapezoid_at(10.0);
        // On the flat, the ramp's parallel, the edges' arcs, the top, the far ramp.
        for x in [9.5, 9.98, 10.05, 10.14, 10.30, 10.45, 10.55] {
            let (height, slope, curvature) =
                terrain.wheel_centre_envelope_curvature(x, 0.0, RADIUS);
            assert_eq!(
                (height, slope),
                terrain.wheel_centre_envelope(x, 0.0, RADIUS)
            );
            let step = 1e-6;
            let numeric = (terrain.wheel_centre_envelope(x + step, 0.0, RADIUS).1
                - terrain.wheel_centre_envelope(x - step, 0.0, RADIUS).1)
                / (2.0 * step);
            assert!(
                (curvature - numeric).abs() < 1e-5 * numeric.abs().max(1.0),
                "x = {x}: {curvature} vs {numeric}"
            );
        }
    }

    #[test]
    fn envelope_touches_at_the_first_contact_offset() {
        for shape in [ObstacleShape::Trapezoid, ObstacleShape::Box] {
            let terrain = Terrain::new(&Obstacle {
                shape,
                start_x: 10.0,
                ..Obstacle::default()
            });
            let offset = terrain.first_contact_offset(RADIUS);
            let x = 10.0 - offset;
            assert!(
                (terrain.wheel_centre_envelope(x - 1e-6, 0.0, RADIUS).0 - RADIUS).abs() < 1e-12
            );
            assert!(terrain.wheel_centre_envelope(x + 1e-4, 0.0, RADIUS).0 > RADIUS + 1e-7);
        }
        // MODEL.md §6.3: 0.0478 m for the 30° trapezoid, 0.160 m for the 100 mm box.
        assert!((trapezoid_at(0.0).first_contact_offset(RADIUS) - 0.0478).abs() < 5e-5);
        let boxed = Terrain::new(&Obstacle {
            shape: ObstacleShape::Box,
            ..Obstacle::default()
        });
        assert!((boxed.first_contact_offset(RADIUS) - 0.160).abs() < 5e-4);
    }

    #[test]
    fn segment_gaps_are_negative_exactly_for_the_touching_segments() {
        let gaps_at = |terrain: &Terrain, centre: Vector3<f64>, heading: Vector2<f64>| {
            let mut gaps = [0.0; SEGMENTS];
            let mut count = 0;
            terrain.for_each_contact_with_gaps(&centre, &heading, RADIUS, &mut gaps, |_| {
                count += 1;
            });
            (gaps, count)
        };
        let terrain = trapezoid_at(10.0);
        // The §10.6 two-contact position: ground (depth 8.5 mm) and ramp (6.276 mm) penetrate.
        let (gaps, count) = gaps_at(&terrain, Vector3::new(9.95, 0.3, 0.17), Vector2::x());
        assert_eq!(count, 2);
        assert!((gaps[0] + 0.0085).abs() < 5e-7, "{gaps:?}");
        assert!((gaps[1] + 0.006276).abs() < 5e-7, "{gaps:?}");
        assert!(gaps.iter().skip(2).all(|g| *g > 0.0), "{gaps:?}");
        // Driving backwards the section is reversed, the gaps keep their world order.
        let (back, _) = gaps_at(&terrain, Vector3::new(9.95, 0.3, 0.17), -Vector2::x());
        for (a, b) in gaps.iter().zip(&back) {
            assert!((a - b).abs() < 1e-12, "{gaps:?} vs {back:?}");
        }
        // Clear of the obstacle: the ground below, positive when airborne; the rest unreachable.
        let (clear, count) = gaps_at(&terrain, Vector3::new(5.0, 0.3, 0.2), Vector2::x());
        assert_eq!(count, 0);
        assert!((clear[0] - (0.2 - RADIUS)).abs() < 1e-12);
        assert!(clear.iter().skip(1).all(|g| *g == f64::INFINITY));
        let (beyond, _) = gaps_at(&terrain, Vector3::new(15.0, 0.3, 0.17), Vector2::x());
        assert!(
            (beyond[SEGMENTS - 1] - (0.17 - RADIUS)).abs() < 1e-12,
            "{beyond:?}"
        );
    }

    /// Contacts of a wheel with a tilted axle on `ground`, as a list.
    fn contacts_on(
        terrain: &Terrain,
        ground: &Ground,
        centre: Vector3<f64>,
        axle: Vector3<f64>,
    ) -> (Vec<Contact>, [f64; SEGMENTS]) {
        let mut list = Vec::new();
        let mut gaps = [0.0; SEGMENTS];
        terrain.for_each_contact_on(
            ground,
            &centre,
            &Vector2::x(),
            &axle,
            RADIUS,
            &mut gaps,
            |c| list.push(*c),
        );
        (list, gaps)
    }

    #[test]
    fn the_lifted_profile_continues_the_smooth_ground_contact() {
        // On a graded, cross-sloped plane, a wheel on the ground just inside the obstacle's
        // reach (its polyline path) touches exactly as one just outside (the smooth path).
        let ground = Ground::new(BasePlane {
            grade: 0.1,
            cross_slope: 0.15,
        });
        let terrain = trapezoid_at(10.0);
        let axle = Vector3::new(0.0, 0.15f64.cos(), 0.15f64.sin());
        let at = |x: f64| {
            let normal = surface_normal(0.1f64.tan(), 0.15f64.tan());
            Vector3::new(x, 0.7, ground.height(x, 0.7)) + normal * 0.17
        };
        let reach_edge = 10.0 - RADIUS;
        let (outside, outside_gaps) = contacts_on(&terrain, &ground, at(reach_edge - 1e-9), axle);
        let (inside, inside_gaps) = contacts_on(&terrain, &ground, at(reach_edge + 1e-9), axle);
        assert_eq!((outside.len(), inside.len()), (1, 1), "{inside:?}");
        let (a, b) = (outside[0], inside[0]);
        assert!(
            (a.depth - b.depth).abs() < 1e-8,
            "{} vs {}",
            a.depth,
            b.depth
        );
        assert!((a.normal - b.normal).norm() < 1e-9 && (a.tangent - b.tangent).norm() < 1e-9);
        assert!(
            (a.point - b.point).norm() < 1e-8,
            "{:?} vs {:?}",
            a.point,
            b.point
        );
        assert!((outside_gaps[0] - inside_gaps[0]).abs() < 1e-8);
        // The ramp is still out of reach there.
        assert!(inside_gaps[1] > 0.0);
        // On the plateau the contact is at the obstacle's height above the plane.
        let top = 10.0 + 0.1 / 30f64.to_radians().tan() + 0.075;
        let centre = Vector3::new(top, 0.7, ground.height(top, 0.7) + 0.1 + 0.17);
        let (plateau, _) = contacts_on(&terrain, &ground, centre, Vector3::y());
        assert!(!plateau.is_empty());
        assert!(plateau
            .iter()
            .all(|c| (c.point.z - ground.height(c.point.x, c.point.y) - 0.1).abs() < 1e-9));
    }

    #[test]
    fn flat_ground_takes_the_planar_contact_bit_for_bit() {
        let terrain = trapezoid_at(10.0);
        for x in [5.0, 9.95, 10.1, 10.3, 10.5] {
            let centre = Vector3::new(x, 0.3, 0.17 + terrain.height(x, 0.3));
            let (on, gaps_on) = contacts_on(&terrain, &Ground::default(), centre, Vector3::y());
            let mut planar = Vec::new();
            let mut gaps = [0.0; SEGMENTS];
            terrain.for_each_contact_with_gaps(&centre, &Vector2::x(), RADIUS, &mut gaps, |c| {
                planar.push(*c)
            });
            assert_eq!(on, planar);
            assert_eq!(gaps_on, gaps);
        }
    }

    #[test]
    fn a_step_carrying_a_lifted_wheel_over_the_obstacle_crosses_its_reach_indicators() {
        // A wheel 0.5 m up (a raised leg) before and after the obstacle: every segment gap is
        // positive at both ends of such a step, so only the reach indicators show that the
        // wheel passed over it (where a lower wheel would have hit it).
        let terrain = trapezoid_at(10.0);
        let gaps_at = |x: f64| {
            let mut gaps = [0.0; SEGMENTS];
            terrain.for_each_contact_with_gaps(
                &Vector3::new(x, 0.3, 0.5),
                &Vector2::x(),
                RADIUS,
                &mut gaps,
                |_| {},
            );
            gaps
        };
        let (before, after) = (9.0, 11.0);
        assert!(gaps_at(before)
            .iter()
            .chain(&gaps_at(after))
            .all(|g| *g > 0.0));
        let reach =
            |x: f64| terrain.reach_indicators(&Vector3::new(x, 0.3, 0.5), &Vector2::x(), RADIUS);
        let [front, back, lateral] = reach(before);
        assert!(
            front < 0.0 && back < 0.0 && lateral == 1.0,
            "{:?}",
            reach(before)
        );
        let [front, back, _] = reach(after);
        assert!(front > 0.0 && back > 0.0, "{:?}", reach(after));
        // Each changes sign where the contact search starts or stops seeing the obstacle.
        let begin = 10.0 - RADIUS;
        assert!(reach(begin - 1e-9)[0] < 0.0 && reach(begin + 1e-9)[0] > 0.0);
        // A half-width obstacle: the lateral one changes sign at y = 0, where it starts.
        let half = Terrain::new(&Obstacle {
            start_x: 10.0,
            full_width: false,
            ..Obstacle::default()
        });
        let lateral_at =
            |y: f64| half.reach_indicators(&Vector3::new(10.5, y, 0.5), &Vector2::x(), RADIUS)[2];
        assert!(lateral_at(-0.1) < 0.0 && lateral_at(0.1) > 0.0);
        assert!(!half.obstacle_under(-0.1) && half.obstacle_under(0.1));
        // No obstacle: never a root.
        let flat = Terrain::new(&Obstacle {
            height: 0.0,
            ..Obstacle::default()
        });
        assert_eq!(
            flat.reach_indicators(&Vector3::new(1.0, 0.0, 0.2), &Vector2::x(), RADIUS),
            [1.0; 3]
        );
    }

    #[test]
    fn flat_ground_has_one_contact() {
        let terrain = Terrain::new(&Obstacle {
            height: 0.0,
            ..Obstacle::default()
        });
        let contacts = terrain.disk_contacts(&Vector3::new(1.64, 0.0, 0.17), &Vector2::x(), RADIUS);
        assert_eq!(contacts.len(), 1);
        assert_eq!(terrain.first_contact_offset(RADIUS), 0.0);
    }
}
