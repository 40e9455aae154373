//! Flowsheets: components and their thermodynamic data, unit operations (in Rust or in aro),
//! feeds, streams, blocks, the quantities they hold, design specs, calculators and solver
//! settings.

use super::{Constant, Expr, Id, Matrix};
use crate::base::Span;
use crate::units::Dim;
use serde::Serialize;
use std::collections::BTreeMap;

// ------------------------------------------------------------------------------------------
// Flowsheets

/// The form of an ideal-gas heat-capacity polynomial.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ThermoForm {
    /// NIST Shomate, A..H: `Cp = A + B t + C t^2 + D t^3 + E / t^2` J/(mol K), `t = T / 1000 K`;
    /// `H - H(298.15 K) = A t + B t^2/2 + C t^3/3 + D t^4/4 - E/t + F - H` kJ/mol;
    /// `S = A ln t + B t + C t^2/2 + D t^3/3 - E/(2 t^2) + G` J/(mol K).
    Shomate,
    /// NASA 7-coefficient, a1..a7: `Cp/R = a1 + a2 T + a3 T^2 + a4 T^3 + a5 T^4`;
    /// `H/(R T) = a1 + a2 T/2 + a3 T^2/3 + a4 T^3/4 + a5 T^4/5 + a6/T`;
    /// `S/R = a1 ln T + a2 T + a3 T^2/2 + a4 T^3/3 + a5 T^4/4 + a7`.
    Nasa7,
}

/// One temperature range of a species' heat-capacity data (ideal gas or liquid).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ThermoRange {
    pub form: ThermoForm,
    pub t_min: f64,
    pub t_max: f64,
    pub coeffs: Vec<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Component {
    pub name: String,
    pub formula: String,
    /// kg/mol
    pub molar_mass: f64,
    /// Standard enthalpy of formation at 298.15 K, J/mol.
    pub formation_enthalpy: Option<f64>,
    /// Ideal-gas data, sorted and contiguous in temperature.
    pub ideal_gas: Vec<ThermoRange>,
    /// Liquid data (for a solute, its aqueous state), sorted and contiguous. For a species
    /// with liquid data only (molten sulfur) `formation_enthalpy` is the liquid's.
    pub liquid: Vec<ThermoRange>,
    /// The liquid's enthalpy of formation at 298.15 K, J/mol, for a species with both.
    pub liquid_formation_enthalpy: Option<f64>,
    #[serde(skip)]
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UnitParam {
    pub name: String,
    pub unit: String,
    #[serde(skip)]
    pub dim: Dim,
    pub absolute: bool,
    pub default: Option<Matrix>,
}

/// A unit operation: ports, typed parameters, and the Rust implementation behind it or its
/// equations.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UnitOp {
    pub name: String,
    pub implementation: Implementation,
    pub inlets: Vec<String>,
    pub outlets: Vec<String>,
    /// Energy ports (`inlet heat_in: W`), which carry a power; a block may leave them
    /// unconnected.
    pub energy_inlets: Vec<String>,
    pub energy_outlets: Vec<String>,
    pub params: Vec<UnitParam>,
    pub results: Vec<UnitParam>,
    /// For a unit written in aro (`Implementation::Equations`).
    pub equations: Option<UnitEquations>,
    #[serde(skip)]
    pub span: Span,
}

/// What one equation of a unit written in aro sets.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "sets", rename_all = "snake_case")]
pub enum UnitTarget {
    /// An outlet's attribute (`T`, `P`, a component's molar flow, or `molar_flow` /
    /// `mass_flow`, which scale every component flow); `port` indexes `outlets`.
    Outlet { port: usize, attribute: StreamAttr },
    /// A declared result.
    Output { name: String },
}

/// The equations of a unit written in aro, in the order they are evaluated. Each outlet starts
/// as a copy of the first inlet. `Expr::Var` indexes `quantities`, where
/// `Quantity::Stream { stream }` is a port (inlets first, then outlets) and `Quantity::Param`
/// a parameter or an earlier result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UnitEquations {
    pub quantities: Vec<Quantity>,
    pub steps: Vec<(UnitTarget, Expr)>,
    /// Unknowns (`var T_ad: K = 900 K`: name and initial guess, SI), read as
    /// `Quantity::Param`, found by Newton's method so that every residual is zero.
    pub unknowns: Vec<(String, f64)>,
    /// Residual equations `lhs == rhs`, as `lhs - rhs`, with the scale of their terms.
    pub residuals: Vec<Expr>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FeedSpec {
    pub temperature: f64,
    pub pressure: f64,
    /// kg/s or mol/s, per `basis`.
    pub flow: f64,
    pub basis: Basis,
    /// Component fractions on `fraction_basis`, sorted by component name.
    #[serde(serialize_with = "fractions_by_name")]
    pub fractions: Vec<(Id<Component>, f64)>,
    pub fraction_basis: Basis,
    /// The phase the feed declares (`phase: liquid`), `Computed` when it declares none.
    pub phase: FeedPhase,
    /// The conditions written over `param`s (`molar_flow: F`, `mole_frac: {SO2: y, N2: 1 - y}`),
    /// as expressions over the flowsheet's quantities: evaluated when the flowsheet starts
    /// and again whenever a parameter is set (a study's point, a spec, a calculator). A
    /// composition is listed whole (every fraction, as `x_C` or `w_C`) when any part of it is
    /// written over a parameter; the values above are then placeholders.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub live: Vec<(StreamAttr, Expr)>,
}

