//! Errors as data: a code, a message, the primary span and its label, secondary labels, notes
//! and a hint. Only [`crate::diagnostics`] renders them.

pub mod explain;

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
    /// The text is not valid aro: a token or construct the grammar does not accept.
    pub const SYNTAX: &str = "E0001";
    /// An imported module cannot be found.
    pub const IMPORT_NOT_FOUND: &str = "E0101";
    /// Modules import each other in a cycle.
    pub const IMPORT_CYCLE: &str = "E0102";
    /// A name that is not declared where it is used.
    pub const UNDEFINED: &str = "E0201";
    /// A name declared more than once in one scope.
    pub const DUPLICATE: &str = "E0202";
    /// A name that refers to an item of another kind than the place needs.
    pub const WRONG_KIND: &str = "E0203";
    /// A call names an argument the callee does not have.
    pub const UNKNOWN_ARG: &str = "E0204";
    /// A call lacks an argument the callee needs.
    pub const MISSING_ARG: &str = "E0205";
    /// A call gives one argument twice.
    pub const DUPLICATE_ARG: &str = "E0206";
    /// A call gives more positional arguments than the callee takes.
    pub const TOO_MANY_ARGS: &str = "E0207";
    /// A definition that depends on itself.
    pub const RECURSIVE: &str = "E0208";
    /// A record, block, component or system has no field of this name.
    pub const UNKNOWN_FIELD: &str = "E0209";
    /// A system lacks a matrix it needs (`A`; `B` with inputs; `D` with disturbances).
    pub const MISSING_MATRIX: &str = "E0210";
    /// A parameter, plant signal or state derivative that needs a value and is never given one.
    pub const NO_VALUE: &str = "E0211";
    /// A component lacks data that its other data need (molar mass, formation enthalpy).
    pub const COMPONENT_DATA: &str = "E0212";
    /// An adjustable variable without `depends on`, or an uncertain parameter without a set.
    pub const MISSING_QUALIFIER: &str = "E0213";
    /// A unit with neither an implementation nor equations.
    pub const UNIT_BODY: &str = "E0214";
    /// An unknown of a unit written in equations without an initial guess.
    pub const NO_GUESS: &str = "E0215";
    /// A result of a unit written in equations that no equation sets.
    pub const RESULT_UNSET: &str = "E0216";
    /// A study that does not say which flowsheet it studies.
    pub const STUDY_TARGET: &str = "E0217";
    /// A group of arguments of which exactly one (or one complete set) must be given.
    pub const ONE_OF: &str = "E0218";
    /// A flowsheet block that is not declared as a call of a unit.
    pub const BLOCK_UNIT: &str = "E0219";
    /// A call of a function, constructor, distribution or unit implementation that does not exist.
    pub const UNKNOWN_CONSTRUCTOR: &str = "E0220";
    /// A stream name the flowsheet does not declare.
    pub const UNKNOWN_STREAM: &str = "E0221";
    /// A composition that names a component the model does not declare.
    pub const UNKNOWN_COMPONENT: &str = "E0222";
    /// A path into a nested flowsheet that names no stream, block or output of it.
    pub const NESTED_PATH: &str = "E0223";
    /// A name that is not a state of this plant or a result of this unit.
    pub const NOT_MEMBER: &str = "E0224";
    /// One index bound twice by the binders around an expression.
    pub const BOUND_TWICE: &str = "E0225";
    /// A field, derivative, result, vector or case value given twice.
    pub const SET_TWICE: &str = "E0226";
    /// A problem or study with more than one objective.
    pub const TWO_OBJECTIVES: &str = "E0227";
    /// A stream attribute that does not exist, or does not exist for this kind of stream.
    pub const STREAM_ATTRIBUTE: &str = "E0228";
    /// A stream or block of a nested flowsheet named without one of its attributes.
    pub const BARE_PATH: &str = "E0229";
    /// A setting or column name that a settings block does not have.
    pub const UNKNOWN_SETTING: &str = "E0230";
    /// Operands of an operator whose shapes do not fit together.
    pub const SHAPE: &str = "E0301";
    /// An index that takes values outside the range of what it indexes.
    pub const INDEX_RANGE: &str = "E0302";
    /// A matrix or vector whose size does not fit the system, set or signal it belongs to.
    pub const WRONG_SIZE: &str = "E0304";
    /// A vector or matrix where a single number is needed, or a matrix where a vector is.
    pub const WRONG_RANK: &str = "E0305";
    /// A name used or declared with the wrong number of indices.
    pub const INDEX_COUNT: &str = "E0306";
    /// A matrix literal whose rows have different lengths.
    pub const RAGGED_MATRIX: &str = "E0307";
    /// Uncertainty sets or parameters over different numbers of parameters.
    pub const SET_DIMENSION: &str = "E0308";
    /// A controller or scenario whose sizes do not fit the plant it runs with.
    pub const PLANT_MISMATCH: &str = "E0309";
    /// A splitter with a different number of fractions and products.
    pub const FRACTION_COUNT: &str = "E0310";
    /// A system signal declared with something other than one size.
    pub const SIGNAL_SIZE: &str = "E0311";
    /// A unit name that aro does not know.
    pub const UNKNOWN_UNIT: &str = "E0401";
    /// Quantities of different dimensions added, compared or combined.
    pub const DIMENSION: &str = "E0402";
    /// An absolute temperature used where only a temperature difference makes sense.
    pub const TEMPERATURE: &str = "E0403";
    /// An exponent that a dimensioned quantity cannot be raised to.
    pub const EXPONENT: &str = "E0404";
    /// A function that needs a dimensionless argument given a quantity with a unit.
    pub const NOT_DIMENSIONLESS: &str = "E0405";
    /// A value in another dimension than the one declared for, or required of, it.
    pub const DECLARED_UNIT: &str = "E0406";
    /// The two sides of an equation, design spec or calculator in different dimensions.
    pub const EQUATION_UNITS: &str = "E0407";
    /// An energy stream or port whose unit is not a power.
    pub const ENERGY_UNIT: &str = "E0408";
    /// A stream-table column or flowsheet output shown in a unit of another dimension.
    pub const DISPLAY_UNIT: &str = "E0409";
    /// A value of the wrong type for the place it is used in.
    pub const TYPE: &str = "E0501";
    /// A number outside the range its place allows.
    pub const VALUE: &str = "E0502";
    /// A value that must be known when the model is checked depends on a decision.
    pub const NOT_CONSTANT: &str = "E0503";
    /// An uncertainty set without a point.
    pub const EMPTY_SET: &str = "E0504";
    /// A weight, half-width, radius or standard deviation that is negative.
    pub const NEGATIVE: &str = "E0505";
    /// Arithmetic on constants whose result is not a finite number.
    pub const NOT_FINITE: &str = "E0506";
    /// A size, sum or set of loops beyond the limit aro handles.
    pub const SIZE_LIMIT: &str = "E0507";
    /// Limits or times that are not increasing (a lower end at or above the upper end).
    pub const NOT_INCREASING: &str = "E0508";
    /// Bounds, or a box, with lower above upper: no value is feasible.
    pub const EMPTY_BOUNDS: &str = "E0509";
    /// A declared index range that is empty or does not start at 1.
    pub const INDEX_DECLARATION: &str = "E0510";
    /// Horizons that are not whole positive numbers of intervals, or are out of order.
    pub const HORIZON: &str = "E0511";
    /// A setting whose value is not one of the options it takes.
    pub const UNKNOWN_OPTION: &str = "E0512";
    /// Fractions of a composition that do not sum to 1.
    pub const FRACTION_SUM: &str = "E0513";
    /// Ideal-gas data ranges with a gap or an overlap.
    pub const THERMO_COVERAGE: &str = "E0514";
    /// Distribution parameters that define no distribution.
    pub const DISTRIBUTION_VALUE: &str = "E0515";
    /// A bound that a bounded-factor set would cut without a word.
    pub const SET_CUT: &str = "E0516";
    /// A sample time that is missing where it is needed, or not positive.
    pub const SAMPLE_TIME: &str = "E0517";
    /// A plant that cannot be linearised (already linear, or failing at the operating point).
    pub const LINEARISATION: &str = "E0518";
    /// A call of something that is not a function, or a constructor used inside an expression.
    pub const NOT_CALLABLE: &str = "E0519";
    /// A binder where none is taken, or a missing binder or summand.
    pub const BINDER: &str = "E0520";
    /// An index that is not a whole number, a loop index or a range.
    pub const INDEX_TYPE: &str = "E0521";
    /// A comparison used as a value, or `prob` of something that is not one inequality.
    pub const COMPARISON: &str = "E0522";
    /// An uncertainty set or an interval expected, something else found.
    pub const NOT_A_SET: &str = "E0523";
    /// An energy stream on a material port, or a material stream on an energy port.
    pub const STREAM_KIND: &str = "E0524";
    /// A port or setting given something other than a non-empty list of stream names.
    pub const STREAM_LIST: &str = "E0525";
    /// A feed or a composition not written in its form.
    pub const FEED_FORM: &str = "E0526";
    /// A value that is not the constructor call its place needs (a set, distribution, range).
    pub const CONSTRUCTOR_EXPECTED: &str = "E0527";
    /// The name of a parameter, attribute, item or unit expected, something else found.
    pub const NAME_EXPECTED: &str = "E0528";
    /// A statement that cannot appear in this kind of block.
    pub const STRUCTURE: &str = "E0601";
    /// A construct aro cannot compile in this place.
    pub const UNSUPPORTED: &str = "E0602";
    /// An item declared with the wrong form (a block instead of a call, or the reverse).
    pub const DECLARATION_FORM: &str = "E0603";
    /// A system or plant that declares no states.
    pub const NO_STATES: &str = "E0604";
    /// A value given to a signal, variable or result that takes none.
    pub const HAS_NO_VALUE: &str = "E0605";
    /// A stream produced, or consumed, twice (by two ports, or by a block and as a feed).
    pub const STREAM_TWICE: &str = "E0606";
    /// A stream connected to no block.
    pub const STREAM_UNCONNECTED: &str = "E0607";
    /// A stream or outlet that is neither a feed nor produced by a block.
    pub const STREAM_NO_SOURCE: &str = "E0608";
    /// A nested flowsheet's spec or calculator that sets an inlet supplied from outside.
    pub const INLET_FROM_OUTSIDE: &str = "E0609";
    /// An energy stream as an inlet or outlet of a flowsheet.
    pub const ENERGY_INTERFACE: &str = "E0610";
    /// Feed conditions on a stream that a block makes.
    pub const FEED_CONDITIONS: &str = "E0611";
    /// An equation or design spec that is not one equality `a == b`.
    pub const NOT_EQUALITY: &str = "E0612";
    /// A study or calculator that varies or sets a computed quantity or a constant.
    pub const SET_COMPUTED: &str = "E0613";
    /// A flowsheet study objective with a robust kind.
    pub const STUDY_OBJECTIVE_KIND: &str = "E0614";
    /// A constraint expected, another statement found.
    pub const NOT_CONSTRAINT: &str = "E0615";
    /// A statistic taken of a statistic, or outside a study's samples.
    pub const STATISTIC: &str = "E0616";
    /// A study whose method, objective, variations and samples do not fit together.
    pub const STUDY_PLAN: &str = "E0617";
    /// A unit written in equations with energy ports, or without an inlet.
    pub const UNIT_PORTS: &str = "E0618";
    /// A unit with a Rust implementation that declares unknowns or equations.
    pub const IMPLEMENTED_UNIT: &str = "E0619";
    /// A unit with a different number of residual equations and unknowns.
    pub const RESIDUAL_COUNT: &str = "E0620";
    /// A unit equation that sets something other than an outlet attribute or a result.
    pub const EQUATION_TARGET: &str = "E0621";
    /// A unit whose ports, parameters or results differ from its implementation's.
    pub const SIGNATURE_MISMATCH: &str = "E0622";
    /// A bound that is not a comparison of one signal with constants.
    pub const BOUND_FORM: &str = "E0623";
    /// `depends on` or an `in` set on a declaration that cannot take it.
    pub const QUALIFIER: &str = "E0624";
    /// A constraint label followed by something other than binders.
    pub const LABEL_BINDERS: &str = "E0625";
    /// A command that needs an item the model does not declare.
    pub const NOTHING_TO_RUN: &str = "E0626";
    /// An aro-MPC controller that cannot be formulated from its system and set.
    pub const CONTROLLER_FORM: &str = "E0627";
    /// An expression that is not affine in the decisions or in the uncertain parameters.
    pub const NOT_AFFINE: &str = "E0628";
    /// A constraint of a form that is not convex or not allowed here (`!=`, a study equality).
    pub const CONSTRAINT_FORM: &str = "E0629";
    /// An uncertainty set of a kind this place does not take.
    pub const SET_KIND: &str = "E0630";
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
    /// A study stopped by SIGINT or SIGTERM before its end.
    pub const INTERRUPTED: &str = "E0802";
    /// Warning: an absolute temperature in kelvin is a factor of a product or a quotient.
    pub const TEMPERATURE_PRODUCT: &str = "W0403";
    /// Warning: a scenario's disturbance outside the bounds of the plant's set.
    pub const OUTSIDE_BOUNDS: &str = "W0502";
    /// Warning: bounds that leave a decision no freedom (an input with equal bounds).
    pub const NO_AUTHORITY: &str = "W0601";
    /// Warning: a finished search rejected candidates whose flowsheet solves failed.
    pub const REJECTED_CANDIDATES: &str = "W0708";
}
