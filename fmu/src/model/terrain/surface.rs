//! The ground under the obstacle (issue 13): the base plane (`terrain.grade`,
//! `terrain.crossSlope`) plus any further [`HeightField`] layers, summed into one surface
//! z(x, y), and the contact of a tyre disk in its (possibly tilted) wheel plane against it.
//!
//! The obstacle is not a layer here: its sharp edges keep the exact polyline contact of
//! [`super::Terrain`], which lifts its profile onto this ground (see `Terrain::for_each_contact_on`).

use std::path::PathBuf;
use std::sync::Arc;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::field::CurvedSample;
use super::{
    Contact, GridPlacement, HeightField, MeasuredGrid, RoughGround, RoughnessClass, SurfaceSample,
};
use crate::model::scalar::{constant, Spatial};

mod section_root;
use section_root::End;

/// The steepest base plane accepted (rad): 45°, where the tyres of any friction coefficient
/// below 1 slide and the disk contact's small-slope assumptions are long gone.
pub const MAX_SLOPE: f64 = std::f64::consts::FRAC_PI_4;

/// The base plane z = x·tan(grade) + y·tan(crossSlope) through the world origin.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BasePlane {
    /// `terrain.grade` (rad): the ground rises by tan(grade) per metre of +x.
    pub grade: f64,
    /// `terrain.crossSlope` (rad): the ground rises by tan(crossSlope) per metre of +y (left).
    pub cross_slope: f64,
}

impl BasePlane {
    /// Whether both slopes are within 1° of level, where the flat-ground equilibrium's pose is
    /// a fair start to settle from.
    pub fn is_nearly_level(&self) -> bool {
        let one_degree = 1f64.to_radians();
        self.grade.abs() <= one_degree && self.cross_slope.abs() <= one_degree
    }

    /// Whether the plane is the world's z = 0 (the paper's flat ground).
    pub fn is_level(&self) -> bool {
        self.grade == 0.0 && self.cross_slope == 0.0
    }
}

impl HeightField for BasePlane {
    fn sample(&self, x: f64, y: f64) -> SurfaceSample {
        let (slope_x, slope_y) = (self.grade.tan(), self.cross_slope.tan());
        SurfaceSample {
            height: x * slope_x + y * slope_y,
            slope_x,
            slope_y,
        }
    }

    fn memory_bytes(&self) -> usize {
        0
    }
}

/// What a data layer is built from: its parameters, not its data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum LayerSpec {
    /// ISO 8608 rough ground of `class` generated from `seed` ([`RoughGround::generate`]).
    Rough { class: RoughnessClass, seed: i32 },
    /// A measured ESRI ASCII grid read from `path` (already resolved) and placed.
    Grid {
        path: PathBuf,
        placement: GridPlacement,
    },
}

impl LayerSpec {
    /// Builds the layer and its fingerprint (the data's, to check a rebuilt layer against).
    pub fn build(&self) -> Result<(Arc<dyn HeightField>, u64), String> {
        match self {
            Self::Rough { class, seed } => {
                let ground = RoughGround::generate(*class, *seed);
                let fingerprint = ground.fingerprint();
                Ok((Arc::new(ground), fingerprint))
            }
            Self::Grid { path, placement } => {
                let grid = MeasuredGrid::load(path, *placement).map_err(|e| e.to_string())?;
                let fingerprint = grid.fingerprint();
                Ok((Arc::new(grid), fingerprint))
            }
        }
    }
}

/// One data layer: its spec, the fingerprint of its data and the data, shared.
#[derive(Debug, Clone)]
struct Layer {
    spec: LayerSpec,
    fingerprint: u64,
    field: Arc<dyn HeightField>,
    /// Why a deserialized grid could not be read from its saved path (the state may come from
    /// another instance's unzip folder): [`Ground::relocate_unbuilt_grid`] must read it from the
    /// deserializing instance's folder before the ground is used; `field` is [`Unbuilt`] until
    /// then.
    unbuilt: Option<String>,
}

/// The stand-in field of a grid not yet rebuilt after deserialization: NaN everywhere, so that a
/// ground used without [`Ground::relocate_unbuilt_grid`] fails its first evaluation ("a wheel
/// centre has sunk below the terrain surface") instead of driving on a wrong surface.
#[derive(Debug)]
struct Unbuilt;

impl HeightField for Unbuilt {
    fn sample(&self, _x: f64, _y: f64) -> SurfaceSample {
        SurfaceSample {
            height: f64::NAN,
            slope_x: f64::NAN,
            slope_y: f64::NAN,
        }
    }

    fn memory_bytes(&self) -> usize {
        0
    }
}

/// What a serialized ground holds: the plane and each layer's spec and fingerprint, no data.
#[derive(Serialize, Deserialize)]
struct StoredGround {
    plane: BasePlane,
    layers: Vec<(LayerSpec, u64)>,
}

/// The ground: the base plane and the extra layers, summed.
///
/// The layers are immutable and shared (`Arc`) by every copy of a chassis, so an FMU-state copy
/// does not copy terrain data. A serialized ground holds only the plane and each layer's spec and
/// fingerprint; deserializing rebuilds every layer from its spec (regenerates the rough ground,
/// reads the grid file again) and fails, naming the layer, when the rebuilt data's fingerprint
/// differs from the saved one (a grid file changed since the state was saved).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(try_from = "StoredGround", into = "StoredGround")]
pub struct Ground {
    plane: BasePlane,
    /// tan of the plane's slopes, computed once.
    slope_x: f64,
    slope_y: f64,
    layers: Vec<Layer>,
}

impl From<Ground> for StoredGround {
    fn from(ground: Ground) -> Self {
        StoredGround {
            plane: ground.plane,
            layers: ground
                .layers
                .into_iter()
                .map(|layer| (layer.spec, layer.fingerprint))
                .collect(),
        }
    }
}

