//! Errors as data: a code, a message, the primary span and its label, secondary labels, notes
//! and a hint. Only [`crate::diagnostics`] renders them.

use crate::base::Span;

/// How serious a diagnostic is. A warning does not stop a model from checking; `--deny-warnings`
/// makes it an error.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Severity {
    #[default]
    Error,
    Warning,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Error {
    pub severity: Severity,
    pub code: &'static str,
    pub message: String,
    pub span: Span,
    pub label: String,
    pub secondary: Vec<(Span, String)>,
    pub notes: Vec<String>,
    pub help: Option<String>,
}

impl Error {
    pub fn new(code: &'static str, message: impl Into<String>, span: Span) -> Error {
        Error {
            severity: Severity::Error,
            code,
            message: message.into(),
            span,
            label: String::new(),
            secondary: vec![],
            notes: vec![],
            help: None,
        }
    }
    /// A warning: reported, but the model still checks.
    pub fn warning(code: &'static str, message: impl Into<String>, span: Span) -> Error {
        Error {
            severity: Severity::Warning,
            ..Error::new(code, message, span)
        }
    }
    pub fn is_warning(&self) -> bool {
        self.severity == Severity::Warning
    }
    pub fn label(mut self, l: impl Into<String>) -> Error {
        self.label = l.into();
        self
    }
    pub fn secondary(mut self, span: Span, l: impl Into<String>) -> Error {
        self.secondary.push((span, l.into()));
        self
    }
    pub fn note(mut self, n: impl Into<String>) -> Error {
        self.notes.push(n.into());
        self
    }
    pub fn help(mut self, h: impl Into<String>) -> Error {
        self.help = Some(h.into());
        self
    }
    pub fn help_opt(mut self, h: Option<String>) -> Error {
        if h.is_some() {
            self.help = h;
        }
        self
    }
}

/// A span-free error from arithmetic on values; the caller attaches the span.
#[derive(Clone, Debug, PartialEq)]
pub struct OpError {
    pub code: &'static str,
    pub message: String,
    pub label: String,
    pub help: Option<String>,
}

impl OpError {
    pub fn new(
        code: &'static str,
        message: impl Into<String>,
        label: impl Into<String>,
    ) -> OpError {
        OpError {
            code,
            message: message.into(),
            label: label.into(),
            help: None,
        }
    }
    pub fn help(mut self, h: impl Into<String>) -> OpError {
        self.help = Some(h.into());
        self
    }
    pub fn at(self, span: Span) -> Error {
        Error {
            severity: Severity::Error,
            code: self.code,
            message: self.message,
            span,
            label: self.label,
            secondary: vec![],
            notes: vec![],
            help: self.help,
        }
    }
}

/// Error codes, grouped by stage. Each is documented in README.md.
pub mod codes {
    pub const SYNTAX: &str = "E0001";
    pub const IMPORT_NOT_FOUND: &str = "E0101";
    pub const IMPORT_CYCLE: &str = "E0102";
    pub const UNDEFINED: &str = "E0201";
    pub const DUPLICATE: &str = "E0202";
    pub const WRONG_KIND: &str = "E0203";
    pub const UNKNOWN_ARG: &str = "E0204";
    pub const MISSING_ARG: &str = "E0205";
    pub const DUPLICATE_ARG: &str = "E0206";
    pub const TOO_MANY_ARGS: &str = "E0207";
    pub const RECURSIVE: &str = "E0208";
    pub const UNKNOWN_FIELD: &str = "E0209";
    pub const SHAPE: &str = "E0301";
    pub const INDEX_RANGE: &str = "E0302";
    pub const SIZE: &str = "E0303";
    pub const UNKNOWN_UNIT: &str = "E0401";
    pub const DIMENSION: &str = "E0402";
    pub const TEMPERATURE: &str = "E0403";
    pub const EXPONENT: &str = "E0404";
    pub const TYPE: &str = "E0501";
    pub const VALUE: &str = "E0502";
    pub const NOT_CONSTANT: &str = "E0503";
    /// An uncertainty set without a point.
    pub const EMPTY_SET: &str = "E0504";
    pub const STRUCTURE: &str = "E0601";
    pub const UNSUPPORTED: &str = "E0602";
    /// A robust program (controller or problem) has no solution.
    pub const INFEASIBLE: &str = "E0701";
    /// The conic solver stopped without an answer.
    pub const SOLVER: &str = "E0702";
    /// A solution violates a robust constraint when checked over the sets directly.
    pub const CERTIFICATE: &str = "E0703";
    /// A simulation could not be run.
    pub const SIMULATION: &str = "E0704";
    /// A benchmark point could not be timed.
    pub const BENCH: &str = "E0705";
    /// A flowsheet did not converge, or a unit of it could not be computed.
    pub const FLOWSHEET: &str = "E0706";
    /// A robust counterpart is estimated to need more memory than the limit allows.
    pub const TOO_LARGE: &str = "E0707";
    /// A result could not be serialised.
    pub const OUTPUT: &str = "E0801";
    /// Warning: an absolute temperature in kelvin is a factor of a product or a quotient.
    pub const TEMPERATURE_PRODUCT: &str = "W0403";
    /// Warning: a value lies outside the bounds the model gives it elsewhere (a scenario's
    /// disturbance outside the plant's set).
    pub const OUTSIDE_BOUNDS: &str = "W0502";
    /// Warning: bounds that leave a decision no freedom (an input with equal bounds).
    pub const NO_AUTHORITY: &str = "W0601";
}
