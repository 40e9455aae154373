//! The one evaluator of [`Expr`]: the value of any expression at a point, with its gradient by
//! forward-mode differentiation (exact derivatives of the expression as written). It handles
//! every node and every function, elements and loop binders, sums and matrices, or returns a
//! typed [`EvalError`]; it never guesses.

use super::{Expr, IndexExpr};

/// The functions an expression can call.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Func {
    Sqrt,
    Exp,
    Log,
    Abs,
    /// Element-wise minimum of two arguments.
    Min,
    /// Element-wise maximum of two arguments.
    Max,
    /// The sum of a vector's or matrix's elements.
    Sum,
    Transpose,
}

impl Func {
    /// Every function, for tests that must cover them all.
    pub const ALL: [Func; 8] = [
        Func::Sqrt,
        Func::Exp,
        Func::Log,
        Func::Abs,
        Func::Min,
        Func::Max,
        Func::Sum,
        Func::Transpose,
    ];

    /// The name the language and the IR dump use.
    pub fn name(self) -> &'static str {
        match self {
            Func::Sqrt => "sqrt",
            Func::Exp => "exp",
            Func::Log => "log",
            Func::Abs => "abs",
            Func::Min => "min",
            Func::Max => "max",
            Func::Sum => "sum",
            Func::Transpose => "transpose",
        }
    }

    /// The function of a name, if there is one.
    pub fn from_name(name: &str) -> Option<Func> {
        Func::ALL.into_iter().find(|f| f.name() == name)
    }

    /// The real function applied element by element, for the functions of one number.
    pub fn unary(self) -> Option<fn(f64) -> f64> {
        match self {
            Func::Sqrt => Some(f64::sqrt),
            Func::Exp => Some(f64::exp),
            Func::Log => Some(f64::ln),
            Func::Abs => Some(f64::abs),
            Func::Min | Func::Max | Func::Sum | Func::Transpose => None,
        }
    }

    /// Number of arguments.
    pub fn arity(self) -> usize {
        match self {
            Func::Min | Func::Max => 2,
            Func::Sqrt | Func::Exp | Func::Log | Func::Abs | Func::Sum | Func::Transpose => 1,
        }
    }
}

impl std::fmt::Display for Func {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Why an expression has no value at a point.
#[derive(Clone, Debug, PartialEq)]
pub enum EvalError {
    /// A variable the point has no value for.
    UnknownVariable { var: usize },
    /// A loop binder used outside its loop.
    UnboundBinder { binder: usize },
    /// A 1-based index outside `1..=len`.
    IndexOutOfRange { index: i64, len: usize },
    /// Operands of incompatible shapes.
    Shape {
        op: &'static str,
        lhs: (usize, usize),
        rhs: (usize, usize),
    },
    /// A function called with the wrong number of arguments.
    Arity { func: Func, found: usize },
    /// A scalar was required.
    NotScalar { rows: usize, cols: usize },
}

impl std::fmt::Display for EvalError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EvalError::UnknownVariable { var } => write!(f, "no value for variable #{var}"),
            EvalError::UnboundBinder { binder } => {
                write!(f, "loop index ${binder} used outside its loop")
            }
            EvalError::IndexOutOfRange { index, len } => {
                write!(f, "index {index} is outside 1..{len}")
            }
            EvalError::Shape { op, lhs, rhs } => write!(
                f,
                "cannot {op} a {} x {} and a {} x {} value",
                lhs.0, lhs.1, rhs.0, rhs.1
            ),
            EvalError::Arity { func, found } => write!(
                f,
                "`{func}` takes {} argument(s), found {found}",
                func.arity()
            ),
            EvalError::NotScalar { rows, cols } => {
                write!(f, "expected a scalar, found a {rows} x {cols} value")
            }
        }
    }
}

/// The values of an owner's variables: variable `k` has `len(k)` elements, stored one after
/// another. Gradients are with respect to this flat vector.
#[derive(Clone, Debug)]
pub struct Point<'a> {
    values: &'a [f64],
    offsets: Vec<usize>,
}