impl TryFrom<StoredGround> for Ground {
    type Error = String;

    fn try_from(stored: StoredGround) -> Result<Self, String> {
        let mut layers = Vec::with_capacity(stored.layers.len());
        for (spec, saved) in stored.layers {
            let (field, fingerprint) = match spec.build() {
                Ok(built) => built,
                // A grid whose saved path is gone: left to `relocate_unbuilt_grid`, which the
                // deserializing FMU calls with its own resources folder.
                Err(error) if matches!(spec, LayerSpec::Grid { .. }) => {
                    layers.push(Layer {
                        spec,
                        fingerprint: saved,
                        field: Arc::new(Unbuilt),
                        unbuilt: Some(error),
                    });
                    continue;
                }
                Err(error) => {
                    return Err(format!(
                        "the terrain layer of the saved state cannot be rebuilt: {error}"
                    ))
                }
            };
            check_fingerprint(&spec, fingerprint, saved)?;
            layers.push(Layer {
                spec,
                fingerprint,
                field,
                unbuilt: None,
            });
        }
        Ok(Ground::new(stored.plane).with_built_layers(layers))
    }
}

/// A rebuilt layer must carry the data the state was saved with.
fn check_fingerprint(spec: &LayerSpec, fingerprint: u64, saved: u64) -> Result<(), String> {
    if fingerprint == saved {
        return Ok(());
    }
    Err(format!(
        "the terrain layer {spec:?} rebuilt from the saved state's parameters differs from the one \
         the state was saved with (fingerprint {fingerprint:016x}, saved {saved:016x}): a terrain \
         file changed since"
    ))
}

impl PartialEq for Ground {
    /// Same plane and layers of the same specs and data.
    fn eq(&self, other: &Self) -> bool {
        self.plane == other.plane
            && self.layers.len() == other.layers.len()
            && self
                .layers
                .iter()
                .zip(&other.layers)
                .all(|(a, b)| a.spec == b.spec && a.fingerprint == b.fingerprint)
    }
}

impl Ground {
    /// After deserialization: reads a grid whose saved path was gone from `path` instead (the
    /// user's relative `terrain.file` resolved against the deserializing instance's resources
    /// folder; `None` when there is none) and checks that it holds the saved data. A state
    /// saved from an importer's temporary unzip folder so stays usable once that folder is gone.
    /// Fails, with the saved path's error, when a grid stays unbuilt.
    pub fn relocate_unbuilt_grid(&mut self, path: Option<&std::path::Path>) -> Result<(), String> {
        for layer in &mut self.layers {
            let Some(saved_error) = layer.unbuilt.take() else {
                continue;
            };
            let (LayerSpec::Grid { placement, .. }, Some(path)) = (&layer.spec, path) else {
                return Err(format!(
                    "the terrain layer of the saved state cannot be rebuilt: {saved_error}"
                ));
            };
            let spec = LayerSpec::Grid {
                path: path.to_path_buf(),
                placement: *placement,
            };
            let (field, fingerprint) = spec.build().map_err(|error| {
                format!(
                    "the terrain layer of the saved state cannot be rebuilt: {saved_error}; nor \
                     from this instance's resources folder: {error}"
                )
            })?;
            check_fingerprint(&spec, fingerprint, layer.fingerprint)?;
            layer.spec = spec;
            layer.field = field;
        }
        Ok(())
    }

    /// The base plane alone (its slopes are validated by the chassis parameters).
    pub fn new(plane: BasePlane) -> Self {
        Self {
            plane,
            slope_x: plane.grade.tan(),
            slope_y: plane.cross_slope.tan(),
            layers: Vec::new(),
        }
    }

    /// The same ground with the layers of `specs` built and added on the plane (replacing any
    /// it had). A layer that holds no data (`RoughnessClass::None`) is left out.
    pub fn with_layers(self, specs: &[LayerSpec]) -> Result<Self, String> {
        let mut layers = Vec::with_capacity(specs.len());
        for spec in specs {
            if matches!(
                spec,
                LayerSpec::Rough {
                    class: RoughnessClass::None,
                    ..
                }
            ) {
                continue;
            }
            let (field, fingerprint) = spec.build()?;
            layers.push(Layer {
                spec: spec.clone(),
                fingerprint,
                field,
                unbuilt: None,
            });
        }
        Ok(self.with_built_layers(layers))
    }

    fn with_built_layers(mut self, layers: Vec<Layer>) -> Self {
        self.layers = layers;
        self
    }

    pub fn plane(&self) -> &BasePlane {
        &self.plane
    }

    /// The specs of the data layers, in order.
    pub fn layer_specs(&self) -> impl Iterator<Item = &LayerSpec> {
        self.layers.iter().map(|layer| &layer.spec)
    }

    /// Whether `other` shares this ground's layer data (the same allocations).
    pub fn shares_layers_with(&self, other: &Ground) -> bool {
        self.layers.len() == other.layers.len()
            && self
                .layers
                .iter()
                .zip(&other.layers)
                .all(|(a, b)| Arc::ptr_eq(&a.field, &b.field))
    }

    /// Whether this is the paper's flat ground z = 0 (then the contact is exactly the planar
    /// model's, bit for bit).
    pub fn is_flat(&self) -> bool {
        self.plane.is_level() && self.layers.is_empty()
    }

    /// Whether layers lie on the base plane (a curved ground).
    pub(crate) fn has_layers(&self) -> bool {
        !self.layers.is_empty()
    }

    /// Whether every layer gives its second derivatives ([`Ground::curved_sample`]), which
    /// the exact partial derivatives of a contact on it need.
    pub fn provides_curvature(&self) -> bool {
        self.layers
            .iter()
            .all(|layer| layer.field.curved_sample(0.0, 0.0).is_some())
    }

