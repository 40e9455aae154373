//! aro: a declarative modelling language for robust explicit MPC and process flowsheets.
//!
//! The pipeline is `syntax` (parse) -> `check` (resolve names, shapes, units; lower to SI) ->
//! [`ir::Model`] -> backends (`robust` -> `conic`, `control`), assembled by [`driver`]. Shared
//! types live in [`base`]; the layers and what each may import are in ARCHITECTURE.md and
//! enforced by `tests/layers.rs`. The library reads files only through the
//! [`driver::FileSystem`] it is given; the one file it writes as it runs is a study's records
//! file (ARCHITECTURE.md says why).

// Numerical loops over matrix indices read better with explicit indices.
#![allow(clippy::needless_range_loop)]

pub mod base;
pub mod check;
pub mod conic;
pub mod control;
pub mod diagnostics;
pub mod driver;
pub mod error;
pub mod flowsheet;
pub mod ir;
pub mod numerics;
pub mod robust;
pub mod study;
pub mod syntax;
pub mod units;
