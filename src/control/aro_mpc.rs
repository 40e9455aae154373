//! The aro-MPC controller (thesis section 3.2 and appendix A) as a robust program.
//!
//! Robust model, eq. (3): x^_{i+1} = A x^_i + B u_i + D e_{i+1}, with x_t = x_nom + Phi0 xi_0
//! and e_i = Phi1 xi_i (eqs. 4-5). Full-recourse affine rules, eqs. (7)-(10):
//! u_i = v0_i + sum_{j<=i} U_{i,j} xi_j and x^_i = chi0_i + sum_{j<=i} X_{i,j} xi_j. Inputs are
//! blocked after the control horizon, (1f)/(A7): u_i = u_{M-1} for i >= M, so those steps share
//! the variables of step M-1. Per-stage factor sets are those of eq. (6).

use super::laws::ControlLaws;
use crate::base::ObjectiveKind;
use crate::conic::{self, ConicProgram, Lin, Place, RowOrigin, SolveStatus, SolverOptions};
use crate::ir::{BoundedFactor, Controller, Matrix, System};
use crate::robust::{
    compact, Dualisation, RobustProgram, RobustRow, RowKind, SolveReport, Stage, StageSet,
};

mod build;
mod culprits;

pub use culprits::{group_culprits, step_ranges, AroError, CulpritGroup, INFEASIBLE, LEVERS};

/// Variable indices of the decision rules.
#[derive(Clone, Debug)]
pub struct Layout {
    pub nx: usize,
    pub nu: usize,
    pub nf: usize,
    pub m: usize,
    pub p: usize,
    /// v0[i][k], i in 0..M
    pub v0: Vec<Vec<usize>>,
    /// u_slope[i][j][k * nf + f], i in 0..M, j in 0..=i
    pub u_slope: Vec<Vec<Vec<usize>>>,
    /// The predicted states x^_i, i in 1..=P, as affine functions of the solver variables:
    /// single variables in the sparse formulation, combinations of the input rules in the
    /// condensed one.
    pub states: Vec<Rule>,
}

/// An affine rule in the factors: intercept per component, slopes per stage and component,
/// each an affine function of the solver variables.
#[derive(Clone, Debug)]
pub struct Rule {
    pub c: Vec<Lin>,
    /// s[j][comp * nf + f]
    pub s: Vec<Vec<Lin>>,
}

/// How the predicted states enter the program.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Formulation {
    /// The thesis's: state intercepts and slopes are variables tied by the model equalities,
    /// eqs. (11)/(A2), matched coefficient by coefficient.
    Sparse,
    /// The states are substituted out: x^_{i+1} = A x^_i + B u_i + D Phi1 xi_{i+1} is expanded
    /// into the input rules, leaving no equalities.
    Condensed,
}

/// Which robust slopes a nominal objective's laws take.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Slopes {
    /// The tie-break's: the smallest weighted slopes that keep the optimal intercepts robust.
    /// These are the controller's laws.
    TieBreak,
    /// Any robust slopes with the optimal intercepts (the counterpart's optimum that row
    /// generation finds first), for runs that never use the slopes: a run whose realised
    /// factors are all zero applies the intercepts alone (see
    /// `closed_loop::factors_vanish`).
    AnyRobust,
}

pub struct AroMpc {
    pub name: String,
    pub program: RobustProgram,
    pub layout: Layout,
    pub objective: ObjectiveKind,
    pub x_nominal: Vec<f64>,
    pub set: BoundedFactor,
    pub formulation: Formulation,
    /// Weighted squares of the slopes with unit factor variance, for the tie-break.
    slope_squares: Vec<(f64, Lin)>,
    /// Where each bound of the bound rows was written, and its words, by bound.
    pub bound_sites: std::collections::BTreeMap<crate::conic::BoundRef, BoundSite>,
}

