//! Types and helpers shared by every layer: source positions and the loaded sources, the kinds
//! of robust objective, number formatting for messages, and "did you mean" suggestions. This
//! layer imports nothing else of the crate.

pub mod fmt;
pub mod source;
pub mod suggest;

pub use source::{FileId, SourceFile, SourceMap, Span};

/// How a robust objective treats the uncertain parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectiveKind {
    /// At the nominal parameters.
    Nominal,
    /// The expectation over the set (the parameters' mean).
    Expected,
    /// The worst case over the set.
    WorstCase,
}

/// Whether an objective is minimised or maximised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Sense {
    Minimize,
    Maximize,
}
