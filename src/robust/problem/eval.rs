//! The lowering of a problem's expressions to values affine in the uncertain parameters.

use super::NotAffine;
use crate::conic::Lin;
use crate::ir::{Expr, IndexExpr, Problem, VarRole};
use std::collections::BTreeMap;

/// An expression affine in the uncertain parameters, with coefficients affine in the solver
/// variables: `a0 + sum_s xi_s' a_s`.
#[derive(Clone, Debug, Default)]
pub(super) struct Aff {
    pub(super) a0: Lin,
    pub(super) stages: BTreeMap<usize, Vec<Lin>>,
}

impl Aff {
    pub(super) fn constant(c: f64) -> Aff {
        Aff {
            a0: Lin::constant(c),
            stages: BTreeMap::new(),
        }
    }
    pub(super) fn is_constant(&self) -> bool {
        self.a0.is_constant() && self.stages.values().all(|v| v.iter().all(Lin::is_zero))
    }
    pub(super) fn has_uncertain(&self) -> bool {
        self.stages.values().any(|v| v.iter().any(|l| !l.is_zero()))
    }
    pub(super) fn add_scaled(&mut self, o: &Aff, k: f64) {
        self.a0.add_scaled(&o.a0, k);
        for (s, v) in &o.stages {
            let e = self
                .stages
                .entry(*s)
                .or_insert_with(|| vec![Lin::default(); v.len()]);
            for (a, b) in e.iter_mut().zip(v) {
                a.add_scaled(b, k);
            }
        }
    }
    pub(super) fn scaled(&self, k: f64) -> Aff {
        let mut a = Aff::default();
        a.add_scaled(self, k);
        a
    }
}

/// A value: a matrix of affine expressions, row-major.
#[derive(Clone, Debug)]
pub(super) struct Val {
    pub(super) rows: usize,
    pub(super) cols: usize,
    pub(super) data: Vec<Aff>,
}

impl Val {
    pub(super) fn scalar(a: Aff) -> Val {
        Val {
            rows: 1,
            cols: 1,
            data: vec![a],
        }
    }
    pub(super) fn constant_scalar(&self) -> Option<f64> {
        (self.data.len() == 1 && self.data[0].is_constant()).then(|| self.data[0].a0.constant)
    }
    pub(super) fn is_constant(&self) -> bool {
        self.data.iter().all(Aff::is_constant)
    }
}

/// The lowering of expressions: the columns of each problem variable.
pub(super) struct Lowerer<'a> {
    pub(super) problem: &'a Problem,
    /// Per problem variable: for here-and-now, one column per element; for uncertain, the
    /// (stage, coordinate) of each element; for adjustable, the rule index of each element.
    pub(super) hn: BTreeMap<usize, Vec<usize>>,
    pub(super) unc: BTreeMap<usize, Vec<(usize, usize)>>,
    pub(super) adj: BTreeMap<usize, Vec<usize>>,
    pub(super) rules: Vec<RuleCols>,
}

/// A decision rule's intercept column and its slope columns by (stage, coordinate).
pub(super) type RuleCols = (usize, Vec<((usize, usize), usize)>);

/// An index at the loop binders' values; a binder outside its loop is an error.
pub(super) fn ix(index: &IndexExpr, env: &BTreeMap<usize, i64>) -> Result<i64, NotAffine> {
    let mut v = index.constant;
    for (b, c) in &index.terms {
        let x = env
            .get(b)
            .ok_or(NotAffine::BinderOutsideLoop { binder: *b })?;
        v += c * x;
    }
    Ok(v)
}

