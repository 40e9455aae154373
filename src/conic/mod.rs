//! The conic program in Clarabel's form: minimise 1/2 x'Px + q'x subject to Ax + s = b,
//! s in K, with K a product of zero, nonnegative and second-order cones. Every column and every
//! row keeps the model name it came from, so that solver output can be explained.

#![warn(clippy::wildcard_enum_match_arm)]

mod solve;

pub use solve::{kkt_fill, solve, Persistent, Solution, SolveStatus, SolverOptions};

use std::collections::BTreeMap;
use std::fmt::Write as _;

/// A sparse affine function `constant + sum coeff * x[col]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Lin {
    pub terms: Vec<(usize, f64)>,
    pub constant: f64,
}

impl Lin {
    pub fn constant(c: f64) -> Lin {
        Lin {
            terms: vec![],
            constant: c,
        }
    }
    pub fn var(col: usize) -> Lin {
        Lin {
            terms: vec![(col, 1.0)],
            constant: 0.0,
        }
    }
    pub fn is_constant(&self) -> bool {
        self.terms.is_empty()
    }
    pub fn is_zero(&self) -> bool {
        self.terms.is_empty() && self.constant == 0.0
    }
    pub fn add_scaled(&mut self, other: &Lin, k: f64) {
        if k == 0.0 {
            return;
        }
        self.constant += k * other.constant;
        self.terms
            .extend(other.terms.iter().map(|(c, v)| (*c, v * k)));
    }
    pub fn scaled(&self, k: f64) -> Lin {
        let mut l = Lin::default();
        l.add_scaled(self, k);
        l
    }
    /// Merges repeated columns and drops zero coefficients; sorts by column.
    pub fn compact(mut self) -> Lin {
        self.terms.sort_by_key(|t| t.0);
        let mut out: Vec<(usize, f64)> = Vec::with_capacity(self.terms.len());
        for (c, v) in self.terms {
            match out.last_mut() {
                Some((lc, lv)) if *lc == c => *lv += v,
                _ => out.push((c, v)),
            }
        }
        out.retain(|t| t.1 != 0.0);
        Lin {
            terms: out,
            constant: self.constant,
        }
    }
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.constant + self.terms.iter().map(|(c, v)| v * x[*c]).sum::<f64>()
    }
}

/// Where a row came from: the source constraint, the place in it (for time-indexed models the
/// step), for a row of a robust counterpart the uncertain stage it was built for, and for the
/// row of a declared bound which bound it is.
#[derive(Clone, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RowOrigin {
    pub constraint: String,
    pub place: Place,
    pub stage: Option<StageTerm>,
    /// The declared bound the constraint is (its text names the same bound in words).
    pub bound: Option<BoundRef>,
}

/// One declared bound of a time-indexed model: the lower or upper limit on one element of its
/// state or its input.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct BoundRef {
    pub signal: Signal,
    /// The element, from 0.
    pub index: usize,
    pub side: Side,
}

/// The signal a bound limits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Signal {
    State,
    Input,
}

/// Which limit of an element a bound is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Side {
    Lower,
    Upper,
}

/// Where in its source constraint a row sits.
#[derive(Clone, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Place {
    /// The constraint as a whole (no words).
    #[default]
    Whole,
    /// `at step 3`: a bound at one step of the horizon.
    Step(usize),
    /// `step 3 state 2`: one state's model equation at one step.
    StepState { step: usize, state: usize },
    /// `at i = 1, j = 2, element 3`: one instance of an indexed constraint, by the values of
    /// its loop variables (name, value) and the element of a vector or matrix constraint.
    Instance {
        at: Vec<(String, i64)>,
        element: Option<usize>,
    },
    /// A row named in words (`row 2 of G xi <= h`, `tie-break`).
    Named(String),
}

/// The uncertain stage a row of a robust counterpart was built for.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum StageTerm {
    /// `[w: 2]`: an equality's coefficient on the stage's `factor`-th parameter (from 1).
    Coefficient { stage: String, factor: usize },
    /// `[worst case over w]`: the bound on an inequality's worst case over the stage.
    WorstCase { stage: String },
}

impl RowOrigin {
    /// The origin of rows that sit at `place` in `constraint`, for no stage.
    pub fn new(constraint: impl Into<String>, place: Place) -> Self {
        RowOrigin {
            constraint: constraint.into(),
            place,
            stage: None,
            bound: None,
        }
    }

    /// The same origin, naming the declared bound its constraint is.
    pub fn with_bound(self, bound: BoundRef) -> Self {
        RowOrigin {
            bound: Some(bound),
            ..self
        }
    }

