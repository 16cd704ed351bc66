//! Robot description files: schema pre-check, raw serde structs, validation.

pub mod raw;
pub(crate) mod schema;
mod validate;

pub use raw::{RawBox, RawCable, RawPlatform, RawRobot, RawSafePoint};