impl Lowerer<'_> {
    pub(super) fn element(&self, var: usize, e: usize, nstages: usize) -> Result<Aff, NotAffine> {
        let v = &self.problem.vars[var];
        if e >= v.size {
            return Err(NotAffine::IndexOutOfRange {
                index: e as i64 + 1,
                size: Some(v.size),
                of: Some(v.name.clone()),
            });
        }
        Ok(match v.role {
            VarRole::HereAndNow => Aff {
                a0: Lin::var(self.hn[&var][e]),
                stages: BTreeMap::new(),
            },
            VarRole::Uncertain => {
                let (s, k) = self.unc[&var][e];
                let mut a = Aff::default();
                let mut coefs = vec![Lin::default(); nstages];
                coefs[k] = Lin::constant(1.0);
                a.stages.insert(s, coefs);
                a
            }
            VarRole::Adjustable => {
                let (intercept, slopes) = &self.rules[self.adj[&var][e]];
                let mut a = Aff {
                    a0: Lin::var(*intercept),
                    stages: BTreeMap::new(),
                };
                for ((s, k), col) in slopes {
                    let _ = nstages;
                    let e = a
                        .stages
                        .entry(*s)
                        .or_insert_with(|| vec![Lin::default(); self.stage_dim(*s)]);
                    e[*k].add_scaled(&Lin::var(*col), 1.0);
                }
                a
            }
        })
    }

    pub(super) fn stage_dim(&self, s: usize) -> usize {
        self.unc
            .values()
            .flatten()
            .filter(|(st, _)| *st == s)
            .count()
    }

    pub(super) fn eval(&self, e: &Expr, env: &mut BTreeMap<usize, i64>) -> Result<Val, NotAffine> {
        use Expr as E;
        Ok(match e {
            E::Const { value } => Val {
                rows: value.rows,
                cols: value.cols,
                data: value.data.iter().map(|v| Aff::constant(*v)).collect(),
            },
            E::Var { var } => self.whole_var(*var)?,
            E::Elem { var, index } => {
                let i = ix(index, env)?;
                if i < 1 {
                    return Err(NotAffine::IndexOutOfRange {
                        index: i,
                        size: None,
                        of: Some(self.problem.vars[*var].name.clone()),
                    });
                }
                Val::scalar(self.element(*var, (i - 1) as usize, self.stage_dim_of(*var))?)
            }
            E::ConstElem { values, index } => {
                let i = ix(index, env)?;
                let v = usize::try_from(i - 1)
                    .ok()
                    .and_then(|k| values.get(k))
                    .ok_or(NotAffine::IndexOutOfRange {
                        index: i,
                        size: Some(values.len()),
                        of: None,
                    })?;
                Val::scalar(Aff::constant(*v))
            }
            E::Binder { binder } => {
                let x = env
                    .get(binder)
                    .ok_or(NotAffine::BinderOutsideLoop { binder: *binder })?;
                Val::scalar(Aff::constant(*x as f64))
            }
            E::Neg { arg } => {
                let v = self.eval(arg, env)?;
                Val {
                    data: v.data.iter().map(|a| a.scaled(-1.0)).collect(),
                    ..v
                }
            }
            E::Add { lhs, rhs } | E::Sub { lhs, rhs } => {
                let k = if matches!(e, E::Add { .. }) {
                    1.0
                } else {
                    -1.0
                };
                let (a, b) = (self.eval(lhs, env)?, self.eval(rhs, env)?);
                broadcast(&a, &b, |x, y| {
                    let mut r = x.clone();
                    r.add_scaled(y, k);
                    Ok(r)
                })?
            }
            E::Mul { lhs, rhs } | E::ElemMul { lhs, rhs } => {
                let (a, b) = (self.eval(lhs, env)?, self.eval(rhs, env)?);
                let matrix = matches!(e, E::Mul { .. }) && a.data.len() > 1 && b.data.len() > 1;
                if matrix {
                    matmul(&a, &b)?
                } else {
                    broadcast(&a, &b, product)?
                }
            }
            E::Div { lhs, rhs } | E::ElemDiv { lhs, rhs } => {
                let (a, b) = (self.eval(lhs, env)?, self.eval(rhs, env)?);
                broadcast(&a, &b, |x, y| {
                    if !y.is_constant() {
                        return Err(NotAffine::DependentDivisor);
                    }
                    Ok(x.scaled(1.0 / y.a0.constant))
                })?
            }
            E::Pow { base, exp } => {
                let b = self.eval(base, env)?;
                match b.constant_scalar() {
                    Some(c) => Val::scalar(Aff::constant(c.powf(*exp))),
                    None if *exp == 1.0 => b,
                    None => return Err(NotAffine::Power { exp: *exp }),
                }
            }
            E::Call { func, args } => self.call(*func, args, env)?,
            E::Sum { binder, body } => self.sum(binder, body, env)?,
        })
    }

    /// A whole variable: a vector, or a matrix for a variable of two indices.
    fn whole_var(&self, var: usize) -> Result<Val, NotAffine> {
        let v = &self.problem.vars[var];
        let n = v.size;
        let data = (0..n)
            .map(|i| self.element(var, i, self.stage_dim_of(var)))
            .collect::<Result<_, _>>()?;
        // A variable of two indices is a matrix, stored row-major as `Val` is.
        let (rows, cols) = match v.shape.as_slice() {
            [r, c] => (*r, *c),
            _ => (n, 1),
        };
        Ok(Val { rows, cols, data })
    }

    /// A function of the values of `args`: sums and transposes of any value, the others of
    /// constants only.
    fn call(
        &self,
        func: crate::ir::Func,
        args: &[Expr],
        env: &mut BTreeMap<usize, i64>,
    ) -> Result<Val, NotAffine> {
        use crate::ir::Func;
        let vals: Vec<Val> = args
            .iter()
            .map(|a| self.eval(a, env))
            .collect::<Result<_, _>>()?;
        Ok(match (func, vals.as_slice()) {
            (Func::Sum, [v]) => {
                let mut acc = Aff::default();
                for a in &v.data {
                    acc.add_scaled(a, 1.0);
                }
                Val::scalar(acc)
            }
            (Func::Transpose, [v]) => Val {
                rows: v.cols,
                cols: v.rows,
                data: (0..v.data.len())
                    .map(|k| v.data[(k % v.rows) * v.cols + k / v.rows].clone())
                    .collect(),
            },
            (f, [v]) if v.is_constant() && f.unary().is_some() => {
                let g = f.unary().unwrap_or(f64::abs);
                Val {
                    data: v
                        .data
                        .iter()
                        .map(|a| Aff::constant(g(a.a0.constant)))
                        .collect(),
                    ..v.clone()
                }
            }
            (f @ (Func::Min | Func::Max), [a, b]) if a.is_constant() && b.is_constant() => {
                broadcast(a, b, |x, y| {
                    let (x, y) = (x.a0.constant, y.a0.constant);
                    Ok(Aff::constant(if f == Func::Min {
                        x.min(y)
                    } else {
                        x.max(y)
                    }))
                })?
            }
            (f, _) => {
                return Err(NotAffine::Function {
                    func: f.to_string(),
                })
            }
        })
    }

    /// `sum(binder, body)`: the body summed over the binder's range, 0 for an empty one.
    fn sum(
        &self,
        binder: &crate::ir::Loop,
        body: &Expr,
        env: &mut BTreeMap<usize, i64>,
    ) -> Result<Val, NotAffine> {
        let mut acc: Option<Val> = None;
        for t in binder.lo..=binder.hi {
            env.insert(binder.binder, t);
            let v = self.eval(body, env)?;
            acc = Some(match acc {
                None => v,
                Some(a) => broadcast(&a, &v, |x, y| {
                    let mut r = x.clone();
                    r.add_scaled(y, 1.0);
                    Ok(r)
                })?,
            });
        }
        env.remove(&binder.binder);
        Ok(acc.unwrap_or_else(|| Val::scalar(Aff::constant(0.0))))
    }

    pub(super) fn stage_dim_of(&self, var: usize) -> usize {
        self.unc
            .get(&var)
            .and_then(|v| v.first())
            .map_or(0, |(s, _)| self.stage_dim(*s))
    }
}