/// A feed's declared phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FeedPhase {
    Vapour,
    Liquid,
    /// From the composition: water or steam by IAPWS-IF97 for pure water, a gas when every
    /// species present is one, else a liquid.
    Computed,
}

/// Mass or mole: the basis of a flow or of fractions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Basis {
    Mass,
    Mole,
}

fn fractions_by_name<S: serde::Serializer>(
    v: &[(Id<Component>, f64)],
    s: S,
) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    let sorted: BTreeMap<&str, f64> = v.iter().map(|(c, x)| (c.name.as_str(), *x)).collect();
    let mut map = s.serialize_map(Some(sorted.len()))?;
    for (k, x) in sorted {
        map.serialize_entry(k, &x)?;
    }
    map.end()
}

/// The Rust implementations a `unit` declaration can name; the checker resolves a unit's
/// `implementation = "..."` against this list.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Implementation {
    Heater,
    Compressor,
    HeatExchanger,
    Mixer,
    Splitter,
    SulfurBurner,
    ConverterBed,
    EquilibriumBed,
    Absorber,
    NaohScrubber,
    Pump,
    SteamDrum,
    Deaerator,
    CoolingTower,
    MultiSplitter,
    ConversionReactor,
    /// A unit written in aro: its outlets and results are its equations
    /// ([`UnitOp::equations`]). Not a name a model can write.
    Equations,
}

impl Implementation {
    pub const ALL: [Implementation; 16] = [
        Implementation::Heater,
        Implementation::Compressor,
        Implementation::HeatExchanger,
        Implementation::Mixer,
        Implementation::Splitter,
        Implementation::SulfurBurner,
        Implementation::ConverterBed,
        Implementation::EquilibriumBed,
        Implementation::Absorber,
        Implementation::NaohScrubber,
        Implementation::Pump,
        Implementation::SteamDrum,
        Implementation::Deaerator,
        Implementation::CoolingTower,
        Implementation::MultiSplitter,
        Implementation::ConversionReactor,
    ];

    /// The name a model writes.
    pub fn name(self) -> &'static str {
        match self {
            Implementation::Heater => "heater",
            Implementation::Compressor => "compressor",
            Implementation::HeatExchanger => "heat_exchanger",
            Implementation::Mixer => "mixer",
            Implementation::Splitter => "splitter",
            Implementation::SulfurBurner => "sulfur_burner",
            Implementation::ConverterBed => "converter_bed",
            Implementation::EquilibriumBed => "equilibrium_bed",
            Implementation::Absorber => "absorber",
            Implementation::NaohScrubber => "naoh_scrubber",
            Implementation::Pump => "pump",
            Implementation::SteamDrum => "steam_drum",
            Implementation::Deaerator => "deaerator",
            Implementation::CoolingTower => "cooling_tower",
            Implementation::MultiSplitter => "multi_splitter",
            Implementation::ConversionReactor => "conversion_reactor",
            Implementation::Equations => "equations",
        }
    }

    pub fn from_name(name: &str) -> Option<Implementation> {
        Implementation::ALL.into_iter().find(|i| i.name() == name)
    }
}

/// A computed or specified attribute of a stream.
#[derive(Clone, Debug, PartialEq)]
pub enum StreamAttr {
    /// Temperature (absolute, K).
    T,
    /// Pressure (Pa).
    P,
    MassFlow,
    MolarFlow,
    VaporFraction,
    EnthalpyFlow,
    /// The power an energy stream carries (W).
    Power,
    /// A component's molar flow (mol/s), written as the component's name.
    ComponentFlow(Id<Component>),
    /// A component's mole fraction, `x_C`.
    MoleFraction(Id<Component>),
    /// A component's mass fraction, `w_C`.
    MassFraction(Id<Component>),
}