/// Where a declared bound was written, with the bound in words.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundSite {
    /// The statement that sets the bound.
    pub span: crate::base::Span,
    /// `x[2] >= -0.5`: the bound, without the words that say which signal it limits.
    pub text: String,
}

/// The size of a controller's full counterpart, estimated from its dimensions before it is
/// built (building it would take the memory the estimate is there to protect).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SizeEstimate {
    /// Nonzeros of the conic program of every robust row.
    pub nonzeros: f64,
    /// Peak memory of building and solving it.
    pub bytes: f64,
}

/// Bytes of peak memory per nonzero of the full counterpart: 884 and 870 measured (maximum
/// resident set of `aro solve`) for case study 1 at M = P = 100 and 200, with 246,288 and
/// 972,588 nonzeros; rounded up.
pub const BYTES_PER_NONZERO: f64 = 1024.0;

/// Estimates the full counterpart's size. The robust rows are the state bounds of steps 1..P
/// and the input bounds of steps 0..M-1; the rule of step i has (i + 1) nf slope coordinates,
/// and each dualised coordinate costs 2 nonzeros per row and twice the terms of its coefficient
/// per signal (the epigraph of a coefficient repeats them on two rows and is shared by the
/// rows of a signal): one term in the sparse formulation, which adds the
/// coefficient matching of every state slope (1 + nx + nu terms each); in the condensed one a
/// state coefficient of step i for stage j sums the input slopes of the steps between, about
/// (i - j) nu terms.
pub fn estimate_size(sys: &System, ctl: &Controller, nf: usize, form: Formulation) -> SizeEstimate {
    // (rows: finite bounds, signals with a finite bound: the rows of one signal share the
    // epigraphs of their coefficients)
    let counts = |b: &crate::ir::Bounds| {
        let rows = b.lower.iter().filter(|v| v.is_finite()).count()
            + b.upper.iter().filter(|v| v.is_finite()).count();
        let signals = (0..b.lower.len())
            .filter(|&i| b.lower[i].is_finite() || b.upper[i].is_finite())
            .count();
        (rows as f64, signals as f64)
    };
    let (nx, nu, nf) = (sys.states.size as f64, sys.inputs.size as f64, nf as f64);
    let (m, p) = (ctl.control_horizon, ctl.prediction_horizon);
    let ((rx, sx), (ru, su)) = (counts(&sys.state_bounds), counts(&sys.input_bounds));
    let mut nnz = 0.0;
    for i in 0..m {
        nnz += 2.0 * (ru + su) * (i + 1) as f64 * nf;
    }
    for i in 1..=p {
        let coords = (i + 1) as f64 * nf;
        match form {
            Formulation::Sparse => {
                nnz += 2.0 * (rx + sx) * coords + (1.0 + nx + nu) * nx * coords;
            }
            Formulation::Condensed => {
                // Stage j of step i: the input slopes of steps j..i-1.
                let terms: f64 = (0..=i).map(|j| (i - j) as f64 * nu).sum();
                nnz += (2.0 * rx + 2.0 * sx * terms / (i + 1) as f64) * coords;
            }
        }
    }
    SizeEstimate {
        nonzeros: nnz,
        bytes: nnz * BYTES_PER_NONZERO,
    }
}

