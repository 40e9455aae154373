//! Studies of a flowsheet: the inputs they vary, the distributions they sample, statistics
//! over the samples, named cases, and the method that explores them.

use super::{Expr, Flowsheet, Id, Quantity};
use crate::base::{Sense, Span};
use serde::Serialize;

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Distribution {
    /// `sd` is absolute (SI); a relative `rsd` is converted to `sd = rsd * mean`. Truncated
    /// to `[min, max]` (by default `[0, inf)` when the mean is positive, else unbounded).
    Normal {
        mean: f64,
        sd: f64,
        min: f64,
        max: f64,
    },
    /// A lognormal with this mean and standard deviation (of the quantity, not of its
    /// logarithm), truncated to `[min, max]`.
    Lognormal {
        mean: f64,
        sd: f64,
        min: f64,
        max: f64,
    },
    Uniform {
        lo: f64,
        hi: f64,
    },
    Triangular {
        lo: f64,
        mode: f64,
        hi: f64,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum VaryKind {
    Within { lo: f64, hi: f64 },
    Steps { from: f64, to: f64, steps: usize },
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StudyVar {
    pub target: Quantity,
    pub range: VaryKind,
    /// The unit its range was written in, for reports.
    pub unit: Option<DisplayUnit>,
}

/// A unit to show a quantity in: `shown = (si - offset) / scale`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DisplayUnit {
    pub unit: String,
    pub scale: f64,
    pub offset: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Study {
    pub name: String,
    pub flowsheet: Id<Flowsheet>,
    /// The quantities that `Expr::Var { var }` in this study's expressions refer to.
    pub quantities: Vec<Quantity>,
    pub vary: Vec<StudyVar>,
    pub samples: Vec<(Quantity, Distribution)>,
    /// The unit each sampled quantity's distribution was written in, for reports.
    pub sample_units: Vec<Option<DisplayUnit>>,
    /// What the study optimises; serialised as `[maximize, expr]`.
    #[serde(serialize_with = "study_objective")]
    pub objective: Option<(Sense, Expr)>,
    /// Constraints `lhs <= rhs`.
    pub constraints: Vec<(Expr, Expr)>,
    pub report: Vec<Expr>,
    /// The dimensions of the objective and of each report expression, so that reports show
    /// one in an output's unit only when it is a quantity of that unit.
    #[serde(skip)]
    pub objective_dim: Option<crate::units::Dim>,
    #[serde(skip)]
    pub report_dims: Vec<crate::units::Dim>,
    pub runs: Option<usize>,
    pub seed: Option<u64>,
    pub method: Option<StudyMethod>,
    /// The search's final mesh (pattern search) or step (COBYLA), relative to each input's
    /// range (`tolerance = 1e-3`); default 1e-4, or 1e-3 with samples.
    pub tolerance: Option<f64>,
    /// Statistics over the samples (`mean(profit)`, `prob(vent.x_SO2 > 100 ppm)`), each read
    /// by the objective and constraints through its own slot of `quantities`.
    pub statistics: Vec<Statistic>,
    /// Samples by Latin hypercube rather than independent draws (`sampling = latin_hypercube`).
    pub latin_hypercube: bool,
    /// Named operating points (`case OP1 { air.mass_flow = 23730 kg/h }`).
    pub cases: Vec<Case>,
    /// The case the sweep or the search starts from (`start = OP1`); default the flowsheet's
    /// own values.
    pub start: Option<usize>,
    #[serde(skip)]
    pub span: Span,
}

/// A named operating point of a study: values for some of its inputs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Case {
    pub name: String,
    pub values: Vec<(Quantity, f64)>,
    #[serde(skip)]
    pub span: Span,
}

/// A statistic of an expression over a study's samples.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Statistic {
    /// The slot of `Study::quantities` that stands for it.
    pub slot: usize,
    pub kind: StatKind,
    /// Per sample; for `prob`, the margin `a - b` of `a > b`.
    pub expr: Expr,
    /// The probability of `quantile` and `cvar`; for `prob`, 1 when the limit counts
    /// (`prob(a >= b)`), else 0.
    pub p: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StatKind {
    Mean,
    Std,
    Quantile,
    /// The mean beyond the `p`-quantile, on the side of the nearer tail: below it for
    /// `p < 0.5` (the worst outcomes of a profit), above it otherwise (of a cost).
    Cvar,
    /// The fraction of samples in which the margin is positive.
    Prob,
}

impl StatKind {
    pub fn name(self) -> &'static str {
        match self {
            StatKind::Mean => "mean",
            StatKind::Std => "std",
            StatKind::Quantile => "quantile",
            StatKind::Cvar => "cvar",
            StatKind::Prob => "prob",
        }
    }
    pub fn from_name(n: &str) -> Option<StatKind> {
        [
            StatKind::Mean,
            StatKind::Std,
            StatKind::Quantile,
            StatKind::Cvar,
            StatKind::Prob,
        ]
        .into_iter()
        .find(|k| k.name() == n)
    }
}

fn study_objective<S: serde::Serializer>(
    o: &Option<(Sense, Expr)>,
    s: S,
) -> Result<S::Ok, S::Error> {
    o.as_ref()
        .map(|(sense, e)| (*sense == Sense::Maximize, e))
        .serialize(s)
}

/// How a study explores its inputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StudyMethod {
    /// Each input over its levels with the others at the base point (the default sweep).
    OneAtATime,
    /// Every combination of the inputs' levels.
    Grid,
    /// Generalized pattern search (the default optimiser).
    PatternSearch,
    /// COBYLA, for smooth problems.
    Cobyla,
    /// The samples at the base point and at each case (the default with samples and no
    /// objective).
    MonteCarlo,
}

impl StudyMethod {
    pub const ALL: [StudyMethod; 5] = [
        StudyMethod::OneAtATime,
        StudyMethod::Grid,
        StudyMethod::PatternSearch,
        StudyMethod::Cobyla,
        StudyMethod::MonteCarlo,
    ];
    pub fn name(self) -> &'static str {
        match self {
            StudyMethod::OneAtATime => "one_at_a_time",
            StudyMethod::Grid => "grid",
            StudyMethod::PatternSearch => "pattern_search",
            StudyMethod::Cobyla => "cobyla",
            StudyMethod::MonteCarlo => "monte_carlo",
        }
    }
    /// Whether the method optimises an objective.
    pub fn optimises(self) -> bool {
        matches!(self, StudyMethod::PatternSearch | StudyMethod::Cobyla)
    }
    pub fn from_name(name: &str) -> Option<StudyMethod> {
        StudyMethod::ALL.into_iter().find(|m| m.name() == name)
    }
}