    /// The same origin for the rows built for `stage`.
    pub fn for_stage(&self, stage: StageTerm) -> Self {
        RowOrigin {
            stage: Some(stage),
            ..self.clone()
        }
    }

    /// The place and the stage in words (`at step 3 [worst case over w]`), empty for neither.
    pub fn detail(&self) -> String {
        let place = self.place.to_string();
        match &self.stage {
            None => place,
            Some(s) if place.is_empty() => s.to_string(),
            Some(s) => format!("{place} {s}"),
        }
    }

    /// The origin as an infeasibility certificate names it: without its stage, which the
    /// certificate's weights gather over, unless the stage is all the words of its detail.
    pub fn culprit(&self) -> RowOrigin {
        RowOrigin {
            constraint: self.constraint.clone(),
            place: self.place.clone(),
            stage: if self.place.is_whole() {
                self.stage.clone()
            } else {
                None
            },
            bound: self.bound,
        }
    }
}

impl Place {
    /// Whether the place has no words.
    fn is_whole(&self) -> bool {
        match self {
            Place::Whole => true,
            Place::Instance { at, element } => at.is_empty() && element.is_none(),
            Place::Named(s) => s.is_empty(),
            Place::Step(_) | Place::StepState { .. } => false,
        }
    }
}

/// `constraint detail`, trimmed: the name of a row for a reader.
impl std::fmt::Display for RowOrigin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(format!("{} {}", self.constraint, self.detail()).trim())
    }
}

/// A row's origin serialises as its name.
impl serde::Serialize for RowOrigin {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl std::fmt::Display for Place {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Place::Whole => Ok(()),
            Place::Step(step) => write!(f, "at step {step}"),
            Place::StepState { step, state } => write!(f, "step {step} state {state}"),
            Place::Instance { at, element } => {
                let at: Vec<String> = at.iter().map(|(n, v)| format!("{n} = {v}")).collect();
                match (at.is_empty(), element) {
                    (true, None) => Ok(()),
                    (true, Some(k)) => write!(f, "element {k}"),
                    (false, None) => write!(f, "at {}", at.join(", ")),
                    (false, Some(k)) => write!(f, "at {}, element {k}", at.join(", ")),
                }
            }
            Place::Named(s) => f.write_str(s),
        }
    }
}

impl std::fmt::Display for StageTerm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StageTerm::Coefficient { stage, factor } => write!(f, "[{stage}: {factor}]"),
            StageTerm::WorstCase { stage } => write!(f, "[worst case over {stage}]"),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum ConeKind {
    Zero,
    Nonneg,
    Soc,
}

#[derive(Clone, Debug)]
struct Row {
    /// `expr (== | <=) 0` for Zero / Nonneg; for SOC blocks, the rows `s = -expr` in order.
    expr: Lin,
    origin: usize,
}

#[derive(Clone, Debug)]
struct SocBlock {
    rows: Vec<Lin>,
    origin: usize,
}

/// A conic program under construction.
#[derive(Clone, Debug, Default)]
pub struct ConicProgram {
    pub col_names: Vec<String>,
    zero: Vec<Row>,
    nonneg: Vec<Row>,
    soc: Vec<SocBlock>,
    origins: Vec<RowOrigin>,
    origin_index: std::collections::HashMap<RowOrigin, usize>,
    /// Upper triangle of P.
    p: BTreeMap<(usize, usize), f64>,
    q: BTreeMap<usize, f64>,
    pub objective_constant: f64,
}

/// Sizes of a conic program, as the thesis reports them.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct ProgramSize {
    pub variables: usize,
    pub constraints: usize,
    pub equality_rows: usize,
    pub inequality_rows: usize,
    pub soc_cones: usize,
    pub soc_rows: usize,
    pub nonzeros: usize,
}

