//! Segment preprocessing for objectness models: centre, rotate, resample.