    /// Height and slopes of the plane plus every layer at (x, y).
    pub fn sample(&self, x: f64, y: f64) -> SurfaceSample {
        let plane = SurfaceSample {
            height: x * self.slope_x + y * self.slope_y,
            slope_x: self.slope_x,
            slope_y: self.slope_y,
        };
        self.layers
            .iter()
            .fold(plane, |sum, layer| sum.plus(layer.field.sample(x, y)))
    }

    /// A bound on the second derivative along any horizontal direction on the segment from
    /// `start` to `end` (1/m; the plane's is 0), or `None` when a layer gives none.
    pub fn curvature_bound(&self, start: (f64, f64), end: (f64, f64)) -> Option<f64> {
        self.layers.iter().try_fold(0.0, |sum, layer| {
            Some(sum + layer.field.curvature_bound(start, end)?)
        })
    }

    /// Height, slopes and second derivatives of the plane plus every layer at (x, y), or
    /// `None` when a layer gives none.
    pub fn curved_sample(&self, x: f64, y: f64) -> Option<CurvedSample> {
        let plane = CurvedSample {
            height: x * self.slope_x + y * self.slope_y,
            slope_x: self.slope_x,
            slope_y: self.slope_y,
            smooth_reach: f64::INFINITY,
            ..CurvedSample::default()
        };
        self.layers.iter().try_fold(plane, |sum, layer| {
            Some(sum.plus(layer.field.curved_sample(x, y)?))
        })
    }

    /// Height of the ground at (x, y) (m).
    pub fn height(&self, x: f64, y: f64) -> f64 {
        let plane = x * self.slope_x + y * self.slope_y;
        self.layers
            .iter()
            .fold(plane, |sum, layer| sum + layer.field.height(x, y))
    }

    /// Heap bytes of the layers' data (reported apart from the instance's memory).
    pub fn memory_bytes(&self) -> usize {
        self.layers
            .iter()
            .map(|layer| layer.field.memory_bytes())
            .sum()
    }
}

/// Unit upward normal of a surface with slopes (∂z/∂x, ∂z/∂y).
pub fn surface_normal(slope_x: f64, slope_y: f64) -> Vector3<f64> {
    Vector3::new(-slope_x, -slope_y, 1.0).normalize()
}

/// The contact geometry of a disk of radius `radius` centred at `centre` in the plane with unit
/// normal `axle` (the wheel's axle) against the tangent plane through `point` with unit upward
/// `normal`: the disk's deepest point is centre − r·u, u the unit projection of the normal into
/// the wheel plane, so the penetration is r·|n − (n·a)a| − n·(centre − point) (for a wheel
/// upright on the surface, r minus the centre's distance).
///
/// Returns the gap (−penetration) and, while it penetrates with the centre above the plane, the
/// contact: the surface point under the deepest disk point, the normal, the tangent a × n
/// (forward along the wheel's heading, in the tangent plane) and the lateral n × t.
pub(crate) fn disk_on_plane<T: Spatial>(
    centre: &Vector3<T>,
    axle: &Vector3<T>,
    radius: f64,
    point: &Vector3<T>,
    normal: &Vector3<T>,
) -> (f64, Option<Contact<T>>) {
    disk_on_plane_when::<T, false>(centre, axle, radius, point, normal)
}

/// [`disk_on_plane`], with `ALWAYS` also where the disk does not penetrate (for the exact
/// partial derivatives of a contact the `f64` search found, whose root they polish: at a
/// grazing contact the polished root may no longer penetrate by rounding); the contact is then
/// `None` only for a degenerate geometry (the normal along the axle).
#[inline(always)]
pub(crate) fn disk_on_plane_when<T: Spatial, const ALWAYS: bool>(
    centre: &Vector3<T>,
    axle: &Vector3<T>,
    radius: f64,
    point: &Vector3<T>,
    normal: &Vector3<T>,
) -> (f64, Option<Contact<T>>) {
    let in_wheel_plane = normal - axle * normal.dot(axle);
    let reach = T::norm3(&in_wheel_plane);
    let distance = normal.dot(&(centre - point));
    let depth = reach * radius - distance;
    let penetrates = depth > 0.0 && distance > 0.0;
    if !((ALWAYS || penetrates) && reach > 0.0) {
        return (-depth.value(), None);
    }
    let towards_ground = in_wheel_plane / reach;
    let tangent = axle.cross(normal);
    let tangent_norm = T::norm3(&tangent);
    if tangent_norm <= 0.0 {
        return (-depth.value(), None);
    }
    let tangent = tangent / tangent_norm;
    (
        -depth.value(),
        Some(Contact {
            point: centre - towards_ground * constant::<T>(radius) + normal * depth,
            normal: *normal,
            tangent,
            lateral: normal.cross(&tangent),
            depth,
        }),
    )
}

/// [`surface_normal`] in the scalar `T`.
pub(crate) fn surface_normal_of<T: Spatial>(slope_x: T, slope_y: T) -> Vector3<T> {
    let normal = Vector3::new(-slope_x, -slope_y, T::one());
    normal / T::norm3(&normal)
}