/// The stage-0 and later stage sets of eq. (6).
pub fn stage_sets(bf: &BoundedFactor) -> (StageSet, StageSet) {
    let nf = bf.factors;
    let unit_box = StageSet::Box {
        lower: vec![-1.0; nf],
        upper: vec![1.0; nf],
    };
    let budget = {
        let mut g = Matrix::filled(2, nf, 1.0);
        for f in 0..nf {
            g.data[nf + f] = -1.0;
        }
        StageSet::Polyhedron {
            g,
            h: vec![bf.beta * nf as f64, bf.beta * nf as f64],
        }
    };
    let bounds = |phi: &Matrix, lo: Vec<f64>, hi: Vec<f64>| {
        let mut rows = Vec::new();
        let mut h = Vec::new();
        for r in 0..phi.rows {
            if hi[r].is_finite() {
                rows.extend((0..nf).map(|f| phi.get(r, f)));
                h.push(hi[r]);
            }
            if lo[r].is_finite() {
                rows.extend((0..nf).map(|f| -phi.get(r, f)));
                h.push(-lo[r]);
            }
        }
        StageSet::Polyhedron {
            g: Matrix {
                rows: h.len(),
                cols: nf,
                data: rows,
            },
            h,
        }
    };
    // x_L <= x_nom + Phi0 xi <= x_U. The bounds keep their offsets from the nominal state when
    // the controller is re-solved around a new one, so Phi0 xi stays in [x_L - x_nom, x_U - x_nom]
    // of the declared set.
    let x_lo: Vec<f64> = bf
        .x_lower
        .iter()
        .zip(&bf.x_nominal)
        .map(|(l, c)| l - c)
        .collect();
    let x_hi: Vec<f64> = bf
        .x_upper
        .iter()
        .zip(&bf.x_nominal)
        .map(|(u, c)| u - c)
        .collect();
    let s0 = StageSet::Intersection(vec![
        unit_box.clone(),
        budget.clone(),
        bounds(&bf.phi0, x_lo, x_hi),
    ]);
    let s1 = StageSet::Intersection(vec![
        unit_box,
        budget,
        bounds(&bf.phi1, bf.e_lower.clone(), bf.e_upper.clone()),
    ]);
    (s0, s1)
}

impl AroMpc {
    /// Builds the robust program for `ctl` around the nominal initial state `x_nom` (the set's
    /// own for the first solve, the last prediction for later ones; the set keeps its width).
    pub fn build(sys: &System, ctl: &Controller, bf: &BoundedFactor, x_nom: &[f64]) -> AroMpc {
        AroMpc::build_with(sys, ctl, bf, x_nom, Formulation::Sparse)
    }

    /// Lowers, solves, and for a nominal objective runs the tie-break solve.
    pub fn solve(
        &self,
        mode: Dualisation,
    ) -> Result<(ControlLaws, Vec<f64>, SolveReport), AroError> {
        self.solve_with(mode, None)
    }

    /// As [`AroMpc::solve`], forcing row generation on or off (`None`: on).
    pub fn solve_with(
        &self,
        mode: Dualisation,
        row_generation: Option<bool>,
    ) -> Result<(ControlLaws, Vec<f64>, SolveReport), AroError> {
        let generate = row_generation.unwrap_or(true);
        let (z, report) = if generate && self.objective == ObjectiveKind::Nominal {
            self.solve_nominal_by_rows(mode)?
        } else {
            self.solve_by_rounds(mode, generate, true)?
        };
        Ok((ControlLaws::from_solution(self, &z), z, report))
    }

    /// As [`AroMpc::solve`] with `Slopes::AnyRobust`: for a nominal objective the optimal
    /// intercepts with some robust slopes, those of row generation at the relaxation's own
    /// slopes, without the tie-break. The intercepts are the same when they are unique
    /// (`closed_loop::intercepts_unique`, which runs check before they ask for these); the laws
    /// differ only in how they react to nonzero factors, so they serve runs in which every
    /// realised factor is zero. Other objectives determine the slopes and solve as before.
    pub fn solve_for(
        &self,
        mode: Dualisation,
        slopes: Slopes,
    ) -> Result<(ControlLaws, Vec<f64>, SolveReport), AroError> {
        match slopes {
            Slopes::TieBreak => self.solve(mode),
            Slopes::AnyRobust if self.objective != ObjectiveKind::Nominal => self.solve(mode),
            Slopes::AnyRobust => match self.solve_by_rounds(mode, true, false) {
                Ok((z, report)) => Ok((ControlLaws::from_solution(self, &z), z, report)),
                // A solver failure (not an infeasibility): the tie-break's route may still
                // get through, and its laws serve the run as well.
                Err(AroError::Failed { .. }) => self.solve(mode),
                Err(e) => Err(e),
            },
        }
    }

