//! One layer of the terrain surface as a height field z(x, y) (issue 13).
//!
//! The terrain is a sum of layers in the world frame (x forward, y left, z up): the base plane,
//! the paper's obstacle, ISO 8608 rough ground and a measured grid. Layers other than the
//! obstacle (whose sharp edges keep their exact polyline contact) implement [`HeightField`], so
//! that the contact sums heights and slopes without knowing where a layer came from.

/// A layer's height and slopes at one point of the world's horizontal plane.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SurfaceSample {
    /// Height above the world's z = 0 plane (m).
    pub height: f64,
    /// ∂z/∂x (1).
    pub slope_x: f64,
    /// ∂z/∂y (1).
    pub slope_y: f64,
}

impl SurfaceSample {
    /// The sum of two layers' samples (heights and slopes add).
    pub fn plus(self, other: SurfaceSample) -> SurfaceSample {
        SurfaceSample {
            height: self.height + other.height,
            slope_x: self.slope_x + other.slope_x,
            slope_y: self.slope_y + other.slope_y,
        }
    }
}

/// A layer's height with its first and second derivatives at one point (the curved-contact
/// Newton's sample, [`HeightField::curved_sample`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CurvedSample {
    pub height: f64,
    /// ∂z/∂x, ∂z/∂y (1).
    pub slope_x: f64,
    pub slope_y: f64,
    /// ∂²z/∂x², ∂²z/∂x∂y, ∂²z/∂y² (1/m).
    pub curvature_xx: f64,
    pub curvature_xy: f64,
    pub curvature_yy: f64,
    /// How far (m) from the point the layer stays one polynomial (its cell's), so that a
    /// second-order expansion of the sample is accurate to third order within it
    /// (`f64::INFINITY` for a plane).
    pub smooth_reach: f64,
}

impl CurvedSample {
    /// The sum of two layers' samples.
    pub fn plus(self, other: CurvedSample) -> CurvedSample {
        CurvedSample {
            height: self.height + other.height,
            slope_x: self.slope_x + other.slope_x,
            slope_y: self.slope_y + other.slope_y,
            curvature_xx: self.curvature_xx + other.curvature_xx,
            curvature_xy: self.curvature_xy + other.curvature_xy,
            curvature_yy: self.curvature_yy + other.curvature_yy,
            smooth_reach: self.smooth_reach.min(other.smooth_reach),
        }
    }

    /// The height and slopes alone.
    pub fn surface(&self) -> SurfaceSample {
        SurfaceSample {
            height: self.height,
            slope_x: self.slope_x,
            slope_y: self.slope_y,
        }
    }
}

/// A layer of the terrain: immutable after initialization, shared (behind an `Arc`) by an
/// instance and its FMU-state copies. Every query is finite for every finite (x, y): outside its
/// data a layer continues as documented by its type (for example a grid keeps its nearest edge
/// value), it never answers NaN.
pub trait HeightField: std::fmt::Debug + Send + Sync {
    /// Height and slopes at world (x, y) (m).
    fn sample(&self, x: f64, y: f64) -> SurfaceSample;
    /// The height alone at world (x, y) (m): [`HeightField::sample`]'s, up to rounding.
    fn height(&self, x: f64, y: f64) -> f64 {
        self.sample(x, y).height
    }
    /// Bytes of heap data this layer holds (reported apart from the instance's memory).
    fn memory_bytes(&self) -> usize;
    /// A bound on |∂²z/∂h²| over every unit horizontal direction h, valid everywhere on the
    /// horizontal segment from `start` to `end` (world (x, y), m) (1/m), or `None` when the
    /// layer gives none (then the contact searches the wheel's section densely). A layer that
    /// gives a bound also gives [`HeightField::curved_sample`].
    fn curvature_bound(&self, _start: (f64, f64), _end: (f64, f64)) -> Option<f64> {
        None
    }
    /// Height, slopes and second derivatives at (x, y); `None` for a layer without bounds.
    fn curved_sample(&self, _x: f64, _y: f64) -> Option<CurvedSample> {
        None
    }
}
