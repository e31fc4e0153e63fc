//! The top-down Euclidean-clustering hierarchy over a descending eps list.