    /// Row generation for objectives that determine the slopes (and the whole counterpart when
    /// `generate` is off): the equalities always, the robust inequalities once violated. Each
    /// round adds every row the primal-side check finds violated, so the last round's solution
    /// is optimal for the full counterpart (a relaxation's optimum that is feasible for every
    /// row). A nominal objective then gets its tie-break on the rows of the last round, unless
    /// `tie_break` is off.
    fn solve_by_rounds(
        &self,
        mode: Dualisation,
        generate: bool,
        tie_break: bool,
    ) -> Result<(Vec<f64>, SolveReport), AroError> {
        let opts = SolverOptions::default();
        let nz = self.program.vars.len();
        let sets = self.program.compact_sets();
        let mut active: Vec<bool> = self
            .program
            .rows
            .iter()
            .map(|r| r.kind == RowKind::Eq || !generate)
            .collect();
        let mut total = SolveReport::empty();
        let mut last_violated = None;
        let (x, cp) = loop {
            total.rounds += 1;
            let cp = self.program.lower_rows(mode, Some(&active));
            let sol = conic::solve(&cp, &opts);
            total.add(&cp, &sol);
            check_status(&cp, &sol, &total)?;
            if !activate_violated(
                &self.program,
                &sol.x[..nz],
                &sets,
                &mut active,
                &mut last_violated,
                true,
            ) {
                break (sol.x, cp);
            }
        };
        let mut x = x;
        if self.objective == ObjectiveKind::Nominal && tie_break {
            let first = x.clone();
            let (tb, slopes) = self.tie_break(mode, cp, &first, &mut active, &sets);
            total.tie_break = Some(Box::new(tb));
            x = slopes.unwrap_or(first);
        }
        Ok((x[..nz].to_vec(), total))
    }

