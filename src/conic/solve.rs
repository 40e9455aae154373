//! The Clarabel adapter.

use super::{ConeKind, ConicProgram};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SolveStatus {
    Optimal,
    /// Solved to reduced accuracy.
    AlmostOptimal,
    Infeasible,
    Unbounded,
    IterationLimit,
    NumericalError,
}

#[derive(Clone, Debug)]
pub struct SolverOptions {
    pub tolerance: f64,
    pub max_iter: u32,
    /// Clarabel's direct solver for the KKT system.
    pub linear_solver: &'static str,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            tolerance: 1e-8,
            max_iter: 200,
            linear_solver: default_linear_solver(),
        }
    }
}

/// The KKT solver. Clarabel's faer-based solver was measured against QDLDL in one run each:
/// case study 1 (M = 50) 0.60 s against 0.60 s for the first solve, case study 2 (M = 50)
/// 26.0 s against 18.2 s. The build therefore uses QDLDL and does not compile faer.
fn default_linear_solver() -> &'static str {
    "qdldl"
}

#[derive(Clone, Debug)]
pub struct Solution {
    pub status: SolveStatus,
    pub x: Vec<f64>,
    /// Dual values, one per row in solver order; for an infeasible problem, the certificate.
    pub z: Vec<f64>,
    pub objective: f64,
    pub iterations: u32,
    pub solve_seconds: f64,
}

type Assembled = (
    CscMatrix<f64>,
    Vec<f64>,
    CscMatrix<f64>,
    Vec<f64>,
    Vec<SupportedConeT<f64>>,
);

/// P, q, A, b and the cones in Clarabel's form.
fn assemble(p: &ConicProgram) -> Assembled {
    let n = p.num_vars();
    let rows = p.ordered_rows();
    let m = rows.len();
    // A in CSC: gather (row, col, value) by column.
    let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    let mut b = vec![0.0; m];
    for (i, (kind, _, e)) in rows.iter().enumerate() {
        // Zero / Nonneg: e(x) (==|<=) 0 is  a'x + s = -c with s in K.
        // SOC rows: s = -e(x)... written as s = b - A x with A = -a, b = c.
        let (sign, rhs) = match kind {
            ConeKind::Soc => (-1.0, e.constant),
            ConeKind::Zero | ConeKind::Nonneg => (1.0, -e.constant),
        };
        b[i] = rhs;
        for (c, v) in &e.terms {
            cols[*c].push((i, sign * v));
        }
    }
    let a = csc(m, n, cols);
    let mut pcols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for ((r, c), v) in &p.p {
        pcols[*c].push((*r, *v));
    }
    let pm = csc(n, n, pcols);
    let mut q = vec![0.0; n];
    for (c, v) in &p.q {
        q[*c] = *v;
    }
    let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
    let (nz, nn) = (p.zero.len(), p.nonneg.len());
    if nz > 0 {
        cones.push(SupportedConeT::ZeroConeT(nz));
    }
    if nn > 0 {
        cones.push(SupportedConeT::NonnegativeConeT(nn));
    }
    for blk in &p.soc {
        cones.push(SupportedConeT::SecondOrderConeT(blk.rows.len()));
    }
    (pm, q, a, b, cones)
}

/// Clarabel's settings. Iterative refinement stops after two steps instead of ten: on the
/// shipped models the certificates and optima are unchanged (largest violations 1e-10 to 1e-9,
/// objectives equal to 1e-11), and case studies 1 and 2 (M = 50) solve about 4 % and 3 %
/// faster (`aro bench`, three alternating runs of each build: 2.10 s to 2.02 s and 2.71 s to
/// 2.64 s).
fn settings(opts: &SolverOptions) -> clarabel::solver::DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .iterative_refinement_max_iter(2)
        .verbose(false)
        .tol_gap_abs(opts.tolerance)
        .tol_gap_rel(opts.tolerance)
        .tol_feas(opts.tolerance)
        .max_iter(opts.max_iter)
        .presolve_enable(false)
        .direct_solve_method(opts.linear_solver.to_string())
        .build()
        .expect("valid solver settings")
}

fn map_status(s: SolverStatus) -> SolveStatus {
    match s {
        SolverStatus::Solved => SolveStatus::Optimal,
        SolverStatus::AlmostSolved => SolveStatus::AlmostOptimal,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            SolveStatus::Infeasible
        }
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => SolveStatus::Unbounded,
        SolverStatus::MaxIterations | SolverStatus::MaxTime => SolveStatus::IterationLimit,
        SolverStatus::Unsolved
        | SolverStatus::NumericalError
        | SolverStatus::InsufficientProgress
        | SolverStatus::CallbackTerminated => SolveStatus::NumericalError,
    }
}

