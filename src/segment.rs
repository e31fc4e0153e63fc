//! The whole pipeline: hierarchy, scoring and search in one call.
