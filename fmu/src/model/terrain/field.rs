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

/// A layer of the terrain: immutable after initialization, shared (behind an `Arc`) by an
/// instance and its FMU-state copies. Every query is finite for every finite (x, y): outside its
/// data a layer continues as documented by its type (for example a grid keeps its nearest edge
/// value), it never answers NaN.
pub trait HeightField: std::fmt::Debug + Send + Sync {
    /// Height and slopes at world (x, y) (m).
    fn sample(&self, x: f64, y: f64) -> SurfaceSample;
    /// Bytes of heap data this layer holds (reported apart from the instance's memory).
    fn memory_bytes(&self) -> usize;
}