/// The matrix product of two values.
fn matmul(a: &Val, b: &Val) -> Result<Val, NotAffine> {
    let mut data = Vec::with_capacity(a.rows * b.cols);
    for i in 0..a.rows {
        for j in 0..b.cols {
            let mut acc = Aff::default();
            for k in 0..a.cols {
                let t = product(&a.data[i * a.cols + k], &b.data[k * b.cols + j])?;
                acc.add_scaled(&t, 1.0);
            }
            data.push(acc);
        }
    }
    Ok(Val {
        rows: a.rows,
        cols: b.cols,
        data,
    })
}

pub(super) fn product(x: &Aff, y: &Aff) -> Result<Aff, NotAffine> {
    // An expression in the uncertain parameters alone, with constant coefficients.
    let pure_uncertain =
        |a: &Aff| a.a0.is_constant() && a.stages.values().all(|v| v.iter().all(Lin::is_constant));
    if x.is_constant() {
        Ok(y.scaled(x.a0.constant))
    } else if y.is_constant() {
        Ok(x.scaled(y.a0.constant))
    } else if !x.has_uncertain() && pure_uncertain(y) {
        Ok(scale_by_decisions(&x.a0, y))
    } else if !y.has_uncertain() && pure_uncertain(x) {
        Ok(scale_by_decisions(&y.a0, x))
    } else if x.has_uncertain() && y.has_uncertain() {
        Err(NotAffine::QuadraticInUncertain)
    } else {
        Err(NotAffine::BilinearInDecisions)
    }
}

/// `l (c0 + sum xi' c)` for constant `c0`, `c`: the coefficient of each uncertain parameter
/// becomes `c l`, affine in the decisions (an uncertain coefficient of a here-and-now decision).
pub(super) fn scale_by_decisions(l: &Lin, a: &Aff) -> Aff {
    Aff {
        a0: l.scaled(a.a0.constant),
        stages: a
            .stages
            .iter()
            .map(|(s, v)| (*s, v.iter().map(|c| l.scaled(c.constant)).collect()))
            .collect(),
    }
}

pub(super) fn broadcast(
    a: &Val,
    b: &Val,
    f: impl Fn(&Aff, &Aff) -> Result<Aff, NotAffine>,
) -> Result<Val, NotAffine> {
    if a.data.len() == 1 {
        Ok(Val {
            rows: b.rows,
            cols: b.cols,
            data: b
                .data
                .iter()
                .map(|y| f(&a.data[0], y))
                .collect::<Result<_, _>>()?,
        })
    } else if b.data.len() == 1 || a.data.len() == b.data.len() {
        let pick = |i: usize| {
            if b.data.len() == 1 {
                &b.data[0]
            } else {
                &b.data[i]
            }
        };
        Ok(Val {
            rows: a.rows,
            cols: a.cols,
            data: a
                .data
                .iter()
                .enumerate()
                .map(|(i, x)| f(x, pick(i)))
                .collect::<Result<_, _>>()?,
        })
    } else {
        Err(NotAffine::Shapes {
            a: a.data.len(),
            b: b.data.len(),
        })
    }
}
