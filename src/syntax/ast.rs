//! The abstract syntax tree: what the user wrote, with byte spans, before any checking.

use std::fmt;

pub use crate::base::{FileId, ObjectiveKind, Sense, Span};

#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

impl fmt::Display for Ident {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Module {
    pub file: FileId,
    pub items: Vec<Item>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Item {
    pub kind: ItemKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum UseTarget {
    /// `use "relative/path.aro"`
    Path(String),
    /// `use stdlib::mpc` or `use models::cs1`
    Module(Vec<Ident>),
}

#[derive(Clone, Debug, PartialEq)]
pub enum ItemKind {
    Use {
        target: UseTarget,
        span: Span,
    },
    /// `const NAME = value` (folded where it is used) or `param NAME = value` (kept symbolic
    /// in flowsheets and studies, so that they can change it).
    Const {
        name: Ident,
        unit: Option<UnitExpr>,
        value: Expr,
        param: bool,
    },
    Index {
        name: Ident,
        value: Expr,
    },
    Decl(Decl),
}

/// The kinds of named declarations at the top level.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DeclKind {
    System,
    Uncertainty,
    Controller,
    Problem,
    Plant,
    Simulation,
    Scenario,
    Component,
    Unit,
    Flowsheet,
    Study,
}

impl DeclKind {
    pub const ALL: [DeclKind; 11] = [
        DeclKind::System,
        DeclKind::Uncertainty,
        DeclKind::Controller,
        DeclKind::Problem,
        DeclKind::Plant,
        DeclKind::Simulation,
        DeclKind::Scenario,
        DeclKind::Component,
        DeclKind::Unit,
        DeclKind::Flowsheet,
        DeclKind::Study,
    ];

    /// The kind a keyword starts, if it starts one.
    pub fn from_word(word: &str) -> Option<DeclKind> {
        DeclKind::ALL.into_iter().find(|k| k.word() == word)
    }

    pub fn word(self) -> &'static str {
        match self {
            DeclKind::System => "system",
            DeclKind::Uncertainty => "uncertainty",
            DeclKind::Controller => "controller",
            DeclKind::Problem => "problem",
            DeclKind::Plant => "plant",
            DeclKind::Simulation => "simulation",
            DeclKind::Scenario => "scenario",
            DeclKind::Component => "component",
            DeclKind::Unit => "unit",
            DeclKind::Flowsheet => "flowsheet",
            DeclKind::Study => "study",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Decl {
    pub kind: DeclKind,
    pub kind_span: Span,
    pub name: Ident,
    /// `study sens on plant { ... }`
    pub on: Option<Ident>,
    pub body: DeclBody,
}

#[derive(Clone, Debug, PartialEq)]
pub enum DeclBody {
    /// `= constructor(arg: value, ...)` or any expression.
    Expr(Expr),
    Block(Vec<Stmt>),
}

/// What a declaration statement inside a block declares.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DeclareKind {
    State,
    Input,
    Disturbance,
    Output,
    Var,
    Adjustable,
    Uncertain,
    Param,
    Inlet,
    Outlet,
    Stream,
    Block,
}

impl DeclareKind {
    pub fn word(self) -> &'static str {
        match self {
            DeclareKind::State => "state",
            DeclareKind::Input => "input",
            DeclareKind::Disturbance => "disturbance",
            DeclareKind::Output => "output",
            DeclareKind::Var => "var",
            DeclareKind::Adjustable => "adjustable",
            DeclareKind::Uncertain => "uncertain",
            DeclareKind::Param => "param",
            DeclareKind::Inlet => "inlet",
            DeclareKind::Outlet => "outlet",
            DeclareKind::Stream => "stream",
            DeclareKind::Block => "block",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Dim {
    /// `[3]` or `[n]`
    Size(Expr),
    /// `[t in 1..T]`
    Binder(Binder),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Binder {
    pub name: Ident,
    pub domain: Expr,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Depends {
    Nothing(Span),
    On(Vec<Expr>),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Declarator {
    pub name: Ident,
    pub dims: Vec<Dim>,
    pub unit: Option<UnitExpr>,
    /// `uncertain d[3] in demand`
    pub domain: Option<Expr>,
    pub value: Option<Expr>,
    pub depends: Option<Depends>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum VaryRange {
    Within(Expr, Expr),
    FromTo {
        from: Expr,
        to: Expr,
        steps: Option<Expr>,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Stmt {
    pub kind: StmtKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum StmtKind {
    Declare {
        kind: DeclareKind,
        kind_span: Span,
        items: Vec<Declarator>,
    },
    Objective {
        sense: Sense,
        kind: Option<(ObjectiveKind, Span)>,
        expr: Expr,
    },
    Spec {
        target: Expr,
        vary: Expr,
        lo: Expr,
        hi: Expr,
    },
    Calc {
        target: Expr,
        value: Expr,
    },
    Vary {
        target: Expr,
        range: VaryRange,
    },
    Sample {
        target: Expr,
        dist: Expr,
    },
    Report(Vec<Expr>),
    /// `case OP1 { air.mass_flow = 23730 kg/h; E104.T_out = 713 K }`: a named operating point.
    Case {
        name: Ident,
        values: Vec<(Expr, Expr)>,
    },
    /// `for t in 1..T: expr` and `label[t in 1..T]: expr`
    Constraint {
        label: Option<Ident>,
        binders: Vec<Binder>,
        expr: Expr,
    },
    Assign {
        target: Expr,
        value: Expr,
    },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CmpOp {
    Le,
    Ge,
    Lt,
    Gt,
    Eq,
    Ne,
}

impl CmpOp {
    pub fn symbol(self) -> &'static str {
        match self {
            CmpOp::Le => "<=",
            CmpOp::Ge => ">=",
            CmpOp::Lt => "<",
            CmpOp::Gt => ">",
            CmpOp::Eq => "==",
            CmpOp::Ne => "!=",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    Add,
    Sub,
    /// `*`: matrix product, or scaling when one side is a scalar.
    Mul,
    Div,
    /// `.*`
    ElemMul,
    /// `./`
    ElemDiv,
    Pow,
}

impl BinOp {
    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::ElemMul => ".*",
            BinOp::ElemDiv => "./",
            BinOp::Pow => "^",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnOp {
    Neg,
    Not,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Arg {
    pub name: Option<Ident>,
    pub value: ArgValue,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ArgValue {
    Expr(Expr),
    /// `sum(t in 1..T, ...)`
    Binder(Binder),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    Number {
        value: f64,
        unit: Option<UnitExpr>,
    },
    Str(String),
    Bool(bool),
    Name(Ident),
    /// Rows of elements; `[1, 2; 3, 4]`.
    Matrix(Vec<Vec<Expr>>),
    Record(Vec<(Ident, Expr)>),
    Unary(UnOp, Box<Expr>),
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// A chain `a <= b <= c`.
    Compare(Vec<Expr>, Vec<(CmpOp, Span)>),
    Range(Box<Expr>, Box<Expr>),
    /// `c +- h`, or `+- h` alone (centre zero).
    PlusMinus(Option<Box<Expr>>, Box<Expr>),
    Call {
        callee: Box<Expr>,
        args: Vec<Arg>,
    },
    Index {
        base: Box<Expr>,
        indices: Vec<Expr>,
    },
    Field {
        base: Box<Expr>,
        name: Ident,
    },
    Transpose(Box<Expr>),
}

pub use crate::base::unit_expr::{UnitExpr, UnitFactor};