impl std::fmt::Display for StreamAttr {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StreamAttr::T => f.write_str("T"),
            StreamAttr::P => f.write_str("P"),
            StreamAttr::MassFlow => f.write_str("mass_flow"),
            StreamAttr::MolarFlow => f.write_str("molar_flow"),
            StreamAttr::VaporFraction => f.write_str("vapor_fraction"),
            StreamAttr::EnthalpyFlow => f.write_str("enthalpy_flow"),
            StreamAttr::Power => f.write_str("power"),
            StreamAttr::ComponentFlow(c) => write!(f, "{}", c.name),
            StreamAttr::MoleFraction(c) => write!(f, "x_{}", c.name),
            StreamAttr::MassFraction(c) => write!(f, "w_{}", c.name),
        }
    }
}

impl Serialize for StreamAttr {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stream {
    pub name: String,
    pub feed: Option<FeedSpec>,
    /// A first value for a stream a block computes (`stream s = estimate(...)`): the solver
    /// starts there and prefers the stream as a tear.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub estimate: Option<FeedSpec>,
    /// An energy stream (`stream q: W`): it carries a power, not material.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub energy: bool,
    /// An energy stream's unit as written and its size in W, for reports.
    #[serde(skip)]
    pub unit: Option<(String, f64)>,
    #[serde(skip)]
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Block {
    pub name: String,
    pub unit: Id<UnitOp>,
    /// port -> streams of the block's flowsheet (one, or a list for a port that takes several)
    pub connections: BTreeMap<String, Vec<Id<Stream>>>,
    /// parameter -> SI value
    pub params: BTreeMap<String, Matrix>,
    #[serde(skip)]
    pub span: Span,
}

/// A quantity of the flowsheet: a stream attribute, a block parameter or result, a named output
/// of the flowsheet, or a global constant (which a Monte-Carlo study may sample).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "of", rename_all = "snake_case")]
pub enum Quantity {
    Stream {
        stream: Id<Stream>,
        attribute: StreamAttr,
    },
    Block {
        block: Id<Block>,
        /// The name as written, for display.
        field: String,
        /// What the name reads or sets, resolved by the checker against the unit catalogue.
        #[serde(skip)]
        slot: BlockField,
    },
    Output {
        name: String,
        /// Its index among `Flowsheet::outputs`, resolved by the checker once the flowsheet
        /// is flattened ([`Quantity::UNRESOLVED_OUTPUT`] for a study's statistic, which is
        /// no output of the flowsheet).
        #[serde(skip)]
        output: usize,
    },
    /// A `param`: the flowsheet's own (`Flowsheet::params`), else the model's.
    Param {
        name: String,
        /// Which parameter the name is, resolved by the checker once the model's constants
        /// are known.
        #[serde(skip)]
        param: ParamRef,
    },
}

/// The parameter a [`Quantity::Param`] names: the flowsheet's own (`Flowsheet::params[i]`) or
/// the model's (`Model::constants[i]`, a `param`). The checker makes every reference of a
/// checked model index its list; [`ParamRef::UNRESOLVED`] indexes neither.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ParamRef {
    Flowsheet(usize),
    Model(usize),
}

impl ParamRef {
    /// A reference before the checker resolves it.
    pub const UNRESOLVED: ParamRef = ParamRef::Model(usize::MAX);
}

impl Quantity {
    /// The index of an output before the checker resolves it.
    pub const UNRESOLVED_OUTPUT: usize = usize::MAX;

    /// The output named `name`, resolved later by the checker.
    pub fn output(name: impl Into<String>) -> Quantity {
        Quantity::Output {
            name: name.into(),
            output: Quantity::UNRESOLVED_OUTPUT,
        }
    }

    /// A `param` named `name`, resolved later by the checker.
    pub fn param(name: impl Into<String>) -> Quantity {
        Quantity::Param {
            name: name.into(),
            param: ParamRef::UNRESOLVED,
        }
    }
}

/// What `B.name` is: a parameter slot of the block (its unit's parameters, then its energy
/// inlets) or a result slot (its results, then its energy outlets), as the unit catalogue
/// (`flowsheet::units::layout`) numbers them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum BlockField {
    Param(usize),
    Result(usize),
}

/// "make `target` equal `value` by varying `vary` within [lo, hi]"
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DesignSpec {
    pub target: Expr,
    pub value: Expr,
    pub vary: Quantity,
    pub lo: f64,
    pub hi: f64,
    /// The unit the range was written in, for messages.
    #[serde(skip)]
    pub vary_unit: Option<super::DisplayUnit>,
    /// The unit the target's value was written in (a number on either side), for messages.
    #[serde(skip)]
    pub target_unit: Option<super::DisplayUnit>,
    #[serde(skip)]
    pub span: Span,
}

impl DesignSpec {
    /// A value of the varied quantity (SI) in the unit its range was written in.
    pub fn show_vary(&self, si: f64) -> String {
        shown(si, self.vary_unit.as_ref(), true)
    }

    /// A difference of the spec's value and target (SI) in the unit the target was written
    /// in (a difference: an offset unit's offset does not apply).
    pub fn show_residual(&self, si: f64) -> String {
        shown(si, self.target_unit.as_ref(), false)
    }
}

