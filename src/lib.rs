//! `basepose`: the root package of the workspace. It re-exports [`basepose_core`] so that
//! the top-level `tests/` and `benches/` build against one crate name.
#![deny(missing_docs)]
pub use basepose_core::*;