    /// Row generation for the nominal objective. The nominal cost involves only the
    /// intercepts, so a relaxation's slopes are arbitrary and say nothing about the rows left
    /// out; the check is made at the tie-break's smallest slopes instead.
    ///
    /// 1. Seed: the nominal optimum without robust rows, with its smallest slopes (two
    ///    equality-constrained solves); the rows violated there (and their neighbours) start
    ///    the relaxation. None violated: that point is optimal for both solves.
    /// 2. The relaxation's intercepts; its optimal cost is a lower bound of the counterpart's.
    /// 3. The tie-break with those intercepts fixed, by rows of its own. Once it is feasible
    ///    for every row, the intercepts are optimal for the whole counterpart (they reach the
    ///    lower bound with robust laws) and the tie-break's slopes are its optimum too.
    /// 4. If no slopes keep the tie-break's rows with those intercepts, those rows join the
    ///    relaxation and step 2 is repeated (the relaxation grows every time, so this ends).
    ///
    /// Case study 1 (M = 50): the seed violates 51 of 200 rows (60 with their neighbours), the
    /// relaxation over them has the counterpart's optimum, and one tie-break over every row
    /// confirms it. The relaxation takes 15 interior-point iterations instead of the 42 that
    /// generation from the relaxation's own slopes needed.
    fn solve_nominal_by_rows(
        &self,
        mode: Dualisation,
    ) -> Result<(Vec<f64>, SolveReport), AroError> {
        let opts = SolverOptions::default();
        let nz = self.program.vars.len();
        let sets = self.program.compact_sets();
        let rows = self.program.rows.len();
        let equalities: Vec<bool> = self
            .program
            .rows
            .iter()
            .map(|r| r.kind == RowKind::Eq)
            .collect();
        let mut total = SolveReport::empty();
        // 1. The seed.
        total.rounds += 1;
        let cp0 = self.program.lower_rows(mode, Some(&equalities));
        let sol0 = conic::solve(&cp0, &opts);
        total.add(&cp0, &sol0);
        check_status(&cp0, &sol0, &total)?;
        let mut cp0b = cp0.clone();
        self.fix_intercepts(&mut cp0b, &sol0.x);
        let sol0b = conic::solve(&cp0b, &opts);
        let seeded = matches!(
            sol0b.status,
            SolveStatus::Optimal | SolveStatus::AlmostOptimal
        );
        let seed = if seeded { &sol0b.x } else { &sol0.x };
        let mut relaxed = equalities.clone();
        let mut unused = None;
        let violated = activate_violated(
            &self.program,
            &seed[..nz],
            &sets,
            &mut relaxed,
            &mut unused,
            false,
        );
        if !violated && seeded {
            let mut tb = SolveReport::empty();
            tb.add(&cp0b, &sol0b);
            tb.rounds = 1;
            total.tie_break = Some(Box::new(tb));
            return Ok((seed[..nz].to_vec(), total));
        }
        let inequalities = rows - equalities.iter().filter(|e| **e).count();
        let mut tb = SolveReport::empty();
        let mut last_own = None;
        loop {
            // 2. The relaxation.
            total.rounds += 1;
            let cp1 = self.program.lower_rows(mode, Some(&relaxed));
            let sol1 = conic::solve(&cp1, &opts);
            total.add(&cp1, &sol1);
            check_status(&cp1, &sol1, &total)?;
            // Rows violated at the relaxation's own slopes, while they are few and fewer
            // than in the previous round, join it directly: they are the likeliest to bind.
            let mut own = relaxed.clone();
            let before = last_own;
            if activate_violated(
                &self.program,
                &sol1.x[..nz],
                &sets,
                &mut own,
                &mut last_own,
                false,
            ) {
                let added = own
                    .iter()
                    .zip(&relaxed)
                    .filter(|(o, r)| **o && !**r)
                    .count();
                let inactive = relaxed.iter().filter(|r| !**r).count();
                if added * 4 < inactive && before.is_none_or(|b| last_own.is_some_and(|n| n < b)) {
                    relaxed = own;
                    continue;
                }
            }
            // 3. The tie-break over the relaxation's rows, or over every row when they are
            //    many already (its rounds would then cost more than they save).
            let mut active = relaxed.clone();
            let relaxed_rows = active.iter().filter(|a| **a).count() - (rows - inequalities);
            if relaxed_rows * 4 >= inequalities {
                active.iter_mut().for_each(|a| *a = true);
            }
            let cp = self.program.lower_rows(mode, Some(&active));
            let (round, slopes) = self.tie_break(mode, cp, &sol1.x, &mut active, &sets);
            tb.absorb(&round);
            if let Some(x) = slopes {
                total.tie_break = Some(Box::new(tb));
                return Ok((x[..nz].to_vec(), total));
            }
            // 4. No robust slopes with these intercepts: the tie-break's rows join the
            //    relaxation (they are more than its own, which its intercepts keep).
            total.regrown += 1;
            if active == relaxed {
                if relaxed.iter().all(|a| *a) {
                    // The tie-break failed on the whole counterpart: keep the relaxation's
                    // laws, which are robust (it had every row).
                    total.tie_break = Some(Box::new(tb));
                    return Ok((sol1.x[..nz].to_vec(), total));
                }
                // A numerical failure on the relaxation's own rows: the whole counterpart.
                relaxed.iter_mut().for_each(|a| *a = true);
            } else {
                relaxed = active;
            }
        }
    }