impl<'a> Point<'a> {
    /// Every variable a scalar (a plant's slots, a flowsheet's quantities).
    pub fn scalars(values: &'a [f64]) -> Point<'a> {
        Point {
            values,
            offsets: (0..=values.len()).collect(),
        }
    }
    /// Variables of the given sizes, stored one after another in `values`; `None` when the
    /// sizes do not add up to the number of values.
    pub fn with_sizes(values: &'a [f64], sizes: &[usize]) -> Option<Point<'a>> {
        let mut offsets = vec![0];
        for s in sizes {
            offsets.push(offsets.last().copied().unwrap_or(0) + s);
        }
        (offsets.last() == Some(&values.len())).then_some(Point { values, offsets })
    }
    fn var(&self, var: usize) -> Result<(usize, usize), EvalError> {
        match (self.offsets.get(var), self.offsets.get(var + 1)) {
            (Some(&a), Some(&b)) => Ok((a, b - a)),
            _ => Err(EvalError::UnknownVariable { var }),
        }
    }
}

/// A value with its gradient: `rows x cols` elements (row-major), each with `n` partial
/// derivatives (`grad[k * n .. (k + 1) * n]` for element `k`); `n = 0` when no gradient is
/// wanted.
#[derive(Clone, Debug, PartialEq)]
pub struct Dual {
    pub rows: usize,
    pub cols: usize,
    pub value: Vec<f64>,
    pub grad: Vec<f64>,
    pub n: usize,
}

impl Dual {
    fn constant(rows: usize, cols: usize, value: Vec<f64>, n: usize) -> Dual {
        Dual {
            rows,
            cols,
            grad: vec![0.0; value.len() * n],
            value,
            n,
        }
    }
    fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }
    fn is_scalar(&self) -> bool {
        self.rows == 1 && self.cols == 1
    }
    fn g(&self, k: usize) -> &[f64] {
        &self.grad[k * self.n..(k + 1) * self.n]
    }
    /// The gradient of element `k`.
    pub fn gradient(&self, k: usize) -> &[f64] {
        self.g(k)
    }
    /// Applies `f` (value and derivative) to every element.
    fn map(mut self, f: impl Fn(f64) -> (f64, f64)) -> Dual {
        let n = self.n;
        for k in 0..self.value.len() {
            let (v, d) = f(self.value[k]);
            self.value[k] = v;
            for g in &mut self.grad[k * n..(k + 1) * n] {
                *g *= d;
            }
        }
        self
    }
}

/// Combines two values element by element (equal shapes, or one scalar broadcast); `f` gives
/// the value and its partial derivatives with respect to each operand.
fn zip(
    a: &Dual,
    b: &Dual,
    op: &'static str,
    f: impl Fn(f64, f64) -> (f64, f64, f64),
) -> Result<Dual, EvalError> {
    let (rows, cols) = if a.shape() == b.shape() || b.is_scalar() {
        a.shape()
    } else if a.is_scalar() {
        b.shape()
    } else {
        return Err(EvalError::Shape {
            op,
            lhs: a.shape(),
            rhs: b.shape(),
        });
    };
    let n = a.n;
    let len = rows * cols;
    let mut out = Dual::constant(rows, cols, vec![0.0; len], n);
    for k in 0..len {
        let ia = if a.is_scalar() { 0 } else { k };
        let ib = if b.is_scalar() { 0 } else { k };
        let (v, da, db) = f(a.value[ia], b.value[ib]);
        out.value[k] = v;
        let (ga, gb) = (a.g(ia), b.g(ib));
        for j in 0..n {
            out.grad[k * n + j] = da * ga[j] + db * gb[j];
        }
    }
    Ok(out)
}

fn matmul(a: &Dual, b: &Dual) -> Result<Dual, EvalError> {
    if a.is_scalar() || b.is_scalar() {
        return zip(a, b, "multiply", |x, y| (x * y, y, x));
    }
    if a.cols != b.rows {
        return Err(EvalError::Shape {
            op: "multiply",
            lhs: a.shape(),
            rhs: b.shape(),
        });
    }
    let n = a.n;
    let mut out = Dual::constant(a.rows, b.cols, vec![0.0; a.rows * b.cols], n);
    for i in 0..a.rows {
        for j in 0..b.cols {
            let o = i * b.cols + j;
            for k in 0..a.cols {
                let (ka, kb) = (i * a.cols + k, k * b.cols + j);
                let (x, y) = (a.value[ka], b.value[kb]);
                out.value[o] += x * y;
                for t in 0..n {
                    out.grad[o * n + t] += y * a.grad[ka * n + t] + x * b.grad[kb * n + t];
                }
            }
        }
    }
    Ok(out)
}

struct Evaluator<'a> {
    at: &'a Point<'a>,
    /// Gradient length: the number of values at the point, or 0 for values only.
    n: usize,
    /// Loop binders in scope, innermost last.
    binders: Vec<(usize, i64)>,
}