impl ConicProgram {
    pub fn add_var(&mut self, name: impl Into<String>) -> usize {
        self.col_names.push(name.into());
        self.col_names.len() - 1
    }
    pub fn num_vars(&self) -> usize {
        self.col_names.len()
    }
    fn origin(&mut self, o: &RowOrigin) -> usize {
        if let Some(i) = self.origin_index.get(o) {
            return *i;
        }
        self.origins.push(o.clone());
        self.origin_index.insert(o.clone(), self.origins.len() - 1);
        self.origins.len() - 1
    }
    /// `expr == 0`
    pub fn add_eq(&mut self, expr: Lin, origin: &RowOrigin) {
        let origin = self.origin(origin);
        self.zero.push(Row {
            expr: expr.compact(),
            origin,
        });
    }
    /// `expr <= 0`
    pub fn add_le(&mut self, expr: Lin, origin: &RowOrigin) {
        let origin = self.origin(origin);
        self.nonneg.push(Row {
            expr: expr.compact(),
            origin,
        });
    }
    /// `(t, v) in SOC`, i.e. `||v|| <= t`.
    pub fn add_soc(&mut self, t: Lin, v: Vec<Lin>, origin: &RowOrigin) {
        let origin = self.origin(origin);
        let mut rows = vec![t.compact()];
        rows.extend(v.into_iter().map(Lin::compact));
        self.soc.push(SocBlock { rows, origin });
    }
    /// Adds `weight * expr^2` to the objective.
    pub fn add_square(&mut self, weight: f64, expr: &Lin) {
        if weight == 0.0 {
            return;
        }
        let e = expr.clone().compact();
        // weight (a'x + c)^2 = x'(w a a')x + 2 w c a'x + w c^2; Clarabel minimises 1/2 x'Px.
        for (i, (ci, vi)) in e.terms.iter().enumerate() {
            for (cj, vj) in &e.terms[i..] {
                let (r, c) = if ci <= cj { (*ci, *cj) } else { (*cj, *ci) };
                // Upper triangle of the symmetric P: 2 w a_i a_j on and off the diagonal.
                *self.p.entry((r, c)).or_insert(0.0) += 2.0 * weight * vi * vj;
            }
            *self.q.entry(*ci).or_insert(0.0) += 2.0 * weight * e.constant * vi;
        }
        self.objective_constant += weight * e.constant * e.constant;
    }
    /// Adds `expr` (linear) to the objective.
    pub fn add_linear(&mut self, expr: &Lin) {
        for (c, v) in &expr.terms {
            *self.q.entry(*c).or_insert(0.0) += v;
        }
        self.objective_constant += expr.constant;
    }
    /// Rewrites the program in the deviation `d = x - x_ref` (columns beyond `x_ref` keep
    /// their values): every row's constant absorbs its value at `x_ref`, and the objective is
    /// re-expanded around it, so the optimum is `x_ref + d*` with the same objective value.
    pub fn shift(&mut self, x_ref: &[f64]) {
        let x = |c: usize| x_ref.get(c).copied().unwrap_or(0.0);
        let at = |e: &Lin| -> f64 { e.terms.iter().map(|(c, v)| v * x(*c)).sum() };
        for r in self.zero.iter_mut().chain(self.nonneg.iter_mut()) {
            r.expr.constant += at(&r.expr);
        }
        for r in self.soc.iter_mut().flat_map(|b| b.rows.iter_mut()) {
            r.constant += at(r);
        }
        // 1/2 (x + d)'P(x + d) + q'(x + d) = 1/2 d'Pd + (q + P x)'d + 1/2 x'Px + q'x, with P
        // stored as its upper triangle.
        let mut quad = 0.0;
        let mut grad: Vec<(usize, f64)> = Vec::new();
        for ((r, c), v) in &self.p {
            grad.push((*r, v * x(*c)));
            if r == c {
                quad += 0.5 * v * x(*r) * x(*r);
            } else {
                grad.push((*c, v * x(*r)));
                quad += v * x(*r) * x(*c);
            }
        }
        let lin: f64 = self.q.iter().map(|(c, v)| v * x(*c)).sum();
        for (c, v) in grad {
            *self.q.entry(c).or_insert(0.0) += v;
        }
        self.objective_constant += quad + lin;
    }

    pub fn clear_objective(&mut self) {
        self.p.clear();
        self.q.clear();
        self.objective_constant = 0.0;
    }

    pub fn size(&self) -> ProgramSize {
        let soc_rows: usize = self.soc.iter().map(|b| b.rows.len()).sum();
        let nnz = self
            .zero
            .iter()
            .chain(&self.nonneg)
            .map(|r| r.expr.terms.len())
            .sum::<usize>()
            + self
                .soc
                .iter()
                .flat_map(|b| &b.rows)
                .map(|r| r.terms.len())
                .sum::<usize>();
        ProgramSize {
            variables: self.num_vars(),
            constraints: self.zero.len() + self.nonneg.len() + soc_rows,
            equality_rows: self.zero.len(),
            inequality_rows: self.nonneg.len(),
            soc_cones: self.soc.len(),
            soc_rows,
            nonzeros: nnz,
        }
    }

