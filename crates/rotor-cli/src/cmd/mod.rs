//! One module per subcommand; each has its options (`Args`) and `run`.

pub mod campbell;
pub mod check;
pub mod cmrr;
pub mod instability;
pub mod matrices;
pub mod models;
pub mod modes;
pub mod noise;
pub mod response;
pub mod scan;
pub mod selfcenter;
pub mod sensitivity;
pub mod simulate;
pub mod statespace;
pub mod symbolic;