pub fn solve(p: &ConicProgram, opts: &SolverOptions) -> Solution {
    if p.num_vars() == 0 {
        // Clarabel needs a variable: a program without any (a problem of constants alone) is
        // solved with one that nothing uses, then given back without it.
        let mut q = p.clone();
        q.add_var("unused");
        let mut sol = solve(&q, opts);
        sol.x.clear();
        return sol;
    }
    let n = p.num_vars();
    let (pm, q, a, b, cones) = assemble(p);
    let m = b.len();
    let start = std::time::Instant::now();
    let mut solver = match DefaultSolver::new(&pm, &q, &a, &b, &cones, settings(opts)) {
        Ok(s) => s,
        Err(_) => {
            return Solution {
                status: SolveStatus::NumericalError,
                x: vec![0.0; n],
                z: vec![0.0; m],
                objective: f64::NAN,
                iterations: 0,
                solve_seconds: 0.0,
            };
        }
    };
    solver.solve();
    let sol = &solver.solution;
    Solution {
        status: map_status(sol.status),
        x: sol.x.clone(),
        z: sol.z.clone(),
        objective: sol.obj_val + p.objective_constant,
        iterations: sol.iterations,
        solve_seconds: start.elapsed().as_secs_f64(),
    }
}

fn csc(m: usize, n: usize, cols: Vec<Vec<(usize, f64)>>) -> CscMatrix<f64> {
    let mut colptr = Vec::with_capacity(n + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for mut c in cols {
        c.sort_by_key(|e| e.0);
        let mut last: Option<usize> = None;
        for (r, v) in c {
            if last == Some(r) {
                *nzval.last_mut().expect("entry") += v;
            } else {
                rowval.push(r);
                nzval.push(v);
                last = Some(r);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}

/// A solver kept across solves of one program whose right-hand side changes (online MPC):
/// the KKT structure and its ordering are computed once.
pub struct Persistent {
    solver: DefaultSolver<f64>,
    b: Vec<f64>,
    n: usize,
}

impl Persistent {
    /// Sets up the solver for `p`; `None` if Clarabel rejects the data.
    pub fn new(p: &ConicProgram, opts: &SolverOptions) -> Option<Persistent> {
        let (pm, q, a, b, cones) = assemble(p);
        let settings = settings(opts);
        let solver = DefaultSolver::new(&pm, &q, &a, &b, &cones, settings).ok()?;
        Some(Persistent {
            solver,
            b,
            n: p.num_vars(),
        })
    }

    /// The right-hand side in solver row order, as assembled.
    pub fn rhs(&self) -> &[f64] {
        &self.b
    }

    /// Solves with a new right-hand side.
    pub fn solve(&mut self, b: &[f64]) -> Solution {
        let start = std::time::Instant::now();
        if self.solver.update_b(&b.to_vec()).is_err() {
            return Solution {
                status: SolveStatus::NumericalError,
                x: vec![0.0; self.n],
                z: vec![],
                objective: f64::NAN,
                iterations: 0,
                solve_seconds: 0.0,
            };
        }
        self.solver.solve();
        let sol = &self.solver.solution;
        Solution {
            status: map_status(sol.status),
            x: sol.x.clone(),
            z: sol.z.clone(),
            objective: sol.obj_val,
            iterations: sol.iterations,
            solve_seconds: start.elapsed().as_secs_f64(),
        }
    }
}

/// Diagnostics of the KKT system Clarabel factors for `p`: its dimension, the nonzeros of its
/// upper triangle, the nonzeros of the LDL factor L under the AMD ordering, and the time of one
/// numerical factorisation in seconds.
pub fn kkt_fill(p: &ConicProgram) -> (usize, usize, usize, f64) {
    let (pm, _, a, _, _) = assemble(p);
    let (n, m) = (pm.n, a.m);
    let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n + m];
    for c in 0..n {
        let mut diag = false;
        for k in pm.colptr[c]..pm.colptr[c + 1] {
            let r = pm.rowval[k];
            if r <= c {
                cols[c].push((r, pm.nzval[k] + if r == c { 1e-8 } else { 0.0 }));
                diag |= r == c;
            }
        }
        if !diag {
            cols[c].push((c, 1e-8));
        }
    }
    for c in 0..n {
        for k in a.colptr[c]..a.colptr[c + 1] {
            cols[n + a.rowval[k]].push((c, a.nzval[k]));
        }
    }
    for i in 0..m {
        cols[n + i].push((n + i, -1.0));
    }
    let kkt = csc(n + m, n + m, cols);
    let nnz = kkt.nzval.len();
    let mut signs = vec![1i8; n];
    signs.extend(std::iter::repeat_n(-1i8, m));
    let opts = clarabel::qdldl::QDLDLSettingsBuilder::default()
        .Dsigns(signs)
        .build()
        .expect("settings");
    match clarabel::qdldl::QDLDLFactorisation::new(&kkt, Some(opts)) {
        Ok(mut f) => {
            let t0 = std::time::Instant::now();
            let _ = f.refactor();
            (n + m, nnz, f.nnzL(), t0.elapsed().as_secs_f64())
        }
        Err(_) => (n + m, nnz, 0, 0.0),
    }
}
