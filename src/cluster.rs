//! Euclidean clustering: connected components of the graph "distance <= eps".