/// Samples of the wheel's section searched for the closest points of a curved ground: 16
/// intervals over the disk's reach ±r (22 mm for the paper's tyre), each bracket of a local
/// minimum narrowed to [`SECTION_ROOT_TOLERANCE`] ([`section_root::bracketed_root`]).
const SECTION_INTERVALS: usize = 16;
/// How close (m) the dense search's closest section point is to the root of the distance's
/// derivative: the bracket is narrowed to 2·10⁻¹⁵ m (rounding, for s of up to r) and its end
/// nearer the root (by value) taken, in at most 48 surface samples per bracket for the paper's
/// tyre ([`section_root::evaluations_at_most`]), 4.1 on average on the obstacle grid. Eight
/// fixed regula falsi steps left the section point up to 5 mm off there (depth 1.2 mm, normal
/// 0.11), where the ramps' edges curve at ≈ 300 1/m inside one 22 mm interval and regula falsi
/// keeps one end of the bracket (test `on_the_obstacle_grid_the_section_search_converges`).
/// Why rounding, not 10⁻⁹ m: there the normal still moves by z″·Δs ≈ 2·10⁻⁷ with the step
/// count, and at 10⁻¹² m the central differences of the contact forces still departed from
/// their exact derivatives by 4·10⁻⁵ in one column of 1559 (`directional_derivatives.rs`, the
/// grid setup); at 10⁻¹⁵ m the worst is 0.07 of the bound, for 0.3 samples per bracket more
/// than 10⁻¹².
pub(crate) const SECTION_ROOT_TOLERANCE: f64 = 1e-15;

/// A disk (as in [`disk_on_plane`]) against the smooth ground plus a constant `extra` height;
/// calls `visit` with each contact and its closest section point s (along `heading` from the
/// centre: the root the exact partial derivatives polish and differentiate,
/// `terrain/ground_scalar.rs`) and returns the smallest gap (the switching function of the
/// wheel's touchdown).
///
/// On the base plane alone the tangent plane below the centre is the plane: one exact contact.
/// With curved layers, the contacts are the local minima of the distance from the centre to the
/// ground's section in the vertical plane along `heading` (s ∈ [−r, r]), as the polyline
/// contact takes the closest point of each segment: d/ds of |C − Q(s)|²/2 = s − (c_z − z(s))·z'(s)
/// changes sign from − to + between two samples, and a bracketing search converged to rounding
/// finds the point ([`SECTION_ROOT_TOLERANCE`]). Each
/// such point's tangent plane (the ground's 3-D normal there) gives the tilted disk's depth
/// ([`disk_on_plane`]). So a disk rolling onto a ramp touches it before its centre is above
/// it, and the ground and a ramp at a concave foot both push (each penetration once, as the
/// Voronoi rule of the obstacle's polyline).
pub(crate) fn disk_on_ground(
    ground: &Ground,
    extra: f64,
    centre: &Vector3<f64>,
    heading: &nalgebra::Vector2<f64>,
    axle: &Vector3<f64>,
    radius: f64,
    mut visit: impl FnMut(&Contact, f64),
) -> f64 {
    if ground.layers.is_empty() {
        let sample = ground.sample(centre.x, centre.y);
        let point = Vector3::new(centre.x, centre.y, sample.height + extra);
        let normal = surface_normal(sample.slope_x, sample.slope_y);
        let (gap, contact) = disk_on_plane(centre, axle, radius, &point, &normal);
        if let Some(contact) = contact {
            visit(&contact, 0.0);
        }
        return gap;
    }
    if let Some(gap) =
        disk_on_gently_curved_ground(ground, extra, centre, heading, axle, radius, &mut visit)
    {
        return gap;
    }
    disk_on_ground_densely(ground, extra, centre, heading, axle, radius, visit)
}

/// [`disk_on_ground`]'s dense search of the section (any curved ground).
fn disk_on_ground_densely(
    ground: &Ground,
    extra: f64,
    centre: &Vector3<f64>,
    heading: &nalgebra::Vector2<f64>,
    axle: &Vector3<f64>,
    radius: f64,
    visit: impl FnMut(&Contact, f64),
) -> f64 {
    let converged = |low, high, f: &mut dyn FnMut(f64) -> (f64, SectionCarried)| {
        section_root::bracketed_root(low, high, SECTION_ROOT_TOLERANCE, f)
    };
    disk_on_ground_densely_by(
        ground, extra, centre, heading, axle, radius, visit, converged,
    )
}

/// What a section sample carries to the contact: the section point and the surface sample there.
type SectionCarried = (Vector3<f64>, SurfaceSample);

/// [`disk_on_ground_densely`] with each bracket's closest point found by `refine` (from the
/// bracket's ends and the section's function; the tests compare other refinements).
#[allow(clippy::too_many_arguments)]
fn disk_on_ground_densely_by(
    ground: &Ground,
    extra: f64,
    centre: &Vector3<f64>,
    heading: &nalgebra::Vector2<f64>,
    axle: &Vector3<f64>,
    radius: f64,
    mut visit: impl FnMut(&Contact, f64),
    mut refine: impl FnMut(
        End<SectionCarried>,
        End<SectionCarried>,
        &mut dyn FnMut(f64) -> (f64, SectionCarried),
    ) -> End<SectionCarried>,
) -> f64 {
    // The section point at s and the derivative of the squared distance / 2 there.
    let at = |s: f64| {
        let x = centre.x + heading.x * s;
        let y = centre.y + heading.y * s;
        let sample = ground.sample(x, y);
        let z = sample.height + extra;
        let slope = heading.x * sample.slope_x + heading.y * sample.slope_y;
        (Vector3::new(x, y, z), sample, s - (centre.z - z) * slope)
    };
    let mut smallest_gap = f64::INFINITY;
    // The contact at a section point (`at`'s point and sample there).
    let touch = |(point, sample): (Vector3<f64>, SurfaceSample),
                 root: f64,
                 visit: &mut dyn FnMut(&Contact, f64),
                 smallest_gap: &mut f64| {
        let normal = surface_normal(sample.slope_x, sample.slope_y);
        let (gap, contact) = disk_on_plane(centre, axle, radius, &point, &normal);
        *smallest_gap = smallest_gap.min(gap);
        if let Some(contact) = contact {
            visit(&contact, root);
        }
    };
    let step = 2.0 * radius / SECTION_INTERVALS as f64;
    let end_at = |s: f64| {
        let (point, sample, value) = at(s);
        End {
            at: s,
            value,
            carried: (point, sample),
        }
    };
    let mut previous = end_at(-radius);
    for k in 1..=SECTION_INTERVALS {
        let current = end_at(-radius + step * k as f64);
        let (low, high) = (previous, current);
        previous = current;
        if !(low.value < 0.0 && high.value >= 0.0) {
            continue;
        }
        let root = refine(low, high, &mut |s| {
            let end = end_at(s);
            (end.value, end.carried)
        });
        touch(root.carried, root.at, &mut visit, &mut smallest_gap);
    }
    if smallest_gap == f64::INFINITY {
        // No closest point inside the reach (a wheel high above steep ground): the gap to the
        // tangent plane below the centre, still a continuous switching function.
        let (point, sample, _) = at(0.0);
        let normal = surface_normal(sample.slope_x, sample.slope_y);
        smallest_gap = disk_on_plane(centre, axle, radius, &point, &normal).0;
    }
    smallest_gap
}

