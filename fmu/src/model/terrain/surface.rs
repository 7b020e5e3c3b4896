//! The ground under the obstacle (issue 13): the base plane (`terrain.grade`,
//! `terrain.crossSlope`) plus any further [`HeightField`] layers, summed into one surface
//! z(x, y), and the contact of a tyre disk in its (possibly tilted) wheel plane against it.
//!
//! The obstacle is not a layer here: its sharp edges keep the exact polyline contact of
//! [`super::Terrain`], which lifts its profile onto this ground (see `Terrain::for_each_contact_on`).

use std::sync::Arc;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::{Contact, HeightField, SurfaceSample};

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

/// The ground: the base plane and the extra layers, summed.
///
/// The layers are immutable and shared (`Arc`) by every copy of a chassis, so an FMU state copy
/// does not copy terrain data; they are not serialized (skipped): whoever deserializes a chassis
/// rebuilds them from its parameters with [`Ground::with_layers`] (the FMU does, and checks the
/// fingerprint it serialized).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Ground {
    plane: BasePlane,
    /// tan of the plane's slopes, computed once.
    slope_x: f64,
    slope_y: f64,
    #[serde(skip)]
    layers: Vec<Arc<dyn HeightField>>,
}

impl PartialEq for Ground {
    /// Same plane and the very same layers (shared data, compared by identity).
    fn eq(&self, other: &Self) -> bool {
        self.plane == other.plane
            && self.layers.len() == other.layers.len()
            && self
                .layers
                .iter()
                .zip(&other.layers)
                .all(|(a, b)| Arc::ptr_eq(a, b))
    }
}

impl Ground {
    /// The base plane alone (its slopes are validated by the chassis parameters).
    pub fn new(plane: BasePlane) -> Self {
        Self {
            plane,
            slope_x: plane.grade.tan(),
            slope_y: plane.cross_slope.tan(),
            layers: Vec::new(),
        }
    }

    /// The same ground with `layers` added on the plane (replacing any layers it had).
    pub fn with_layers(mut self, layers: Vec<Arc<dyn HeightField>>) -> Self {
        self.layers = layers;
        self
    }

    pub fn plane(&self) -> &BasePlane {
        &self.plane
    }

    pub fn layers(&self) -> &[Arc<dyn HeightField>] {
        &self.layers
    }

    /// Whether this is the paper's flat ground z = 0 (then the contact is exactly the planar
    /// model's, bit for bit).
    pub fn is_flat(&self) -> bool {
        self.plane.is_level() && self.layers.is_empty()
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
            .fold(plane, |sum, layer| sum.plus(layer.sample(x, y)))
    }

    /// Height of the ground at (x, y) (m).
    pub fn height(&self, x: f64, y: f64) -> f64 {
        self.sample(x, y).height
    }

    /// Heap bytes of the layers' data (reported apart from the instance's memory).
    pub fn memory_bytes(&self) -> usize {
        self.layers.iter().map(|layer| layer.memory_bytes()).sum()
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
pub(crate) fn disk_on_plane(
    centre: &Vector3<f64>,
    axle: &Vector3<f64>,
    radius: f64,
    point: &Vector3<f64>,
    normal: &Vector3<f64>,
) -> (f64, Option<Contact>) {
    let in_wheel_plane = normal - axle * normal.dot(axle);
    let reach = in_wheel_plane.norm();
    let distance = normal.dot(&(centre - point));
    let depth = radius * reach - distance;
    if !(depth > 0.0 && distance > 0.0 && reach > 0.0) {
        return (-depth, None);
    }
    let towards_ground = in_wheel_plane / reach;
    let tangent = axle.cross(normal);
    let tangent_norm = tangent.norm();
    if tangent_norm <= 0.0 {
        return (-depth, None);
    }
    let tangent = tangent / tangent_norm;
    (
        -depth,
        Some(Contact {
            point: centre - towards_ground * radius + normal * depth,
            normal: *normal,
            tangent,
            lateral: normal.cross(&tangent),
            depth,
        }),
    )
}

/// A disk (as in [`disk_on_plane`]) against the smooth ground plus a constant `extra` height:
/// the tangent plane is taken at the point below the centre, then once more below the disk's
/// deepest point found on it (exact for the plane; for a curved layer the second sample puts the
/// tangent plane where the disk touches).
pub(crate) fn disk_on_ground(
    ground: &Ground,
    extra: f64,
    centre: &Vector3<f64>,
    axle: &Vector3<f64>,
    radius: f64,
) -> (f64, Option<Contact>) {
    let tangent_plane = |x: f64, y: f64| {
        let sample = ground.sample(x, y);
        (
            Vector3::new(x, y, sample.height + extra),
            surface_normal(sample.slope_x, sample.slope_y),
        )
    };
    let (point, normal) = tangent_plane(centre.x, centre.y);
    if ground.layers.is_empty() {
        return disk_on_plane(centre, axle, radius, &point, &normal);
    }
    let in_wheel_plane = normal - axle * normal.dot(axle);
    let reach = in_wheel_plane.norm();
    let lowest = if reach > 0.0 {
        centre - in_wheel_plane * (radius / reach)
    } else {
        *centre
    };
    let (point, normal) = tangent_plane(lowest.x, lowest.y);
    disk_on_plane(centre, axle, radius, &point, &normal)
}

#[cfg(test)]
mod tests {
    use super::*;

    const RADIUS: f64 = 0.1785;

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
        let (gap, contact) = disk_on_ground(&ground, 0.0, &centre, &Vector3::y(), RADIUS);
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
        let (gap, contact) = disk_on_ground(&ground, 0.0, &centre, &Vector3::y(), RADIUS);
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
        let (tilted, _) = disk_on_ground(&ground, 0.0, &centre, &axle, RADIUS);
        assert!((tilted - (distance - RADIUS)).abs() < 1e-12, "{tilted}");
    }

    #[test]
    fn a_wheel_clear_of_the_ground_has_a_positive_gap() {
        let ground = Ground::new(BasePlane {
            grade: 0.2,
            cross_slope: 0.1,
        });
        let centre = Vector3::new(0.5, -0.3, ground.height(0.5, -0.3) + 0.5);
        let (gap, contact) = disk_on_ground(&ground, 0.0, &centre, &Vector3::y(), RADIUS);
        assert!(gap > 0.0 && contact.is_none());
    }
}
