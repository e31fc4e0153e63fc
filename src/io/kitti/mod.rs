//! KITTI file formats: velodyne `.bin`, `label_2`, `calib`, and folder readers.

mod bin;
mod calib;
mod dataset;
mod label;
mod numfmt;

pub use bin::{bin_bytes, read_bin, read_bin_bytes, write_bin, POINT_BYTES};
pub use calib::{apply as apply_transform, format_calib, parse_calib, read_calib, write_calib, Calib, CalibLayout};
pub use dataset::{Frame, KittiDataset, KittiTrackingDataset};
pub use label::{
    format_label, format_labels, format_tracking_label, format_tracking_labels, parse_labels, parse_tracking_labels,
    read_labels, read_tracking_labels, write_labels, write_tracking_labels, Label, DONTCARE,
};
