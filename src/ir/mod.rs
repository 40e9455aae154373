//! The checked model: every name resolved, every shape and unit checked, every value in SI.
//! The backends consume this and never the AST.
//!
//! **Invariant:** numbers here are SI (kg, m, s, K, mol, Pa, J, W, USD); absolute temperatures
//! are kelvin.

pub mod eval;

pub use eval::{EvalError, Func};

use crate::base::{ObjectiveKind, Sense, Span};
use crate::units::Dim;
use serde::Serialize;
use std::collections::BTreeMap;

/// A reference to an item: its index in the list that owns it (the model's list of its kind,
/// or for streams and blocks their flowsheet's) and its name, for messages. Serialised as the
/// name. **Invariant:** the checker creates an id only for an item it has pushed, and items are
/// never removed, so an id of a checked model always indexes its list.
pub struct Id<T> {
    pub index: usize,
    pub name: String,
    kind: std::marker::PhantomData<fn() -> T>,
}

impl<T> Id<T> {
    /// Ids are made by the checker (and [`Model::find`]), so that every id of a checked model
    /// indexes its list.
    pub(crate) fn new(index: usize, name: impl Into<String>) -> Id<T> {
        Id {
            index,
            name: name.into(),
            kind: std::marker::PhantomData,
        }
    }
}

impl<T> Clone for Id<T> {
    fn clone(&self) -> Self {
        Id::new(self.index, self.name.clone())
    }
}

impl<T> std::fmt::Debug for Id<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}#{}", self.name, self.index)
    }
}

impl<T> PartialEq for Id<T> {
    fn eq(&self, other: &Self) -> bool {
        self.index == other.index && self.name == other.name
    }
}

impl<T> Eq for Id<T> {}

impl<T> std::fmt::Display for Id<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name)
    }
}

impl<T> Serialize for Id<T> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.name)
    }
}

/// Items a model holds in a list of their kind, reachable by [`Model::get`].
pub trait Item: Sized {
    fn list(m: &Model) -> &[Self];
    fn item_name(&self) -> &str;
}

macro_rules! items {
    ($($t:ty => $field:ident),* $(,)?) => {
        $(impl Item for $t {
            fn list(m: &Model) -> &[Self] {
                &m.$field
            }
            fn item_name(&self) -> &str {
                &self.name
            }
        })*
    };
}

items!(
    System => systems,
    UncertaintySet => uncertainty_sets,
    Controller => controllers,
    Problem => problems,
    Plant => plants,
    Scenario => scenarios,
    Simulation => simulations,
    Component => components,
    UnitOp => units,
    Flowsheet => flowsheets,
    Study => studies,
);

/// A dense matrix, row-major. Vectors are columns (`n x 1`), scalars `1 x 1`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Matrix {
    pub rows: usize,
    pub cols: usize,
    pub data: Vec<f64>,
}

impl Matrix {
    pub fn scalar(v: f64) -> Matrix {
        Matrix {
            rows: 1,
            cols: 1,
            data: vec![v],
        }
    }
    pub fn filled(rows: usize, cols: usize, v: f64) -> Matrix {
        Matrix {
            rows,
            cols,
            data: vec![v; rows * cols],
        }
    }
    pub fn column(data: Vec<f64>) -> Matrix {
        Matrix {
            rows: data.len(),
            cols: 1,
            data,
        }
    }
    pub fn identity(n: usize) -> Matrix {
        let mut m = Matrix::filled(n, n, 0.0);
        for i in 0..n {
            m.data[i * n + i] = 1.0;
        }
        m
    }
    pub fn get(&self, r: usize, c: usize) -> f64 {
        self.data[r * self.cols + c]
    }
    pub fn is_scalar(&self) -> bool {
        self.rows == 1 && self.cols == 1
    }
    pub fn is_vector(&self) -> bool {
        self.cols == 1 || self.rows == 1
    }
    pub fn len(&self) -> usize {
        self.data.len()
    }
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }
    pub fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }
    /// The matrix product; the caller guarantees `self.cols == other.rows`.
    pub fn matmul(&self, other: &Matrix) -> Matrix {
        let mut out = Matrix::filled(self.rows, other.cols, 0.0);
        for i in 0..self.rows {
            for k in 0..self.cols {
                let x = self.get(i, k);
                if x == 0.0 {
                    continue;
                }
                for j in 0..other.cols {
                    out.data[i * other.cols + j] += x * other.get(k, j);
                }
            }
        }
        out
    }
}

