//! Helpers shared by the integration tests (and, through `#[path]`, the bench).
#![allow(dead_code)]

pub mod ggg;
pub mod tree;
