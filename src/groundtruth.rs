//! Ground truth as the paper evaluates it: points inside each 3D box.
