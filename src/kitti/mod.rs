//! KITTI file formats: velodyne `.bin`, `label_2`, `calib`, and folder readers.
