//! The one integration-test binary: a module per library part.

mod common;
mod hierarchy;
