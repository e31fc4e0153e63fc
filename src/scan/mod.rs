//! Whole sweeps: re-centring, range and height crops, ground removal, the
//! sweep-to-segments pipeline and the geometry (boxes, footprints) of its
//! segments.

pub(crate) mod boxes;
pub(crate) mod ground;
pub(crate) mod prepare;