impl Evaluator<'_> {
    fn index(&self, ix: &IndexExpr) -> Result<i64, EvalError> {
        let mut v = ix.constant;
        for (b, c) in &ix.terms {
            let x = self
                .binders
                .iter()
                .rev()
                .find(|(id, _)| id == b)
                .map(|(_, x)| *x)
                .ok_or(EvalError::UnboundBinder { binder: *b })?;
            v += c * x;
        }
        Ok(v)
    }

    fn element(&self, index: i64, len: usize) -> Result<usize, EvalError> {
        if index >= 1 && (index as u64) <= len as u64 {
            Ok(index as usize - 1)
        } else {
            Err(EvalError::IndexOutOfRange { index, len })
        }
    }

    fn unit(&self, flat: usize) -> Dual {
        let mut d = Dual::constant(1, 1, vec![self.at.values[flat]], self.n);
        if self.n > 0 {
            d.grad[flat] = 1.0;
        }
        d
    }

    fn eval(&mut self, e: &Expr) -> Result<Dual, EvalError> {
        let n = self.n;
        match e {
            Expr::Const { value } => Ok(Dual::constant(
                value.rows,
                value.cols,
                value.data.clone(),
                n,
            )),
            Expr::Var { var } => {
                let (off, len) = self.at.var(*var)?;
                let mut d = Dual::constant(len, 1, self.at.values[off..off + len].to_vec(), n);
                if n > 0 {
                    for k in 0..len {
                        d.grad[k * n + off + k] = 1.0;
                    }
                }
                Ok(d)
            }
            Expr::Elem { var, index } => {
                let (off, len) = self.at.var(*var)?;
                let k = self.element(self.index(index)?, len)?;
                Ok(self.unit(off + k))
            }
            Expr::ConstElem { values, index } => {
                let k = self.element(self.index(index)?, values.len())?;
                Ok(Dual::constant(1, 1, vec![values[k]], n))
            }
            Expr::Binder { binder } => {
                let v = self.index(&IndexExpr {
                    constant: 0,
                    terms: vec![(*binder, 1)],
                })?;
                Ok(Dual::constant(1, 1, vec![v as f64], n))
            }
            Expr::Neg { arg } => Ok(self.eval(arg)?.map(|x| (-x, -1.0))),
            Expr::Add { lhs, rhs } => {
                let (a, b) = (self.eval(lhs)?, self.eval(rhs)?);
                zip(&a, &b, "add", |x, y| (x + y, 1.0, 1.0))
            }
            Expr::Sub { lhs, rhs } => {
                let (a, b) = (self.eval(lhs)?, self.eval(rhs)?);
                zip(&a, &b, "subtract", |x, y| (x - y, 1.0, -1.0))
            }
            Expr::Mul { lhs, rhs } => {
                let (a, b) = (self.eval(lhs)?, self.eval(rhs)?);
                matmul(&a, &b)
            }
            Expr::Div { lhs, rhs } => {
                let (a, b) = (self.eval(lhs)?, self.eval(rhs)?);
                if !b.is_scalar() {
                    return Err(EvalError::Shape {
                        op: "divide",
                        lhs: a.shape(),
                        rhs: b.shape(),
                    });
                }
                zip(&a, &b, "divide", |x, y| (x / y, 1.0 / y, -x / (y * y)))
            }
            Expr::ElemMul { lhs, rhs } => {
                let (a, b) = (self.eval(lhs)?, self.eval(rhs)?);
                zip(&a, &b, "multiply element-wise", |x, y| (x * y, y, x))
            }
            Expr::ElemDiv { lhs, rhs } => {
                let (a, b) = (self.eval(lhs)?, self.eval(rhs)?);
                zip(&a, &b, "divide element-wise", |x, y| {
                    (x / y, 1.0 / y, -x / (y * y))
                })
            }
            Expr::Pow { base, exp } => {
                let p = *exp;
                Ok(self.eval(base)?.map(|x| {
                    let d = if p == 0.0 { 0.0 } else { p * x.powf(p - 1.0) };
                    (x.powf(p), d)
                }))
            }
            Expr::Call { func, args } => self.call(*func, args),
            Expr::Sum { binder, body } => {
                let mut acc: Option<Dual> = None;
                for i in binder.lo..=binder.hi {
                    self.binders.push((binder.binder, i));
                    let term = self.eval(body);
                    self.binders.pop();
                    let term = term?;
                    acc = Some(match acc {
                        None => term,
                        Some(a) if a.shape() == term.shape() => {
                            zip(&a, &term, "sum", |x, y| (x + y, 1.0, 1.0))?
                        }
                        Some(a) => {
                            return Err(EvalError::Shape {
                                op: "sum",
                                lhs: a.shape(),
                                rhs: term.shape(),
                            })
                        }
                    });
                }
                Ok(acc.unwrap_or_else(|| Dual::constant(1, 1, vec![0.0], n)))
            }
        }
    }

    fn call(&mut self, func: Func, args: &[Expr]) -> Result<Dual, EvalError> {
        if args.len() != func.arity() {
            return Err(EvalError::Arity {
                func,
                found: args.len(),
            });
        }
        let a = self.eval(&args[0])?;
        match func {
            Func::Sqrt => Ok(a.map(|x| (x.sqrt(), 0.5 / x.sqrt()))),
            Func::Exp => Ok(a.map(|x| (x.exp(), x.exp()))),
            Func::Log => Ok(a.map(|x| (x.ln(), 1.0 / x))),
            Func::Abs => Ok(a.map(|x| (x.abs(), if x < 0.0 { -1.0 } else { 1.0 }))),
            Func::Min | Func::Max => {
                let b = self.eval(&args[1])?;
                let first = move |x: f64, y: f64| {
                    if func == Func::Min {
                        x <= y
                    } else {
                        x >= y
                    }
                };
                zip(&a, &b, func.name(), |x, y| {
                    if first(x, y) {
                        (x, 1.0, 0.0)
                    } else {
                        (y, 0.0, 1.0)
                    }
                })
            }
            Func::Sum => {
                let n = a.n;
                let mut out = Dual::constant(1, 1, vec![a.value.iter().sum()], n);
                for k in 0..a.value.len() {
                    for j in 0..n {
                        out.grad[j] += a.grad[k * n + j];
                    }
                }
                Ok(out)
            }
            Func::Transpose => {
                let n = a.n;
                let mut out = Dual::constant(a.cols, a.rows, vec![0.0; a.value.len()], n);
                for i in 0..a.rows {
                    for j in 0..a.cols {
                        let (from, to) = (i * a.cols + j, j * a.rows + i);
                        out.value[to] = a.value[from];
                        out.grad[to * n..(to + 1) * n].copy_from_slice(a.g(from));
                    }
                }
                Ok(out)
            }
        }
    }
}

