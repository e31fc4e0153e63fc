//! Whole sweeps: re-centring, range and height crops, the sensor's height
//! and whether a cloud holds ground, ground removal, the sweep-to-segments
//! pipeline, settling (the lowest layer of background segments back to the
//! ground) and the geometry (boxes, footprints) of its segments.

pub(crate) mod boxes;
pub(crate) mod ground;
pub(crate) mod prepare;
pub(crate) mod reattach;
pub(crate) mod sensor_height;
pub(crate) mod settle;
