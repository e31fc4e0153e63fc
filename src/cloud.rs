//! `PointCloud`: N points of (x, y, z, reflectance) in `f32`, the KITTI layout.

use crate::error::{Error, Result};

/// Number of `f32` fields per point: x, y, z, reflectance.
pub const FIELDS: usize = 4;

/// A point cloud stored as one flat row-major `N x 4` buffer.
///
/// The flat layout is what a KITTI `.bin` holds and what numpy sees, so
/// reading, writing and handing the cloud to Python never reshuffle memory.
/// Every constructor rejects NaN and infinite values: later stages (grids,
/// means, rotations) would turn one bad point into a silently wrong result.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointCloud {
    data: Vec<f32>,
}

impl PointCloud {
    /// A cloud from a flat `N x 4` buffer. `what` names the source in errors.
    pub fn from_flat(data: Vec<f32>, what: &str) -> Result<Self> {
        if !data.len().is_multiple_of(FIELDS) {
            return Err(Error::invalid(
                what,
                format!("expected a multiple of {FIELDS} values (x, y, z, reflectance), got {}", data.len()),
            ));
        }
        check_finite(&data, FIELDS, what)?;
        Ok(PointCloud { data })
    }

    /// A cloud from a flat `N x 4` buffer its maker knows to be finite.
    pub(crate) fn from_finite_flat(data: Vec<f32>) -> Self {
        debug_assert!(data.len().is_multiple_of(FIELDS) && data.iter().all(|v| v.is_finite()));
        PointCloud { data }
    }

    /// A cloud from xyz triples; reflectance is set to 0.
    pub fn from_xyz(xyz: &[[f32; 3]], what: &str) -> Result<Self> {
        let mut data = Vec::with_capacity(xyz.len() * FIELDS);
        for p in xyz {
            data.extend_from_slice(&[p[0], p[1], p[2], 0.0]);
        }
        Self::from_flat(data, what)
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.data.len() / FIELDS
    }

    /// True when the cloud holds no point.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The points as `[x, y, z, reflectance]` rows.
    pub fn points(&self) -> &[[f32; FIELDS]] {
        self.data.as_chunks::<FIELDS>().0
    }

    /// The xyz coordinates of point `i`.
    pub fn xyz(&self, i: usize) -> [f32; 3] {
        let p = &self.points()[i];
        [p[0], p[1], p[2]]
    }

    /// All xyz coordinates, copied into their own buffer.
    pub fn xyz_vec(&self) -> Vec<[f32; 3]> {
        self.points().iter().map(|p| [p[0], p[1], p[2]]).collect()
    }

    /// The flat `N x 4` buffer.
    pub fn as_flat(&self) -> &[f32] {
        &self.data
    }

    /// The flat `N x 4` buffer, moved out.
    pub fn into_flat(self) -> Vec<f32> {
        self.data
    }

    /// A new cloud of the points at `indices`, in that order.
    ///
    /// Indices come from the library itself; an out-of-range index is a bug
    /// and panics like slice indexing.
    pub fn select(&self, indices: &[u32]) -> PointCloud {
        let pts = self.points();
        let mut data = Vec::with_capacity(indices.len() * FIELDS);
        for &i in indices {
            data.extend_from_slice(&pts[i as usize]);
        }
        PointCloud { data }
    }
}

/// Fails with [`Error::NonFinite`] on the first NaN or infinite value of a
/// flat buffer of `stride` values per point.
pub fn check_finite(data: &[f32], stride: usize, what: &str) -> Result<()> {
    match data.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(k) => Err(Error::NonFinite { what: what.to_string(), index: k / stride.max(1), value: data[k] }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_ragged_and_non_finite() {
        assert!(PointCloud::from_flat(vec![0.0; 7], "x").is_err());
        let err = PointCloud::from_flat(vec![0.0, 0.0, 0.0, 0.0, 1.0, f32::NAN, 0.0, 0.0], "c").unwrap_err();
        assert!(matches!(err, Error::NonFinite { index: 1, .. }), "{err}");
        assert!(PointCloud::from_flat(vec![], "c").unwrap().is_empty());
    }

    #[test]
    fn select_keeps_order() {
        let c = PointCloud::from_xyz(&[[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]], "c").unwrap();
        let s = c.select(&[1, 0, 1]);
        assert_eq!(s.len(), 3);
        assert_eq!(s.xyz(0), [1.0, 2.0, 3.0]);
    }
}