    /// The rows in solver order with their cone, origin and expression.
    fn ordered_rows(&self) -> Vec<(ConeKind, usize, &Lin)> {
        let mut v: Vec<(ConeKind, usize, &Lin)> = Vec::new();
        v.extend(
            self.zero
                .iter()
                .map(|r| (ConeKind::Zero, r.origin, &r.expr)),
        );
        v.extend(
            self.nonneg
                .iter()
                .map(|r| (ConeKind::Nonneg, r.origin, &r.expr)),
        );
        for b in &self.soc {
            v.extend(b.rows.iter().map(|r| (ConeKind::Soc, b.origin, r)));
        }
        v
    }

    /// The origin of each row in solver order.
    pub fn row_origins(&self) -> Vec<&RowOrigin> {
        self.ordered_rows()
            .iter()
            .map(|(_, o, _)| &self.origins[*o])
            .collect()
    }

    /// A canonical text form: variables, the objective, and the rows grouped by cone and
    /// named by the source constraint they came from.
    pub fn dump(&self) -> String {
        let mut s = String::new();
        let sz = self.size();
        let _ = writeln!(
            s,
            "variables {}  constraints {}  nonzeros {}",
            sz.variables, sz.constraints, sz.nonzeros
        );
        for (i, n) in self.col_names.iter().enumerate() {
            let _ = writeln!(s, "{}", format!("  x{i} = {n}").trim_end());
        }
        let _ = writeln!(
            s,
            "minimize 1/2 x'Px + q'x + {}",
            num(self.objective_constant)
        );
        for ((r, c), v) in &self.p {
            let _ = writeln!(s, "  P[{r},{c}] = {}", num(*v));
        }
        for (c, v) in &self.q {
            let _ = writeln!(s, "  q[{c}] = {}", num(*v));
        }
        let mut last: Option<(ConeKind, usize)> = None;
        for (kind, o, e) in self.ordered_rows() {
            if last != Some((kind, o)) {
                let k = match kind {
                    ConeKind::Zero => "== 0",
                    ConeKind::Nonneg => "<= 0",
                    ConeKind::Soc => "in SOC (t, v...)",
                };
                let og = &self.origins[o];
                let _ = writeln!(
                    s,
                    "{}",
                    format!("{k}: {} {}", og.constraint, og.detail()).trim_end()
                );
                last = Some((kind, o));
            }
            let _ = writeln!(s, "  {}", lin_str(e));
        }
        s
    }
}

fn num(x: f64) -> String {
    let r = (x * 1e12).round() / 1e12;
    let r = if r == 0.0 { 0.0 } else { r };
    format!("{r}")
}

fn lin_str(l: &Lin) -> String {
    let mut parts: Vec<String> = l
        .terms
        .iter()
        .map(|(c, v)| format!("{} x{c}", num(*v)))
        .collect();
    if l.constant != 0.0 || parts.is_empty() {
        parts.push(num(l.constant));
    }
    parts.join(" + ").replace("+ -", "- ")
}

/// Source constraints weighted by the infeasibility certificate, heaviest first (ties by
/// name), each named by [`RowOrigin::culprit`].
pub fn culprits(cp: &ConicProgram, z: &[f64]) -> Vec<(RowOrigin, f64)> {
    let mut weight: std::collections::HashMap<RowOrigin, f64> = std::collections::HashMap::new();
    for (o, zi) in cp.row_origins().iter().zip(z) {
        *weight.entry(o.culprit()).or_insert(0.0) += zi.abs();
    }
    // In the order of their names, which the total is summed in.
    let mut named: Vec<(String, RowOrigin, f64)> = weight
        .into_iter()
        .map(|(o, w)| (o.to_string(), o, w))
        .collect();
    named.sort_by(|a, b| a.0.cmp(&b.0));
    let total: f64 = named.iter().map(|n| n.2).sum::<f64>().max(1e-300);
    let mut v: Vec<(String, RowOrigin, f64)> = named
        .into_iter()
        .map(|(n, o, w)| (n, o, w / total))
        .filter(|n| n.2 > 1e-6)
        .collect();
    v.sort_by(|a, b| b.2.total_cmp(&a.2).then(a.0.cmp(&b.0)));
    v.into_iter().map(|(_, o, w)| (o, w)).collect()
}

/// A proof that a program has no feasible point (Farkas): multipliers `y` on rows
/// `a'x + c (== | <=) 0`, `y >= 0` on the inequalities, with `sum y a = 0` and `sum y c > 0`
/// (any feasible x would give `sum y (a'x + c) = sum y c <= 0`). Its rows are kept as text (the
/// columns' names, the coefficients and the constant, bit for bit), so that it can be checked
/// against another program that holds the same rows: a longer horizon of the same controller
/// keeps every row of a shorter one.
#[derive(Clone, Debug)]
pub struct Infeasibility {
    /// (digest of the row's text, multiplier) of every row with a nonzero multiplier. A
    /// digest that matched another row would only make the check on that program fail: the
    /// check is made on its own rows.
    rows: Vec<((u64, u64), f64)>,
    /// `max |sum y a| / sum y c` where it was found: how exact it is.
    residual: f64,
}