fn shown(si: f64, u: Option<&super::DisplayUnit>, absolute: bool) -> String {
    let num = |v: f64| crate::base::fmt::fmt_number(v);
    match u {
        Some(u) => {
            let v = if absolute {
                (si - u.offset) / u.scale
            } else {
                si / u.scale
            };
            let unit = if absolute {
                u.unit.clone()
            } else {
                // A difference of degrees Celsius or Fahrenheit is a kelvin-sized step.
                match u.unit.as_str() {
                    "degC" => "delta_degC".into(),
                    "degF" => "delta_degF".into(),
                    other => other.into(),
                }
            };
            format!("{} {unit}", num(v))
        }
        None => num(si),
    }
}

/// "set `target` to `value`" evaluated during convergence.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Calculator {
    pub target: Quantity,
    pub value: Expr,
    #[serde(skip)]
    pub span: Span,
}

/// How a flowsheet's tears are accelerated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Accelerator {
    Direct,
    Wegstein,
    Broyden,
}

impl Accelerator {
    pub const ALL: [Accelerator; 3] = [
        Accelerator::Direct,
        Accelerator::Wegstein,
        Accelerator::Broyden,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Accelerator::Direct => "direct",
            Accelerator::Wegstein => "wegstein",
            Accelerator::Broyden => "broyden",
        }
    }
    pub fn from_name(name: &str) -> Option<Accelerator> {
        Accelerator::ALL.into_iter().find(|a| a.name() == name)
    }
}

/// The dimension of a quantity, for the layers that read the IR.
pub type Dimension = crate::units::Dim;

/// The unit a stream-table column is shown in: `shown = (si - offset) / scale`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TableUnit {
    pub column: String,
    pub unit: String,
    pub scale: f64,
    pub offset: f64,
    /// An output's unit (`table.profit = USD/day`) rather than a stream-table column's.
    #[serde(skip)]
    pub output: bool,
    /// The dimension of the quantity shown.
    #[serde(skip)]
    pub dim: Option<crate::units::Dim>,
}

/// The solver settings a flowsheet writes (`solver.tolerance = 1e-8`); those it leaves out take
/// the backend's defaults.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SolverSettings {
    /// Relative tear tolerance.
    pub tolerance: Option<f64>,
    pub max_iterations: Option<usize>,
    pub accelerator: Option<Accelerator>,
    /// Wegstein's `[q_min, q_max]`.
    pub wegstein_bounds: Option<(f64, f64)>,
    /// Streams to tear when several tear sets are equally good.
    pub tears: Vec<Id<Stream>>,
    /// Relative tolerance of the design specs.
    pub spec_tolerance: Option<f64>,
    pub spec_max_iterations: Option<usize>,
    /// Where the design specs are solved: around the converged flowsheet (the default) or
    /// with the tears, in one Broyden iteration.
    pub specs_with_tears: Option<bool>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Flowsheet {
    pub name: String,
    /// The quantities that `Expr::Var { var }` in this flowsheet's expressions refer to.
    pub quantities: Vec<Quantity>,
    pub streams: Vec<Stream>,
    pub blocks: Vec<Block>,
    pub specs: Vec<DesignSpec>,
    pub calculators: Vec<Calculator>,
    /// Named quantities (`profit = ...`) reports and studies can use.
    pub outputs: Vec<(String, Expr)>,
    /// Parameters declared in the flowsheet (`param x: unit = value`).
    pub params: Vec<Constant>,
    /// Streams a parent flowsheet connects when it uses this one as a block (`inlet air`,
    /// `outlet gas`). An inlet may carry feed conditions for running the flowsheet alone.
    pub inlets: Vec<Id<Stream>>,
    pub outlets: Vec<Id<Stream>>,
    pub solver: SolverSettings,
    /// Units of the stream table's columns (`table.T = degC`), in column order `T`, `P`,
    /// `molar_flow`, `mass_flow`; a column not given keeps its default (K, kPa, kmol/h, kg/h).
    pub table: Vec<TableUnit>,
    #[serde(skip)]
    pub span: Span,
}

impl Flowsheet {
    /// A flowsheet with an inlet that has no feed conditions runs only inside another.
    pub fn is_template(&self) -> bool {
        self.inlets
            .iter()
            .any(|s| self.streams[s.index].feed.is_none())
    }
}

/// A stream or block of the flowsheet by its id.
impl std::ops::Index<Id<Stream>> for Flowsheet {
    type Output = Stream;
    fn index(&self, id: Id<Stream>) -> &Stream {
        &self.streams[id.index]
    }
}

impl std::ops::Index<Id<Block>> for Flowsheet {
    type Output = Block;
    fn index(&self, id: Id<Block>) -> &Block {
        &self.blocks[id.index]
    }
}