/// The value of `e` at `at`, with the gradient of every element with respect to every value of
/// the point.
pub fn eval_dual(e: &Expr, at: &Point) -> Result<Dual, EvalError> {
    Evaluator {
        at,
        n: at.values.len(),
        binders: vec![],
    }
    .eval(e)
}

/// The value of `e` at `at`, without derivatives.
pub fn eval_value(e: &Expr, at: &Point) -> Result<Dual, EvalError> {
    Evaluator {
        at,
        n: 0,
        binders: vec![],
    }
    .eval(e)
}

fn scalar(d: Dual) -> Result<Dual, EvalError> {
    if d.is_scalar() {
        Ok(d)
    } else {
        Err(EvalError::NotScalar {
            rows: d.rows,
            cols: d.cols,
        })
    }
}

/// A scalar expression over scalar slots: its value and its gradient with respect to every
/// slot (exact derivatives of the expression as written, for linearising ODE plants).
pub fn value_and_gradient(e: &Expr, slots: &[f64]) -> Result<(f64, Vec<f64>), EvalError> {
    let d = scalar(eval_dual(e, &Point::scalars(slots))?)?;
    Ok((d.value[0], d.grad))
}

/// A scalar expression's value over scalar slots.
pub fn value(e: &Expr, slots: &[f64]) -> Result<f64, EvalError> {
    Ok(scalar(eval_value(e, &Point::scalars(slots))?)?.value[0])
}