/// The fast path's condition: the ground's curvature bound K and the distance bound A from
/// the centre to the section's points must satisfy A·K ≤ this, so that the derivative of
/// [`disk_on_ground`]'s distance function, 1 + z′² − (c_z − z)·z″, is at least 0.05 along the
/// whole reach (one closest point at most).
const MONOTONE_MARGIN: f64 = 0.95;
/// Newton steps at most (the fast path gives way to the dense search beyond).
const NEWTON_STEPS: usize = 12;
/// Newton's last step (m): once a step is at most this long (and stays in the sample's cells,
/// [`CurvedSample::smooth_reach`]), the point it lands on is taken from the second-order
/// expansion of the sample it starts from (no further sample). The expansion's error is
/// z‴·δ³/6 < 10⁻¹¹ m for the rough ground's z‴ (tens of 1/m² at most), and the root's, one Newton
/// step after an error of δ, of the order f″/f′·δ² ≈ 10⁻⁸ m. The depth of a cambered disk moves
/// with the root to first order (the closest point is the section's, not the tilted disk's),
/// by about K·r·sin(camber) per metre: 10⁻⁹ m here. Typically two samples: below the centre
/// and one Newton step on.
const EXTRAPOLATION_STEP: f64 = 1e-4;

/// [`disk_on_ground`] where the ground curves gently enough under the wheel that its section
/// has at most one closest point to the centre within the reach: Newton on the distance
/// function's derivative f(s) = s − (c_z − z(s))·z′(s), f′ = 1 + z′² − (c_z − z)·z″, with the
/// second derivatives of the surface, safeguarded by bisection in [−r, r]; typically two
/// surface samples instead of the dense search's 28 ([`EXTRAPOLATION_STEP`]). The same contact
/// (depth to 10⁻⁸ m) as the dense search, which finds exactly one closest point there too.
///
/// Uniqueness: with K the layers' bound on z″ along any direction on the section's segment
/// ([`Ground::curvature_bound`]), |z(s) − z(0)| ≤ |s|·|z′(0)| + s²·K/2, so |c_z − z(s)| ≤ A =
/// |c_z − z(0)| + r·|z′(0)| + r²·K/2 and f′ ≥ 1 − A·K ≥ 0.05 under [`MONOTONE_MARGIN`]: f rises
/// strictly, one root at most. `None` (take the dense search) where a layer gives no bound (a
/// measured grid), the bound fails (steep curvature: classes F–H in places, a wheel far above
/// the ground) or Newton does not settle.
fn disk_on_gently_curved_ground(
    ground: &Ground,
    extra: f64,
    centre: &Vector3<f64>,
    heading: &nalgebra::Vector2<f64>,
    axle: &Vector3<f64>,
    radius: f64,
    visit: &mut impl FnMut(&Contact, f64),
) -> Option<f64> {
    let curvature_bound = ground.curvature_bound(
        (centre.x - heading.x * radius, centre.y - heading.y * radius),
        (centre.x + heading.x * radius, centre.y + heading.y * radius),
    )?;
    // The section point at s; f(s), f′(s) there.
    let at = |s: f64| -> Option<(Vector3<f64>, CurvedSample, f64, f64)> {
        let x = centre.x + heading.x * s;
        let y = centre.y + heading.y * s;
        let sample = ground.curved_sample(x, y)?;
        let z = sample.height + extra;
        let slope = heading.x * sample.slope_x + heading.y * sample.slope_y;
        let curvature = heading.x * heading.x * sample.curvature_xx
            + 2.0 * heading.x * heading.y * sample.curvature_xy
            + heading.y * heading.y * sample.curvature_yy;
        let above = centre.z - z;
        Some((
            Vector3::new(x, y, z),
            sample,
            s - above * slope,
            1.0 + slope * slope - above * curvature,
        ))
    };
    let below_centre = at(0.0)?;
    let (point, sample, _, _) = below_centre;
    let slope = heading.x * sample.slope_x + heading.y * sample.slope_y;
    let distance_bound =
        (centre.z - point.z).abs() + radius * slope.abs() + 0.5 * radius * radius * curvature_bound;
    // Also refused for a NaN bound.
    let monotone = distance_bound * curvature_bound <= MONOTONE_MARGIN;
    if !monotone {
        return None;
    }
    let tangent_plane_gap = |point: &Vector3<f64>, sample: &CurvedSample| {
        let normal = surface_normal(sample.slope_x, sample.slope_y);
        disk_on_plane(centre, axle, radius, point, &normal)
    };
    // f rises strictly on [−r, r]: the root is above every s with f < 0 and below every s with
    // f ≥ 0. An end is only known to bracket the root once sampled.
    let (mut low, mut high) = ((-radius, false), (radius, false));
    let (mut s, mut current) = (0.0, below_centre);
    for _ in 0..NEWTON_STEPS {
        let (point, sample, value, derivative) = current;
        if value < 0.0 {
            low = (s, true);
        } else {
            high = (s, true);
        }
        let step = -value / derivative;
        let mut next = s + step;
        if step.abs() <= EXTRAPOLATION_STEP.min(sample.smooth_reach)
            && next > low.0
            && next < high.0
        {
            // The last Newton step lands within the second-order expansion of this sample (in
            // its cells: the surface's second derivatives jump at cell lines).
            let (dx, dy) = (heading.x * step, heading.y * step);
            let height = sample.height
                + sample.slope_x * dx
                + sample.slope_y * dy
                + 0.5
                    * (sample.curvature_xx * dx * dx
                        + 2.0 * sample.curvature_xy * dx * dy
                        + sample.curvature_yy * dy * dy);
            let slope_x = sample.slope_x + sample.curvature_xx * dx + sample.curvature_xy * dy;
            let slope_y = sample.slope_y + sample.curvature_xy * dx + sample.curvature_yy * dy;
            let root = Vector3::new(point.x + dx, point.y + dy, height + extra);
            let normal = surface_normal(slope_x, slope_y);
            let (gap, contact) = disk_on_plane(centre, axle, radius, &root, &normal);
            if let Some(contact) = contact {
                visit(&contact, s + step);
            }
            return Some(gap);
        }
        if !(next > low.0 && next < high.0) {
            let (end, known) = if next >= high.0 { high } else { low };
            if !known {
                // Newton points beyond an unsampled end of the reach: sample it.
                let at_end = at(end)?;
                let (_, _, end_value, _) = at_end;
                let beyond = if end > 0.0 {
                    end_value < 0.0
                } else {
                    end_value >= 0.0
                };
                if beyond {
                    // The closest point lies outside the reach: no contact, and the gap to the
                    // tangent plane below the centre (as the dense search's).
                    let (point, sample, _, _) = below_centre;
                    return Some(tangent_plane_gap(&point, &sample).0);
                }
                (s, current) = (end, at_end);
                continue;
            }
            next = 0.5 * (s + end);
        }
        s = next;
        current = at(s)?;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::terrain::SplitMix64;

    const RADIUS: f64 = 0.1785;

    /// The gap and the one contact of a disk heading along +x.
    fn on_ground(
        ground: &Ground,
        centre: &Vector3<f64>,
        axle: &Vector3<f64>,
    ) -> (f64, Option<Contact>) {
        let mut found = None;
        let gap = disk_on_ground(
            ground,
            0.0,
            centre,
            &nalgebra::Vector2::x(),
            axle,
            RADIUS,
            |c, _| found = Some(*c),
        );
        (gap, found)
    }

    /// Every contact and the gap of a disk by one search.
    fn contacts_by(search: impl Fn(&mut dyn FnMut(&Contact)) -> f64) -> (f64, Vec<Contact>) {
        let mut found = Vec::new();
        let gap = search(&mut |c: &Contact| found.push(*c));
        (gap, found)
    }

    /// Where the fast path applies (one closest point within the reach), it finds the dense
    /// search's contact: the same gap and depth to 10⁻⁸ m, point and normal to 10⁻⁵; and it
    /// applies almost everywhere on class C and D ground (wheels within ±3 cm of rest depth).
    #[test]
    fn the_gently_curved_path_finds_the_dense_search_contact() {
        let mut generator = SplitMix64::new(7);
        let mut uniform = || (generator.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        // Class F curves too sharply for the bound almost everywhere (the dense search serves it).
        for (class, expected_share) in [
            (RoughnessClass::C, 0.99),
            (RoughnessClass::D, 0.95),
            (RoughnessClass::F, 0.0),
        ] {
            let ground = Ground::new(BasePlane {
                grade: 0.05,
                cross_slope: -0.03,
            })
            .with_layers(&[LayerSpec::Rough { class, seed: 3 }])
            .unwrap_or_else(|e| panic!("{e}"));
            let (mut fast, mut total, mut touching) = (0, 0, 0);
            for _ in 0..4000 {
                let (x, y) = (uniform() * 300.0 - 150.0, uniform() * 300.0 - 150.0);
                let angle = uniform() * std::f64::consts::TAU;
                let heading = nalgebra::Vector2::new(angle.cos(), angle.sin());
                let tilt = (uniform() - 0.5) * 0.2;
                let axle =
                    Vector3::new(-heading.y * tilt.cos(), heading.x * tilt.cos(), tilt.sin());
                let centre =
                    Vector3::new(x, y, ground.height(x, y) + RADIUS - 0.03 + uniform() * 0.06);
                let extra = 0.0;
                let dense = contacts_by(|visit| {
                    disk_on_ground_densely(
                        &ground,
                        extra,
                        &centre,
                        &heading,
                        &axle,
                        RADIUS,
                        |c, _| visit(c),
                    )
                });
                let mut found = Vec::new();
                let Some(gap) = disk_on_gently_curved_ground(
                    &ground,
                    extra,
                    &centre,
                    &heading,
                    &axle,
                    RADIUS,
                    &mut |c: &Contact, _| found.push(*c),
                ) else {
                    total += 1;
                    continue;
                };
                total += 1;
                fast += 1;
                touching += usize::from(!found.is_empty());
                assert!(
                    (gap - dense.0).abs() < 1e-8,
                    "{class:?} gap {gap} {} fast {found:?} dense {:?} centre {centre:?} heading {heading:?} axle {axle:?}",
                    dense.0, dense.1
                );
                assert_eq!(found.len(), dense.1.len(), "{class:?} at ({x}, {y})");
                for (a, b) in found.iter().zip(&dense.1) {
                    assert!((a.depth - b.depth).abs() < 1e-8, "{a:?} {b:?}");
                    // The root to ≈ 10⁻⁶ m (EXTRAPOLATION_STEP), the dense search's regula falsi
                    // to about as much: the points and normals agree to 10⁻⁵.
                    assert!((a.point - b.point).norm() < 1e-5, "{a:?} {b:?}");
                    assert!((a.normal - b.normal).norm() < 1e-5, "{a:?} {b:?}");
                }
            }
            let share = fast as f64 / total as f64;
            println!("{class:?}: fast path {share:.4} of {total}, {touching} touching");
            assert!(share >= expected_share, "{class:?}: {share}");
            assert!(touching >= fast / 4, "{class:?}: {touching}");
        }
    }

    /// A refinement of one bracket (`disk_on_ground_densely_by`'s `refine`).
    type Refinement<'a> = dyn FnMut(
            End<SectionCarried>,
            End<SectionCarried>,
            &mut dyn FnMut(f64) -> (f64, SectionCarried),
        ) -> End<SectionCarried>
        + 'a;

    /// `f` at `at`, which replaces the bracket's end of its sign (a value < 0 the low end).
    fn narrow(
        low: &mut End<SectionCarried>,
        high: &mut End<SectionCarried>,
        at: f64,
        f: &mut dyn FnMut(f64) -> (f64, SectionCarried),
    ) -> End<SectionCarried> {
        let (value, carried) = f(at);
        let end = End { at, value, carried };
        if value < 0.0 {
            *low = end;
        } else {
            *high = end;
        }
        end
    }

    /// The 8 fixed regula falsi steps the dense search took before (with their fixed-point
    /// exit), for the comparison below.
    fn eight_regula_falsi_steps(
        mut low: End<SectionCarried>,
        mut high: End<SectionCarried>,
        f: &mut dyn FnMut(f64) -> (f64, SectionCarried),
    ) -> End<SectionCarried> {
        let mut root: Option<End<SectionCarried>> = None;
        for _ in 0..8 {
            let span = high.value - low.value;
            let next = if span > 0.0 {
                low.at - low.value * (high.at - low.at) / span
            } else {
                0.5 * (low.at + high.at)
            };
            if root.is_some_and(|root| root.at.to_bits() == next.to_bits()) {
                break;
            }
            root = Some(narrow(&mut low, &mut high, next, f));
        }
        root.unwrap_or(high)
    }

    /// Three errors in metres, as text.
    fn figures(errors: &[f64; 3]) -> String {
        format!(
            "{:.2e} m, {:.2e} m, {:.2e}",
            errors[0], errors[1], errors[2]
        )
    }

    /// On the shipped obstacle grid (2 mm cells, the ramps' edges rounded over two cells), at
    /// random wheel poses over the ramps and the plateau: every contact of the converged search
    /// is bisection's to rounding (section point and depth within 10⁻¹⁴ m, normal 10⁻¹¹), in at
    /// most `evaluations_at_most` samples per bracket; the 8 fixed regula falsi steps of before
    /// are printed for comparison.
    #[test]
    fn on_the_obstacle_grid_the_section_search_converges() {
        let grid = MeasuredGrid::from_text(
            &crate::model::terrain::paper_obstacle_grid(),
            "obstacle.asc",
            GridPlacement::default(),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let ground = Ground::new(BasePlane::default()).with_built_layers(vec![Layer {
            spec: LayerSpec::Rough {
                class: RoughnessClass::None,
                seed: 0,
            },
            fingerprint: 0,
            field: Arc::new(grid),
            unbuilt: None,
        }]);
        let mut generator = SplitMix64::new(11);
        let mut uniform = || (generator.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let heading = nalgebra::Vector2::x();
        let most = section_root::evaluations_at_most(2.0 * RADIUS / 16.0, SECTION_ROOT_TOLERANCE);
        let (mut worst_before, mut worst_after) = ([0.0_f64; 3], [0.0_f64; 3]);
        let (mut brackets, mut evaluations, mut largest) = (0, 0, 0);
        let (mut grazing, mut skipped, mut before_miscounted) = (0, 0, 0);
        for _ in 0..4000 {
            let x = 1.45 + uniform() * 0.65;
            let tilt = (uniform() - 0.5) * 0.1;
            let axle = Vector3::new(0.0, tilt.cos(), tilt.sin());
            let top = (0..=32)
                .map(|k| ground.height(x - RADIUS + RADIUS * f64::from(k) / 16.0, 0.0))
                .fold(f64::NEG_INFINITY, f64::max);
            let centre = Vector3::new(x, 0.0, top + RADIUS - uniform() * 0.03);
            let search = |refine: &mut Refinement| {
                let mut found = Vec::new();
                let gap = disk_on_ground_densely_by(
                    &ground,
                    0.0,
                    &centre,
                    &heading,
                    &axle,
                    RADIUS,
                    |c, s| found.push((*c, s)),
                    refine,
                );
                (gap, found)
            };
            // The fully converged roots, where each bracket holds one (sign changes of the
            // section's function at 256 points across it; several roots in one 22 mm
            // interval, at the ramps' feet and tops, let each method converge to another).
            let mut several_roots = false;
            let reference = search(&mut |low, high, f| {
                let changes = (0..=256)
                    .map(|k| f(low.at + (high.at - low.at) * f64::from(k) / 256.0).0 < 0.0)
                    .collect::<Vec<_>>()
                    .windows(2)
                    .filter(|pair| pair[0] != pair[1])
                    .count();
                several_roots |= changes > 1;
                // Bisection to rounding: another method's root.
                let (mut low, mut high) = (low, high);
                for _ in 0..80 {
                    let middle = 0.5 * (low.at + high.at);
                    if middle <= low.at || middle >= high.at {
                        break;
                    }
                    narrow(&mut low, &mut high, middle, f);
                }
                if high.value.abs() <= low.value.abs() {
                    high
                } else {
                    low
                }
            });
            if several_roots {
                skipped += 1;
                continue;
            }
            let mut counted = |low, high, f: &mut dyn FnMut(f64) -> (f64, SectionCarried)| {
                let mut count = 0;
                let end = section_root::bracketed_root(low, high, SECTION_ROOT_TOLERANCE, |s| {
                    count += 1;
                    f(s)
                });
                brackets += 1;
                evaluations += count;
                largest = largest.max(count);
                end
            };
            let (reference_gap, reference) = reference;
            let (after_gap, after) = search(&mut counted);
            let (_, before) = search(&mut eight_regula_falsi_steps);
            assert!(
                (after_gap - reference_gap).abs() <= 1e-9,
                "{after_gap} {reference_gap}"
            );
            if after.len() != reference.len() {
                // A grazing contact, penetrating by less than the roots' differences move it.
                assert!(reference_gap.abs() <= 1e-9, "{reference_gap} at x {x}");
                grazing += 1;
                continue;
            }
            if before.len() != reference.len() {
                // The unconverged root's tangent plane makes or misses a contact.
                before_miscounted += 1;
                continue;
            }
            for (((a, s_a), (b, s_b)), (r, s_r)) in after.iter().zip(&before).zip(&reference) {
                let errors = |c: &Contact, s: f64| {
                    [
                        (s - s_r).abs(),
                        (c.depth - r.depth).abs(),
                        (c.normal - r.normal).norm(),
                    ]
                };
                for (worst, error) in [
                    (&mut worst_after, errors(a, *s_a)),
                    (&mut worst_before, errors(b, *s_b)),
                ] {
                    for (w, e) in worst.iter_mut().zip(error) {
                        *w = w.max(e);
                    }
                }
            }
        }
        println!(
            "obstacle grid, {brackets} brackets: section point, depth, normal off by at most \
             {} with 8 regula falsi steps, {} converged; \
             {:.2} samples per bracket, at most {largest} (bound {most}); {grazing} grazing, \
             {skipped} poses with several roots in a bracket; the 8 steps made or missed a \
             contact at {before_miscounted} poses",
            figures(&worst_before),
            figures(&worst_after),
            evaluations as f64 / brackets as f64
        );
        assert!(largest <= most, "{largest}");
        assert!(worst_after[0] <= 1e-14, "{worst_after:?}");
        assert!(
            worst_after[1] <= 1e-14 && worst_after[2] <= 1e-11,
            "{worst_after:?}"
        );
        assert!(brackets >= 3000 && grazing <= 40, "{brackets} {grazing}");
    }

    #[test]
    fn plane_height_and_slopes() {
        let plane = BasePlane {
            grade: 0.1,
            cross_slope: -0.2,
        };
        let s = Ground::new(plane).sample(2.0, 3.0);
        assert!((s.height - (2.0 * 0.1f64.tan() - 3.0 * 0.2f64.tan())).abs() < 1e-15);
        assert_eq!(s, plane.sample(2.0, 3.0));
        assert!(Ground::default().is_flat() && !Ground::new(plane).is_flat());
    }

    #[test]
    fn upright_disk_on_a_slope_touches_along_the_normal() {
        // A wheel standing perpendicular to a 10° grade, its centre 0.17 m from the plane.
        let grade: f64 = 10f64.to_radians();
        let ground = Ground::new(BasePlane {
            grade,
            cross_slope: 0.0,
        });
        let normal = surface_normal(grade.tan(), 0.0);
        let foot = Vector3::new(1.0, 0.0, grade.tan());
        let centre = foot + normal * 0.17;
        let (gap, contact) = on_ground(&ground, &centre, &Vector3::y());
        let contact = contact.unwrap_or_default();
        assert!((gap + (RADIUS - 0.17)).abs() < 1e-12, "{gap}");
        assert!((contact.depth - (RADIUS - 0.17)).abs() < 1e-12);
        assert!((contact.point - foot).norm() < 1e-12, "{:?}", contact.point);
        assert!((contact.normal - normal).norm() < 1e-12);
        // Forward tangent runs up the grade.
        let up_the_grade = Vector3::new(grade.cos(), 0.0, grade.sin());
        assert!((contact.tangent - up_the_grade).norm() < 1e-12);
        assert!((contact.lateral - Vector3::y()).norm() < 1e-12);
    }

    #[test]
    fn a_vertical_disk_on_a_cross_slope_touches_with_its_rim_side() {
        // A vertical wheel on a cross slope φ reaches r·cos φ toward the plane.
        let phi: f64 = 20f64.to_radians();
        let ground = Ground::new(BasePlane {
            grade: 0.0,
            cross_slope: phi,
        });
        let centre = Vector3::new(0.0, 0.0, 0.17);
        let (gap, contact) = on_ground(&ground, &centre, &Vector3::y());
        let distance = 0.17 * phi.cos();
        assert!(
            (gap - (distance - RADIUS * phi.cos())).abs() < 1e-12,
            "{gap}"
        );
        let contact = contact.unwrap_or_default();
        // On the plane, under the disk's lowest point (straight below the centre).
        assert!((contact.point.z - contact.point.y * phi.tan()).abs() < 1e-12);
        assert!(contact.point.x.abs() < 1e-12 && contact.point.y < 0.0);
        // Tilted with the slope, the same disk is upright on it and reaches r.
        let axle = Vector3::new(0.0, phi.cos(), phi.sin());
        let (tilted, _) = on_ground(&ground, &centre, &axle);
        assert!((tilted - (distance - RADIUS)).abs() < 1e-12, "{tilted}");
    }

    #[test]
    fn a_wheel_clear_of_the_ground_has_a_positive_gap() {
        let ground = Ground::new(BasePlane {
            grade: 0.2,
            cross_slope: 0.1,
        });
        let centre = Vector3::new(0.5, -0.3, ground.height(0.5, -0.3) + 0.5);
        let (gap, contact) = on_ground(&ground, &centre, &Vector3::y());
        assert!(gap > 0.0 && contact.is_none());
    }
}
