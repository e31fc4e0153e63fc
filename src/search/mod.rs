//! Tree searches: min (worst case), avg (greedy), avg-exact and sum.
