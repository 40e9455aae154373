//! General robust problems: variables and their roles, loops and slices, the checked
//! expression `Expr` with its infix dump, constraints and objectives.

use super::{Func, Id, Matrix, Shown, UncertaintySet};
use crate::base::{ObjectiveKind, Sense, Span};
use serde::Serialize;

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

fn is_minimize<S: serde::Serializer>(sense: &Sense, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_bool(*sense == Sense::Minimize)
}
