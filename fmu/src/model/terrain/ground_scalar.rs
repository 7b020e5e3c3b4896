//! The ground's height field at a point of the generic scalar ([`crate::model::scalar`]): the
//! terrain generators (rough ground, measured grids) stay `f64`; a query at a dual point is
//! their `f64` sample at its value carried forward by the chain rule, with the gradient for
//! the height and the Hessian for the slopes (so a normal built from the slopes has its exact
//! derivative too).

use nalgebra::{Vector2, Vector3};

use super::surface::{self, disk_on_plane, disk_on_plane_when, surface_normal_of, Ground};
use super::Contact;
use crate::model::scalar::{Dual64, Spatial};

/// Height and slopes (∂z/∂x, ∂z/∂y) of the ground at one point, in the scalar `T`.
#[derive(Debug, Clone, Copy)]
pub struct GroundPoint<T> {
    pub height: T,
    pub slope_x: T,
    pub slope_y: T,
}

/// A scalar the contact geometry runs on: `f64` samples the ground itself, [`Dual64`] by the
/// chain rule from an `f64` sample.
pub trait GroundScalar: Spatial {
    /// The ground (plane and layers) at (`x`, `y`).
    fn ground_at(ground: &Ground, x: Self, y: Self) -> GroundPoint<Self>;
    /// The ground's height at (`x`, `y`).
    fn ground_height(ground: &Ground, x: Self, y: Self) -> Self;
    /// `surface::disk_on_ground`: the contacts of a disk against the smooth ground plus the
    /// constant `extra`, and the smallest gap.
    #[allow(clippy::too_many_arguments)]
    fn disk_on_ground(
        ground: &Ground,
        extra: f64,
        centre: &Vector3<Self>,
        heading: &Vector2<Self>,
        axle: &Vector3<Self>,
        radius: f64,
        visit: &mut impl FnMut(&Contact<Self>),
    ) -> f64;
}

impl GroundScalar for f64 {
    #[inline(always)]
    fn ground_at(ground: &Ground, x: f64, y: f64) -> GroundPoint<f64> {
        let sample = ground.sample(x, y);
        GroundPoint {
            height: sample.height,
            slope_x: sample.slope_x,
            slope_y: sample.slope_y,
        }
    }
    #[inline(always)]
    fn ground_height(ground: &Ground, x: f64, y: f64) -> f64 {
        ground.height(x, y)
    }
    #[inline(always)]
    fn disk_on_ground(
        ground: &Ground,
        extra: f64,
        centre: &Vector3<f64>,
        heading: &Vector2<f64>,
        axle: &Vector3<f64>,
        radius: f64,
        visit: &mut impl FnMut(&Contact),
    ) -> f64 {
        surface::disk_on_ground(
            ground,
            extra,
            centre,
            heading,
            axle,
            radius,
            |contact, _| visit(contact),
        )
    }
}

impl GroundScalar for Dual64 {
    /// z(x + dx) = z + ∇z·dx and ∇z(x + dx) = ∇z + H·dx to first order in the derivative
    /// parts dx. Every layer gives its second derivatives (rough ground, measured grids:
    /// [`Ground::provides_curvature`]); a layer that gave none would leave the slopes'
    /// derivative parts NaN, failing the evaluation as non-finite rather than answering a
    /// wrong derivative.
    fn ground_at(ground: &Ground, x: Dual64, y: Dual64) -> GroundPoint<Dual64> {
        let (dx, dy) = (x.eps, y.eps);
        match ground.curved_sample(x.re, y.re) {
            Some(sample) => GroundPoint {
                height: Dual64::new(sample.height, sample.slope_x * dx + sample.slope_y * dy),
                slope_x: Dual64::new(
                    sample.slope_x,
                    sample.curvature_xx * dx + sample.curvature_xy * dy,
                ),
                slope_y: Dual64::new(
                    sample.slope_y,
                    sample.curvature_xy * dx + sample.curvature_yy * dy,
                ),
            },
            None => {
                let sample = ground.sample(x.re, y.re);
                GroundPoint {
                    height: Dual64::new(sample.height, sample.slope_x * dx + sample.slope_y * dy),
                    slope_x: Dual64::new(sample.slope_x, f64::NAN),
                    slope_y: Dual64::new(sample.slope_y, f64::NAN),
                }
            }
        }
    }
    fn ground_height(ground: &Ground, x: Dual64, y: Dual64) -> Dual64 {
        Self::ground_at(ground, x, y).height
    }