/// Two independent 64-bit hashes of a row's text.
fn row_digest(kind: ConeKind, e: &Lin, names: &[String]) -> (u64, u64) {
    use std::hash::{Hash, Hasher};
    let text = row_text(kind, e, names);
    let h = |salt: u8| {
        let mut s = std::collections::hash_map::DefaultHasher::new();
        salt.hash(&mut s);
        text.hash(&mut s);
        s.finish()
    };
    (h(1), h(2))
}

/// The largest residual of a certificate kept as a proof (those of the shipped models are
/// about 5e-9).
const MAX_PROOF_RESIDUAL: f64 = 1e-6;

/// A row as text: its cone, its terms by column name (sorted), its constant, numbers by bits.
fn row_text(kind: ConeKind, e: &Lin, names: &[String]) -> String {
    let mut terms: Vec<(&str, u64)> = e
        .terms
        .iter()
        .filter(|(_, v)| *v != 0.0)
        .map(|(c, v)| (names.get(*c).map_or("", String::as_str), v.to_bits()))
        .collect();
    terms.sort_unstable();
    let mut s = format!("{kind:?}|{:x}", e.constant.to_bits());
    for (n, v) in terms {
        let _ = write!(s, "|{n}:{v:x}");
    }
    s
}

impl Infeasibility {
    /// `max |sum y a| / sum y c` where it was found: 0 for an exact proof.
    pub fn residual(&self) -> f64 {
        self.residual
    }
}

impl ConicProgram {
    /// `max |sum y a| / sum y c` of multipliers `z` (solver order), or `None` when they prove
    /// nothing here (`sum y c <= 0`, or a negative multiplier on an inequality).
    fn farkas_residual(&self, z: &[f64]) -> Option<f64> {
        let mut g = vec![0.0; self.num_vars()];
        let mut beta = 0.0;
        for ((kind, _, e), y) in self.ordered_rows().iter().zip(z) {
            if *kind == ConeKind::Nonneg && *y < 0.0 {
                return None;
            }
            for (c, a) in &e.terms {
                g[*c] += y * a;
            }
            beta += y * e.constant;
        }
        if g.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let worst = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        (beta > 0.0 && beta.is_finite()).then(|| worst / beta)
    }

    /// The infeasibility proof the multipliers `z` (solver order, as Clarabel reports them for
    /// an infeasible program) give, if they give one; programs with second-order cones are
    /// not handled.
    pub fn infeasibility(&self, z: &[f64]) -> Option<Infeasibility> {
        if !self.soc.is_empty() || z.len() != self.ordered_rows().len() {
            return None;
        }
        // A certificate of reduced accuracy (Clarabel's "almost infeasible") is not kept: a
        // residual r rules out only the points with |x|_1 < 1/r.
        let residual = self
            .farkas_residual(z)
            .filter(|r| *r <= MAX_PROOF_RESIDUAL)?;
        let rows = self
            .ordered_rows()
            .iter()
            .zip(z)
            .filter(|(_, y)| **y != 0.0)
            .map(|((kind, _, e), y)| (row_digest(*kind, e, &self.col_names), *y))
            .collect();
        Some(Infeasibility { rows, residual })
    }

    /// The multipliers (solver order) of `proof` on this program, when every row it weighs is a
    /// row of this one and it is as exact here as where it was found: then this program has no
    /// feasible point either.
    pub fn proves_infeasible(&self, proof: &Infeasibility) -> Option<Vec<f64>> {
        if !self.soc.is_empty() {
            return None;
        }
        let rows = self.ordered_rows();
        let mut index: std::collections::HashMap<(u64, u64), usize> =
            std::collections::HashMap::with_capacity(rows.len());
        for (i, (kind, _, e)) in rows.iter().enumerate() {
            index
                .entry(row_digest(*kind, e, &self.col_names))
                .or_insert(i);
        }
        let mut z = vec![0.0; rows.len()];
        for (text, y) in &proof.rows {
            z[*index.get(text)?] += y;
        }
        let residual = self.farkas_residual(&z)?;
        (residual <= proof.residual * (1.0 + 1e-9) + 1e-12).then_some(z)
    }
}