    /// The tie-break: the intercepts fixed at `first`, the smallest weighted slopes, by rows
    /// starting from those of `cp` (marked in `active`). `None` when no robust laws exist with
    /// those intercepts (or the solver fails).
    fn tie_break(
        &self,
        mode: Dualisation,
        cp: ConicProgram,
        first: &[f64],
        active: &mut [bool],
        sets: &[StageSet],
    ) -> (SolveReport, Option<Vec<f64>>) {
        // The nominal cost involves only the intercepts; with every q > 0 and B of full
        // column rank its optimal intercepts are unique, so the tie-break fixes them and
        // picks the smallest weighted slopes among the laws that stay robust with them.
        let nz = self.program.vars.len();
        let mut tb = SolveReport::empty();
        let mut cp = cp;
        // The tie-break's rounds are judged on their own.
        let mut last_violated = None;
        loop {
            tb.rounds += 1;
            self.fix_intercepts(&mut cp, first);
            let sol = solve_around(&cp, &first[..nz]);
            tb.add(&cp, &sol);
            if !matches!(
                sol.status,
                SolveStatus::Optimal | SolveStatus::AlmostOptimal
            ) {
                return (tb, None);
            }
            if !activate_violated(
                &self.program,
                &sol.x[..nz],
                sets,
                active,
                &mut last_violated,
                true,
            ) {
                return (tb, Some(sol.x));
            }
            cp = self.program.lower_rows(mode, Some(active));
        }
    }

    /// The infeasibility `proof` found for another counterpart (the same controller at a
    /// shorter horizon, say), if it holds for every row of this one: this counterpart is then
    /// infeasible too, and the error says so with the culprits the proof weighs here.
    pub fn proven_infeasible(
        &self,
        mode: Dualisation,
        proof: &std::sync::Arc<conic::Infeasibility>,
    ) -> Option<AroError> {
        let cp = self.program.lower_rows(mode, None);
        let z = cp.proves_infeasible(proof)?;
        let mut report = SolveReport::empty();
        report.status = SolveStatus::Infeasible;
        report.size = cp.size();
        Some(AroError::Infeasible {
            culprits: conic::culprits(&cp, &z),
            report: Box::new(report),
            proof: Some(proof.clone()),
        })
    }

    /// Adds rows fixing the intercepts at their values in `x`, and the slope objective.
    fn fix_intercepts(&self, cp: &mut ConicProgram, x: &[f64]) {
        let fixed = RowOrigin::new("nominal optimum", Place::Named("tie-break".into()));
        for &col in self.layout.v0.iter().flatten() {
            cp.add_eq(
                Lin {
                    terms: vec![(col, 1.0)],
                    constant: -x[col],
                },
                &fixed,
            );
        }
        // In the sparse formulation the state intercepts are variables of their own; in the
        // condensed one the inputs fix them.
        for rule in self
            .layout
            .states
            .iter()
            .filter(|_| self.formulation == Formulation::Sparse)
        {
            for c in &rule.c {
                let mut e = c.clone();
                e.constant -= c.eval(x);
                if !e.is_constant() {
                    cp.add_eq(e, &fixed);
                }
            }
        }
        cp.clear_objective();
        for (w, l) in &self.slope_squares {
            cp.add_square(*w, l);
        }
    }
}

/// Solves `cp` in the deviation from `x_ref` and returns the solution in `cp`'s variables.
///
/// The tie-break starts from the first solve's point this way (its fixed intercepts and its
/// slopes, robust for the rows that solve had): case study 1 (M = 50) needs 46 interior-point
/// iterations instead of 65, case studies 2 and 3 one to three more than from Clarabel's own
/// start. Clarabel's tolerances are relative to the data, which the shift enlarges, so the
/// deviation is solved to 1e-9: the certified violation of case study 1 stays at 2e-9 (1e-8 at
/// the default tolerance).
fn solve_around(cp: &ConicProgram, x_ref: &[f64]) -> conic::Solution {
    let mut shifted = cp.clone();
    shifted.shift(x_ref);
    let opts = SolverOptions {
        tolerance: 1e-9,
        ..SolverOptions::default()
    };
    let mut sol = conic::solve(&shifted, &opts);
    for (v, r) in sol.x.iter_mut().zip(x_ref) {
        *v += r;
    }
    sol
}