    /// On the base plane alone, the tangent plane below the centre in dual numbers. On curved
    /// ground, the `f64` search finds the contacts; each one's closest section point s* (the
    /// root of f(s) = s − (c_z − z(s))·z′(s), the derivative of half the squared distance
    /// from the centre to the section point at s) is polished by Newton in `f64` from the
    /// search's own root (converged to 10⁻¹² m by the dense search, to ~10⁻⁸ m by the gently
    /// curved ground's Newton), then ONE Newton step in dual numbers, s* − f(s*)/f′(s*) with f
    /// evaluated at the dual centre and heading, gives s and its exact first derivative (the
    /// implicit function theorem: ds = −(∂f/∂p·dp)/f′). The tangent plane there (the dual
    /// sample's height and slopes) gives the contact as [`disk_on_plane`] does.
    fn disk_on_ground(
        ground: &Ground,
        extra: f64,
        centre: &Vector3<Dual64>,
        heading: &Vector2<Dual64>,
        axle: &Vector3<Dual64>,
        radius: f64,
        visit: &mut impl FnMut(&Contact<Dual64>),
    ) -> f64 {
        let tangent_plane_contact = |x: Dual64, y: Dual64| {
            let sample = Self::ground_at(ground, x, y);
            let point = Vector3::new(x, y, sample.height + extra);
            let normal = surface_normal_of(sample.slope_x, sample.slope_y);
            disk_on_plane(centre, axle, radius, &point, &normal)
        };
        if !ground.has_layers() {
            let (gap, contact) = tangent_plane_contact(centre.x, centre.y);
            if let Some(contact) = contact {
                visit(&contact);
            }
            return gap;
        }
        let values = |v: &Vector3<Dual64>| v.map(|c| c.re);
        let (centre_value, axle_value) = (values(centre), values(axle));
        let heading_value = heading.map(|c| c.re);
        let mut feet = Vec::new();
        let gap = surface::disk_on_ground(
            ground,
            extra,
            &centre_value,
            &heading_value,
            &axle_value,
            radius,
            |contact: &Contact, root: f64| feet.push((*contact, root)),
        );
        for (found, foot) in feet {
            let Some((root, slope_derivative)) =
                closest_section_point(ground, extra, &centre_value, &heading_value, foot)
            else {
                // No root found: a contact without a derivative, which fails the evaluation
                // as non-finite rather than answering a wrong one.
                visit(&Contact {
                    depth: Dual64::new(0.0, f64::NAN),
                    ..Contact::default_dual()
                });
                continue;
            };
            let root = Dual64::from(root);
            let at = |s: Dual64| (centre.x + heading.x * s, centre.y + heading.y * s);
            let (x, y) = at(root);
            let sample = Self::ground_at(ground, x, y);
            let slope = heading.x * sample.slope_x + heading.y * sample.slope_y;
            let value = root - (centre.z - sample.height - extra) * slope;
            let s = root - value / slope_derivative;
            let (x, y) = at(s);
            let sample = Self::ground_at(ground, x, y);
            let point = Vector3::new(x, y, sample.height + extra);
            let normal = surface_normal_of(sample.slope_x, sample.slope_y);
            if let (_, Some(contact)) =
                disk_on_plane_when::<Dual64, true>(centre, axle, radius, &point, &normal)
            {
                visit(&with_values(&contact, &found));
            }
        }
        gap
    }
}

/// The dual contact `dual` with the values of the `f64` search's contact `value`: the
/// evaluation downstream then takes the branches the simulation takes (the search's root is
/// converged to ~1e-8 m, the polished one to rounding: a friction-circle or Fiala branch could
/// otherwise differ), and the derivative parts are the exact root's.
fn with_values(dual: &Contact<Dual64>, value: &Contact) -> Contact<Dual64> {
    let vector = |d: &Vector3<Dual64>, v: &Vector3<f64>| d.zip_map(v, |d, v| Dual64::new(v, d.eps));
    Contact {
        point: vector(&dual.point, &value.point),
        normal: vector(&dual.normal, &value.normal),
        tangent: vector(&dual.tangent, &value.tangent),
        lateral: vector(&dual.lateral, &value.lateral),
        depth: Dual64::new(value.depth, dual.depth.eps),
    }
}

/// Newton steps of [`closest_section_point`] at most.
const ROOT_POLISH_STEPS: usize = 20;

/// The root s* of f(s) = s − (c_z − z(s))·z′(s) near `start` by Newton in `f64`, and f′(s*) =
/// 1 + z′² − (c_z − z)·z″; `None` without second derivatives or when it does not settle.
fn closest_section_point(
    ground: &Ground,
    extra: f64,
    centre: &Vector3<f64>,
    heading: &Vector2<f64>,
    start: f64,
) -> Option<(f64, f64)> {
    let mut s = start;
    for _ in 0..ROOT_POLISH_STEPS {
        let sample = ground.curved_sample(centre.x + heading.x * s, centre.y + heading.y * s)?;
        let slope = heading.x * sample.slope_x + heading.y * sample.slope_y;
        let curvature = heading.x * heading.x * sample.curvature_xx
            + 2.0 * heading.x * heading.y * sample.curvature_xy
            + heading.y * heading.y * sample.curvature_yy;
        let above = centre.z - sample.height - extra;
        let value = s - above * slope;
        let derivative = 1.0 + slope * slope - above * curvature;
        // Also refuses a NaN derivative.
        if derivative.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        let step = value / derivative;
        s -= step;
        if step.abs() <= 1e-13 {
            return Some((s, derivative));
        }
    }
    None
}

impl Contact<Dual64> {
    /// A contact of zeros (placeholders of a failed query).
    fn default_dual() -> Self {
        let zero = Vector3::from_element(Dual64::from(0.0));
        Self {
            point: zero,
            normal: zero,
            tangent: zero,
            lateral: zero,
            depth: Dual64::from(0.0),
        }
    }
}
