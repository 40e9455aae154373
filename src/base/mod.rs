//! Types and helpers shared by every layer: source positions and the loaded sources, the kinds
//! of robust objective, number formatting for messages, and "did you mean" suggestions. This
//! layer imports nothing else of the crate.

pub mod fmt;
pub mod source;
pub mod suggest;
pub mod unit_expr;

pub use source::{FileId, SourceFile, SourceMap, Span};

/// How a robust objective treats the uncertain parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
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

/// Messages the checker and a backend both give, so that they say the same thing.
pub mod messages {
    /// A product that is not affine in the uncertain parameters.
    pub const QUADRATIC_IN_UNCERTAIN: &str = "a product of two expressions that both depend on uncertain parameters (an uncertain parameter or a decision rule) is quadratic in them";
    /// A product that is not linear in the decisions.
    pub const BILINEAR_IN_DECISIONS: &str =
        "a product of two expressions that both depend on decisions is not linear";
}