/// A vector of `n` bounds; infinite where the model sets none (written `"inf"` and `"-inf"` in
/// JSON, which has no infinities).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Bounds {
    #[serde(serialize_with = "finite_or_word")]
    pub lower: Vec<f64>,
    #[serde(serialize_with = "finite_or_word")]
    pub upper: Vec<f64>,
}

fn finite_or_word<S: serde::Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    let mut seq = s.serialize_seq(Some(v.len()))?;
    for x in v {
        if x.is_finite() {
            seq.serialize_element(x)?;
        } else if *x > 0.0 {
            seq.serialize_element("inf")?;
        } else {
            seq.serialize_element("-inf")?;
        }
    }
    seq.end()
}

impl Bounds {
    pub fn free(n: usize) -> Bounds {
        Bounds {
            lower: vec![f64::NEG_INFINITY; n],
            upper: vec![f64::INFINITY; n],
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Signal {
    pub name: String,
    pub size: usize,
    /// The SI unit of the signal, written out (`m^3`), or `1`.
    pub unit: String,
    #[serde(skip)]
    pub dim: Dim,
    #[serde(skip)]
    pub span: Span,
    /// The unit the signal was declared in, for results (SI when it has none).
    #[serde(skip)]
    pub shown: Shown,
}

/// A unit to show values in: SI value = shown value * `scale` + `offset`.
#[derive(Clone, Debug, PartialEq)]
pub struct Shown {
    /// As declared (`m^3/h`, `degC`); empty for a value shown in SI.
    pub unit: String,
    pub scale: f64,
    pub offset: f64,
}

impl Default for Shown {
    fn default() -> Shown {
        Shown {
            unit: String::new(),
            scale: 1.0,
            offset: 0.0,
        }
    }
}

impl Shown {
    /// An SI value in this unit.
    pub fn of(&self, si: f64) -> f64 {
        (si - self.offset) / self.scale
    }
    /// A difference of SI values (a temperature difference) in this unit.
    pub fn of_difference(&self, si: f64) -> f64 {
        si / self.scale
    }
    /// The unit's name, or `si` when it shows SI values.
    pub fn name_or<'a>(&'a self, si: &'a str) -> &'a str {
        if self.unit.is_empty() {
            si
        } else {
            &self.unit
        }
    }
}

/// A linear discrete-time system x+ = A x + B u + D d.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct System {
    pub name: String,
    pub states: Signal,
    pub inputs: Signal,
    /// The disturbance or model-error signal that `D` multiplies.
    pub disturbances: Signal,
    pub a: Matrix,
    pub b: Matrix,
    pub d: Matrix,
    pub state_bounds: Bounds,
    pub input_bounds: Bounds,
    /// Sampling time in seconds, when the model gives one.
    pub sample_time: Option<f64>,
    #[serde(skip)]
    pub span: Span,
    /// Where each bound was written: per element, the lower and the upper bound's statement
    /// (empty for a derived system, whose bounds are the plant's).
    #[serde(skip)]
    pub bound_spans: BoundSpans,
}

/// The statements that set a system's bounds, per element `[lower, upper]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BoundSpans {
    pub state: Vec<[Option<Span>; 2]>,
    pub input: Vec<[Option<Span>; 2]>,
}

/// An uncertainty set over a vector of primitive uncertain parameters.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SetKind {
    /// lower <= xi <= upper
    Box {
        lower: Vec<f64>,
        upper: Vec<f64>,
    },
    /// ||xi - center||_1 <= radius
    Budget {
        center: Vec<f64>,
        radius: f64,
    },
    /// { center + shape u : ||u||_2 <= radius }
    Ellipsoid {
        center: Vec<f64>,
        shape: Matrix,
        radius: f64,
    },
    /// G xi <= h
    Polyhedron {
        g: Matrix,
        h: Vec<f64>,
    },
    /// The bounded-factor set of the thesis's eq. (6), one stage set per sampling interval.
    BoundedFactor(Box<BoundedFactor>),
    Intersection {
        parts: Vec<SetKind>,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BoundedFactor {
    pub factors: usize,
    pub beta: f64,
    pub phi0: Matrix,
    pub phi1: Matrix,
    pub x_nominal: Vec<f64>,
    pub x_lower: Vec<f64>,
    pub x_upper: Vec<f64>,
    pub e_lower: Vec<f64>,
    pub e_upper: Vec<f64>,
    /// Dimensions of the initial state (and `phi0`) and of the model error (and `phi1`); the
    /// factors themselves are dimensionless.
    #[serde(skip)]
    pub x_dim: Dim,
    #[serde(skip)]
    pub e_dim: Dim,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UncertaintySet {
    pub name: String,
    /// Dimension of the uncertain vector the set is over (for a bounded-factor set: factors per
    /// stage).
    pub dim: usize,
    /// The SI unit of the uncertain parameters (`1` for factors).
    pub unit: String,
    #[serde(skip)]
    pub quantity: Dim,
    pub set: SetKind,
    #[serde(skip)]
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// Explicit MPC by adjustable robust optimisation.
    AroMpc,
    /// Nominal online MPC, eqs. (1a)-(1f).
    Mpc,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Controller {
    pub name: String,
    pub kind: ControllerKind,
    pub system: Id<System>,
    pub uncertainty: Option<Id<UncertaintySet>>,
    pub control_horizon: usize,
    pub prediction_horizon: usize,
    pub q: Vec<f64>,
    pub w: Vec<f64>,
    pub r: Vec<f64>,
    pub objective: ObjectiveKind,
    #[serde(skip)]
    pub span: Span,
}

// ------------------------------------------------------------------------------------------
// General robust problems

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VarRole {
    HereAndNow,
    Adjustable,
    Uncertain,
}

/// An integer index expression affine in the loop binders: `constant + sum coeff * binder`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct IndexExpr {
    pub constant: i64,
    /// (binder id, coefficient), sorted by binder id.
    pub terms: Vec<(usize, i64)>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Loop {
    pub binder: usize,
    pub name: String,
    pub lo: i64,
    pub hi: i64,
}

/// A block of a variable: `d[lo..hi]` or `d[i, 1..t-1]`, one inclusive 1-based range per index
/// of the variable, possibly in terms of binders.
#[derive(Clone, Debug, PartialEq)]
pub struct Slice {
    /// The uncertain parameter, by index into [`Problem::vars`].
    pub var: Id<ProblemVar>,
    /// (lo, hi) of each index of the parameter.
    pub ranges: Vec<(IndexExpr, IndexExpr)>,
}

impl Serialize for Slice {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let ranges: Vec<String> = self
            .ranges
            .iter()
            .map(|(lo, hi)| {
                if lo == hi {
                    lo.to_string()
                } else {
                    format!("{lo}..{hi}")
                }
            })
            .collect();
        if ranges.is_empty() {
            // A scalar parameter, whole.
            return s.serialize_str(&self.var.to_string());
        }
        s.serialize_str(&format!("{}[{}]", self.var, ranges.join(", ")))
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ProblemVar {
    pub name: String,
    pub role: VarRole,
    /// Element count: the product of `shape`.
    pub size: usize,
    /// The extent of each index (`p[i in 1..2, t in 1..3]` has `[2, 3]`); empty for a
    /// scalar. Elements are stored row-major: the last index varies fastest.
    pub shape: Vec<usize>,
    /// The SI unit of its values.
    pub unit: String,
    /// The unit it was declared in, for results.
    #[serde(skip)]
    pub shown: Shown,
    /// For each index: the binder it was declared with (`t in 1..T`), or `None` for an index
    /// declared by its size. An uncertain parameter has one stage per value of its binders.
    pub over: Vec<Option<Loop>>,
    /// The uncertain blocks the adjustable variable's decision rule may depend on.
    pub depends_on: Vec<Slice>,
    /// For an uncertain parameter: its set.
    pub set: Option<Id<UncertaintySet>>,
    #[serde(skip)]
    pub span: Span,
}

impl ProblemVar {
    /// The 1-based multi-index of element `e` (0-based, row-major).
    pub fn multi_index(&self, mut e: usize) -> Vec<usize> {
        let mut out = vec![0; self.shape.len()];
        for (k, n) in self.shape.iter().enumerate().rev() {
            out[k] = e % n + 1;
            e /= n;
        }
        out
    }

    /// The 0-based row-major position of a 1-based multi-index, if it is inside the shape.
    pub fn position(&self, index: &[i64]) -> Option<usize> {
        if self.shape.is_empty() {
            // A scalar is also its own element 1.
            return matches!(index, [] | [1]).then_some(0);
        }
        if index.len() != self.shape.len() {
            return None;
        }
        let mut e = 0usize;
        for (&i, &n) in index.iter().zip(&self.shape) {
            if i < 1 || i as usize > n {
                return None;
            }
            e = e * n + (i as usize - 1);
        }
        Some(e)
    }

    /// `p[2, 3]` for element `e` (0-based); `p[1]` for a scalar.
    pub fn element_name(&self, e: usize) -> String {
        let ix = self.multi_index(e);
        if ix.is_empty() {
            return format!("{}[1]", self.name);
        }
        let parts: Vec<String> = ix.iter().map(ToString::to_string).collect();
        format!("{}[{}]", self.name, parts.join(","))
    }
}

/// A checked expression over an owner's variables. In dumps it is written in infix form:
/// `#2` is variable 2 of the owner's table, `$3` is loop binder 3, `#2[$3 - 1]` an element.
#[derive(Clone, Debug, PartialEq)]
pub enum Expr {
    Const {
        value: Matrix,
    },
    /// A whole variable, by index into the owner's variable table ([`Problem::vars`], the
    /// plant's slots, the flowsheet's quantities).
    Var {
        var: usize,
    },
    /// One element of a variable: `var[index]`, 1-based.
    Elem {
        var: usize,
        index: IndexExpr,
    },
    /// One element of a constant vector picked by a loop index, 1-based.
    ConstElem {
        values: Vec<f64>,
        index: IndexExpr,
    },
    /// A loop binder used as a number.
    Binder {
        binder: usize,
    },
    Neg {
        arg: Box<Expr>,
    },
    Add {
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    Sub {
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    Mul {
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    Div {
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    ElemMul {
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    ElemDiv {
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    Pow {
        base: Box<Expr>,
        exp: f64,
    },
    Call {
        func: Func,
        args: Vec<Expr>,
    },
    Sum {
        binder: Loop,
        body: Box<Expr>,
    },
}

impl std::fmt::Display for IndexExpr {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut first = true;
        for (b, c) in &self.terms {
            let sign = if *c < 0 { "-" } else { "+" };
            if first {
                if *c < 0 {
                    f.write_str("-")?;
                }
            } else {
                write!(f, " {sign} ")?;
            }
            if c.abs() != 1 {
                write!(f, "{}*", c.abs())?;
            }
            write!(f, "${b}")?;
            first = false;
        }
        if first {
            write!(f, "{}", self.constant)
        } else if self.constant != 0 {
            write!(
                f,
                " {} {}",
                if self.constant < 0 { "-" } else { "+" },
                self.constant.abs()
            )
        } else {
            Ok(())
        }
    }
}

fn fmt_num(x: f64) -> String {
    if x.is_finite() {
        serde_json::Number::from_f64(x).map_or_else(|| x.to_string(), |n| n.to_string())
    } else if x > 0.0 {
        "inf".into()
    } else {
        "-inf".into()
    }
}

impl std::fmt::Display for Expr {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Expr::Const { value } if value.is_scalar() => f.write_str(&fmt_num(value.data[0])),
            Expr::Const { value } => {
                f.write_str("[")?;
                for r in 0..value.rows {
                    if r > 0 {
                        f.write_str("; ")?;
                    }
                    let row: Vec<String> =
                        (0..value.cols).map(|c| fmt_num(value.get(r, c))).collect();
                    f.write_str(&row.join(", "))?;
                }
                f.write_str("]")
            }
            Expr::Var { var } => write!(f, "#{var}"),
            Expr::Elem { var, index } => write!(f, "#{var}[{index}]"),
            Expr::ConstElem { values, index } => {
                let v: Vec<String> = values.iter().map(|x| fmt_num(*x)).collect();
                write!(f, "[{}][{index}]", v.join(", "))
            }
            Expr::Binder { binder } => write!(f, "${binder}"),
            Expr::Neg { arg } => write!(f, "-{arg}"),
            Expr::Add { lhs, rhs } => write!(f, "({lhs} + {rhs})"),
            Expr::Sub { lhs, rhs } => write!(f, "({lhs} - {rhs})"),
            Expr::Mul { lhs, rhs } => write!(f, "({lhs} * {rhs})"),
            Expr::Div { lhs, rhs } => write!(f, "({lhs} / {rhs})"),
            Expr::ElemMul { lhs, rhs } => write!(f, "({lhs} .* {rhs})"),
            Expr::ElemDiv { lhs, rhs } => write!(f, "({lhs} ./ {rhs})"),
            Expr::Pow { base, exp } => write!(f, "({base} ^ {})", fmt_num(*exp)),
            Expr::Call { func, args } => {
                let a: Vec<String> = args.iter().map(|x| x.to_string()).collect();
                write!(f, "{func}({})", a.join(", "))
            }
            Expr::Sum { binder, body } => write!(
                f,
                "sum(${} in {}..{}, {body})",
                binder.binder, binder.lo, binder.hi
            ),
        }
    }
}

impl Flowsheet {
    /// A flowsheet with an inlet that has no feed conditions runs only inside another.
    pub fn is_template(&self) -> bool {
        self.inlets
            .iter()
            .any(|s| self.streams[s.index].feed.is_none())
    }
}

impl Expr {
    /// The expression with every variable index `v` replaced by `f(v)`.
    pub fn map_vars(&self, f: &dyn Fn(usize) -> usize) -> Expr {
        let b = |e: &Expr| Box::new(e.map_vars(f));
        match self {
            Expr::Var { var } => Expr::Var { var: f(*var) },
            Expr::Elem { var, index } => Expr::Elem {
                var: f(*var),
                index: index.clone(),
            },
            Expr::Const { .. } | Expr::ConstElem { .. } | Expr::Binder { .. } => self.clone(),
            Expr::Neg { arg } => Expr::Neg { arg: b(arg) },
            Expr::Pow { base, exp } => Expr::Pow {
                base: b(base),
                exp: *exp,
            },
            Expr::Sum { binder, body } => Expr::Sum {
                binder: binder.clone(),
                body: b(body),
            },
            Expr::Add { lhs, rhs } => Expr::Add {
                lhs: b(lhs),
                rhs: b(rhs),
            },
            Expr::Sub { lhs, rhs } => Expr::Sub {
                lhs: b(lhs),
                rhs: b(rhs),
            },
            Expr::Mul { lhs, rhs } => Expr::Mul {
                lhs: b(lhs),
                rhs: b(rhs),
            },
            Expr::Div { lhs, rhs } => Expr::Div {
                lhs: b(lhs),
                rhs: b(rhs),
            },
            Expr::ElemMul { lhs, rhs } => Expr::ElemMul {
                lhs: b(lhs),
                rhs: b(rhs),
            },
            Expr::ElemDiv { lhs, rhs } => Expr::ElemDiv {
                lhs: b(lhs),
                rhs: b(rhs),
            },
            Expr::Call { func, args } => Expr::Call {
                func: *func,
                args: args.iter().map(|a| a.map_vars(f)).collect(),
            },
        }
    }

    /// The variables (`Var` and `Elem`) the expression reads, each once, in increasing order.
    pub fn vars(&self) -> Vec<usize> {
        fn walk(e: &Expr, out: &mut Vec<usize>) {
            match e {
                Expr::Var { var } | Expr::Elem { var, .. } => out.push(*var),
                Expr::Const { .. } | Expr::ConstElem { .. } | Expr::Binder { .. } => {}
                Expr::Neg { arg } => walk(arg, out),
                Expr::Pow { base, .. } => walk(base, out),
                Expr::Sum { body, .. } => walk(body, out),
                Expr::Add { lhs, rhs }
                | Expr::Sub { lhs, rhs }
                | Expr::Mul { lhs, rhs }
                | Expr::Div { lhs, rhs }
                | Expr::ElemMul { lhs, rhs }
                | Expr::ElemDiv { lhs, rhs } => {
                    walk(lhs, out);
                    walk(rhs, out);
                }
                Expr::Call { args, .. } => args.iter().for_each(|a| walk(a, out)),
            }
        }
        let mut out = Vec::new();
        walk(self, &mut out);
        out.sort_unstable();
        out.dedup();
        out
    }
}

impl Serialize for Expr {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Relation {
    Le,
    Eq,
}

/// `lhs rel rhs` for every value of the loops; `>=` is stored flipped as `<=`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Constraint {
    pub label: String,
    pub loops: Vec<Loop>,
    pub lhs: Expr,
    pub rel: Relation,
    pub rhs: Expr,
    #[serde(skip)]
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Objective {
    #[serde(rename = "minimize", serialize_with = "is_minimize")]
    pub sense: Sense,
    pub kind: ObjectiveKind,
    pub expr: Expr,
    /// The SI unit of its value, written out (`USD`, `m^3/s`), or `1`.
    #[serde(skip)]
    pub unit: String,
    #[serde(skip)]
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Problem {
    pub name: String,
    pub vars: Vec<ProblemVar>,
    pub constraints: Vec<Constraint>,
    pub objective: Option<Objective>,
    #[serde(skip)]
    pub span: Span,
}

// ------------------------------------------------------------------------------------------
// Plants, scenarios, simulations

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PlantKind {
    /// x+ = A x + B u + D d with the plant's own D and disturbance bounds.
    Linear {
        system: Id<System>,
        d: Matrix,
        disturbance: Bounds,
        /// The dimension of the disturbance: the system's disturbance's with the system's `D`,
        /// the states' with a dimensionless `D` of the plant's own.
        #[serde(skip)]
        disturbance_dim: Dim,
    },
    /// dx/dt = f(x, u, d), integrated between samples.
    Ode(OdePlant),
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OdePlant {
    pub states: Vec<Signal>,
    pub inputs: Vec<Signal>,
    pub disturbances: Vec<Signal>,
    pub params: Vec<(String, f64)>,
    /// Initial state (SI).
    pub initial: Vec<f64>,
    pub state_bounds: Bounds,
    pub input_bounds: Bounds,
    pub disturbance_bounds: Bounds,
    /// One right-hand side per state, in SI per second. `Var { var }` is a slot: states, then
    /// inputs, then disturbances, then parameters.
    pub derivatives: Vec<Expr>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Plant {
    pub name: String,
    pub plant: PlantKind,
    #[serde(skip)]
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ScenarioKind {
    /// Every disturbance at its nominal (zero) value.
    Nominal,
    Constant {
        value: Vec<f64>,
    },
    /// Switches between the lower and upper disturbance bound every `period` intervals.
    Switching {
        period: usize,
    },
    /// `count` sequences drawn uniformly from the disturbance bounds, with initial states drawn
    /// from the initial-state set.
    Random {
        count: usize,
        seed: u64,
    },
    /// Set-point changes: `values[k]` from interval `times[k]` on.
    Setpoints {
        times: Vec<usize>,
        values: Matrix,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scenario {
    pub name: String,
    pub scenario: ScenarioKind,
    /// The unit of a constant disturbance or of the set-points (dimensionless otherwise).
    #[serde(skip)]
    pub dim: Dim,
    #[serde(skip)]
    pub span: Span,
}

/// What a simulation runs.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SimulationKind {
    /// Every controller on every scenario.
    ClosedLoop,
    /// Every controller on the scenario once per control horizon (with P = M).
    HorizonSweep { horizons: Vec<usize> },
}

/// The plant's state, input and disturbance (SI) at which the controllers' linear model was
/// obtained: controller state = plant state - `state`, plant input = controller input + `input`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OperatingPoint {
    pub state: Vec<f64>,
    pub input: Vec<f64>,
    pub disturbance: Vec<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Simulation {
    pub name: String,
    pub kind: SimulationKind,
    pub controllers: Vec<Id<Controller>>,
    pub plant: Id<Plant>,
    pub steps: usize,
    pub scenarios: Vec<Id<Scenario>>,
    /// The plant's operating point, when the controllers work in deviation variables from it.
    pub operating_point: Option<OperatingPoint>,
    #[serde(skip)]
    pub span: Span,
}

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

fn is_minimize<S: serde::Serializer>(sense: &Sense, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_bool(*sense == Sense::Minimize)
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
    },
    /// A `param`: the flowsheet's own (`Flowsheet::params`), else the model's.
    Param {
        name: String,
    },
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
    #[serde(skip)]
    pub span: Span,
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

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Constant {
    pub name: String,
    pub value: Matrix,
    pub unit: String,
    /// An absolute temperature (kelvin), as opposed to a temperature difference.
    pub absolute: bool,
    /// Declared with `param`: flowsheets and studies refer to it by name, so that a study can
    /// change it.
    pub param: bool,
    #[serde(skip)]
    pub dim: Dim,
}

/// Everything a set of files declares, in declaration order.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Model {
    pub constants: Vec<Constant>,
    pub systems: Vec<System>,
    pub uncertainty_sets: Vec<UncertaintySet>,
    pub controllers: Vec<Controller>,
    pub problems: Vec<Problem>,
    pub plants: Vec<Plant>,
    pub scenarios: Vec<Scenario>,
    pub simulations: Vec<Simulation>,
    pub components: Vec<Component>,
    pub units: Vec<UnitOp>,
    pub flowsheets: Vec<Flowsheet>,
    pub studies: Vec<Study>,
}

impl Model {
    /// The item an id refers to (ids of a checked model always index their list).
    pub fn get<T: Item>(&self, id: &Id<T>) -> &T {
        &T::list(self)[id.index]
    }
    /// The id of the item of kind `T` named `name`, if the model holds one.
    pub fn find<T: Item>(&self, name: &str) -> Option<Id<T>> {
        T::list(self)
            .iter()
            .position(|x| x.item_name() == name)
            .map(|i| Id::new(i, name))
    }
}

impl Flowsheet {
    pub fn stream(&self, id: &Id<Stream>) -> &Stream {
        &self.streams[id.index]
    }
    pub fn block(&self, id: &Id<Block>) -> &Block {
        &self.blocks[id.index]
    }
}

/// The canonical text form of a model: indented JSON with arrays of scalars on one line,
/// deterministic for a given input.
pub fn dump(m: &Model) -> Result<String, serde_json::Error> {
    let v = serde_json::to_value(m)?;
    let mut out = String::new();
    write_json(&v, 0, &mut out);
    Ok(out)
}

fn write_json(v: &serde_json::Value, indent: usize, out: &mut String) {
    use serde_json::Value as V;
    let pad = |n: usize| "  ".repeat(n);
    match v {
        V::Array(a) if a.iter().all(|x| !x.is_array() && !x.is_object()) => {
            let parts: Vec<String> = a.iter().map(|x| x.to_string()).collect();
            out.push('[');
            out.push_str(&parts.join(", "));
            out.push(']');
        }
        V::Array(a) => {
            out.push_str("[\n");
            for (i, x) in a.iter().enumerate() {
                out.push_str(&pad(indent + 1));
                write_json(x, indent + 1, out);
                out.push_str(if i + 1 < a.len() { ",\n" } else { "\n" });
            }
            out.push_str(&pad(indent));
            out.push(']');
        }
        V::Object(o) if o.is_empty() => out.push_str("{}"),
        V::Object(o) => {
            out.push_str("{\n");
            for (i, (k, x)) in o.iter().enumerate() {
                out.push_str(&pad(indent + 1));
                out.push_str(&serde_json::Value::String(k.clone()).to_string());
                out.push_str(": ");
                write_json(x, indent + 1, out);
                out.push_str(if i + 1 < o.len() { ",\n" } else { "\n" });
            }
            out.push_str(&pad(indent));
            out.push('}');
        }
        other => out.push_str(&other.to_string()),
    }
}