/// An infeasible or failed solve as the error it is.
fn check_status(
    cp: &ConicProgram,
    sol: &conic::Solution,
    report: &SolveReport,
) -> Result<(), AroError> {
    match sol.status {
        SolveStatus::Optimal | SolveStatus::AlmostOptimal => Ok(()),
        SolveStatus::Infeasible => Err(AroError::Infeasible {
            culprits: conic::culprits(cp, &sol.z),
            proof: cp.infeasibility(&sol.z).map(std::sync::Arc::new),
            report: Box::new(report.clone()),
        }),
        SolveStatus::Unbounded | SolveStatus::IterationLimit | SolveStatus::NumericalError => {
            Err(AroError::Failed {
                report: Box::new(report.clone()),
            })
        }
    }
}

/// Marks every inactive inequality row violated at `z`, and the rows of the same bound within
/// a few steps of it (bounds tend to be active over runs of steps, so this saves rounds);
/// `true` if any row was violated. With `fallback`, when a quarter or more of the inactive
/// rows are violated at once, or a third of all rows would be active, or more rows are
/// violated than in the previous round (`last`: the relaxation keeps uncovering rows), every
/// row is activated: generation then costs more rounds than it saves. With the nominal
/// objective, case study 1 (M = 50) seeds its relaxation with 60 of 200 rows and runs its
/// tie-break on all of them; case study 2 keeps 33 of 1,000 throughout.
fn activate_violated(
    prog: &RobustProgram,
    z: &[f64],
    sets: &[StageSet],
    active: &mut [bool],
    last: &mut Option<usize>,
    fallback: bool,
) -> bool {
    const WINDOW: usize = 3;
    let v = prog.row_violations(z, sets);
    let inactive = active.iter().filter(|a| !**a).count();
    let violated: Vec<usize> = (0..v.len())
        .filter(|&i| !active[i] && v[i] > 1e-9)
        .collect();
    let rows = prog.rows.iter().filter(|r| r.kind == RowKind::Le).count();
    let active_le = rows - inactive;
    let growing = last.is_some_and(|l| violated.len() > l);
    *last = Some(violated.len());
    if fallback
        && !violated.is_empty()
        && (violated.len() * 4 >= inactive || (active_le + violated.len()) * 3 >= rows || growing)
    {
        active.iter_mut().for_each(|a| *a = true);
        return true;
    }
    for &i in &violated {
        active[i] = true;
        let key = &prog.rows[i].origin.constraint;
        let step = |r: &RobustRow| match r.origin.place {
            Place::Step(step) => Some(step),
            Place::Whole | Place::StepState { .. } | Place::Instance { .. } | Place::Named(_) => {
                None
            }
        };
        let Some(si) = step(&prog.rows[i]) else {
            continue;
        };
        for (j, r) in prog.rows.iter().enumerate() {
            if !active[j]
                && r.kind == RowKind::Le
                && &r.origin.constraint == key
                && step(r).is_some_and(|sj| sj.abs_diff(si) <= WINDOW)
            {
                active[j] = true;
            }
        }
    }
    !violated.is_empty()
}

/// Variance of each factor of a stage, for a factor uniform on the stage's (compacted) box;
/// the unit box [-1, 1] when the set is not a box.
fn factor_variance(set: &StageSet, nf: usize) -> Vec<f64> {
    match compact(set) {
        StageSet::Box { lower, upper } => lower
            .iter()
            .zip(&upper)
            .map(|(l, u)| (u - l).powi(2) / 12.0)
            .collect(),
        // Factors uniform on [-1, 1] when the set is not a box.
        StageSet::L1Ball { .. }
        | StageSet::Ellipsoid { .. }
        | StageSet::Polyhedron { .. }
        | StageSet::Intersection(_) => vec![1.0 / 3.0; nf],
    }
}
