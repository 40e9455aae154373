//! The robust-problem IR and its lowering to a conic program.
//!
//! After decision rules are substituted, every row is
//! `a0(z) + sum over stages s of xi_s' a_s(z)  (<= | ==)  0`, with each `a` affine in the solver
//! variables `z`. Equalities become `a0 = 0` and `a_s = 0` (coefficient matching, thesis eq. 11).
//! An inequality becomes `a0(z) + sum_s sigma_s(a_s(z)) <= 0` with `sigma_s` the support
//! function of stage s's set, written with new variables and cones (thesis eq. 12 for
//! polyhedra). Stage sets are independent, so worst cases separate by stage.
//!
//! **Invariant:** no uncertain symbol survives lowering: the conic program has only `z` and the
//! auxiliary variables of the support functions.

#![warn(clippy::wildcard_enum_match_arm)]

pub mod certify;
pub mod problem;
mod support;

pub use support::{compact, contains, lstsq, StageSet};

use crate::conic::{ConicProgram, Lin, RowOrigin, StageTerm};

#[derive(Clone, Debug)]
pub struct Stage {
    pub name: String,
    pub set: StageSet,
}

impl Stage {
    pub fn dim(&self) -> usize {
        self.set.dim()
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RowKind {
    Eq,
    Le,
}

#[derive(Clone, Debug)]
pub struct RobustRow {
    pub a0: Lin,
    /// (stage, one affine coefficient per parameter of the stage)
    pub stages: Vec<(usize, Vec<Lin>)>,
    pub kind: RowKind,
    pub origin: RowOrigin,
}

/// How stage sets are dualised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Dualisation {
    /// Simplify each set first (intersected boxes are one box, implied rows dropped) and use
    /// l1 / l-infinity epigraphs where they are exact.
    Compact,
    /// Write every polyhedral set as `G xi <= h` and use LP duality (thesis eq. 12).
    Polyhedral,
}

/// A robust problem over solver variables `z` (named in `vars`).
#[derive(Clone, Debug, Default)]
pub struct RobustProgram {
    pub vars: Vec<String>,
    pub stages: Vec<Stage>,
    pub rows: Vec<RobustRow>,
    /// Objective: sum of `weight * lin^2` plus `linear`, evaluated at the nominal parameters.
    pub squares: Vec<(f64, Lin)>,
    pub linear: Lin,
}

impl RobustProgram {
    pub fn add_var(&mut self, name: impl Into<String>) -> usize {
        self.vars.push(name.into());
        self.vars.len() - 1
    }

    /// About how many nonzeros the conic program will have, before it is built: each row's
    /// terms, and for each uncertain coordinate of an inequality two nonzeros and its
    /// coefficient's terms twice (the epigraph of the dualisation), of an equality its terms.
    pub fn estimated_nonzeros(&self) -> f64 {
        self.rows
            .iter()
            .map(|r| {
                let coords: f64 = r
                    .stages
                    .iter()
                    .flat_map(|(_, c)| c)
                    .map(|l| match r.kind {
                        RowKind::Le => 2.0 + 2.0 * l.terms.len() as f64,
                        RowKind::Eq => l.terms.len() as f64,
                    })
                    .sum();
                r.a0.terms.len() as f64 + coords
            })
            .sum()
    }

    /// The conic program: variables `z` first (same indices), then auxiliaries.
    pub fn lower(&self, mode: Dualisation) -> ConicProgram {
        self.lower_rows(mode, None)
    }

    /// The worst-case value of each inequality row at `z` (`> 0` is a violation), from the
    /// simplified stage sets on the primal side; equality rows give 0.
    pub fn row_violations(&self, z: &[f64], sets: &[StageSet]) -> Vec<f64> {
        self.rows
            .iter()
            .map(|row| match row.kind {
                RowKind::Eq => 0.0,
                RowKind::Le => {
                    let mut v = row.a0.eval(z);
                    for (s, coefs) in &row.stages {
                        let y: Vec<f64> = coefs.iter().map(|l| l.eval(z)).collect();
                        if y.iter().any(|a| *a != 0.0) {
                            v += certify::max_linear(&sets[*s], &y).unwrap_or(f64::INFINITY);
                        }
                    }
                    v
                }
            })
            .collect()
    }

    /// The simplified set of every stage.
    pub fn compact_sets(&self) -> Vec<StageSet> {
        self.stages.iter().map(|s| compact(&s.set)).collect()
    }

    /// The conic program of the rows marked in `include` (every row when `None`).
    pub fn lower_rows(&self, mode: Dualisation, include: Option<&[bool]>) -> ConicProgram {
        let mut cp = ConicProgram::default();
        for v in &self.vars {
            cp.add_var(v.clone());
        }
        let sets: Vec<StageSet> = self
            .stages
            .iter()
            .map(|s| match mode {
                Dualisation::Compact => compact(&s.set),
                Dualisation::Polyhedral => s.set.as_polyhedral(),
            })
            .collect();
        let mut cache = support::AbsCache::default();
        for (ri, row) in self.rows.iter().enumerate() {
            if include.is_some_and(|inc| !inc[ri]) {
                continue;
            }
            match row.kind {
                RowKind::Eq => {
                    cp.add_eq(row.a0.clone(), &row.origin);
                    for (s, coefs) in &row.stages {
                        for (k, c) in coefs.iter().enumerate() {
                            if c.is_zero() {
                                continue;
                            }
                            let o = row.origin.for_stage(StageTerm::Coefficient {
                                stage: self.stages[*s].name.clone(),
                                factor: k + 1,
                            });
                            cp.add_eq(c.clone(), &o);
                        }
                    }
                }
                RowKind::Le => {
                    let mut total = row.a0.clone();
                    for (s, coefs) in &row.stages {
                        if coefs.iter().all(Lin::is_zero) {
                            continue;
                        }
                        let o = row.origin.for_stage(StageTerm::WorstCase {
                            stage: self.stages[*s].name.clone(),
                        });
                        let bound = support::epigraph(&mut cp, &mut cache, &sets[*s], coefs, &o);
                        total.add_scaled(&bound, 1.0);
                    }
                    cp.add_le(total, &row.origin);
                }
            }
        }
        for (w, l) in &self.squares {
            cp.add_square(*w, l);
        }
        cp.add_linear(&self.linear);
        cp
    }
}

/// One solve's numbers, as the thesis reports them.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SolveReport {
    pub size: crate::conic::ProgramSize,
    pub status: crate::conic::SolveStatus,
    pub objective: f64,
    pub iterations: u32,
    pub seconds: f64,
    /// For a nominal objective: the tie-break solve that fixes the slopes.
    pub tie_break: Option<Box<SolveReport>>,
    /// Conic solves behind this report, and row-generation rounds.
    pub solves: usize,
    pub rounds: usize,
    /// Times the relaxation of a nominal objective grew because no robust slopes existed for
    /// its intercepts.
    pub regrown: usize,
}

impl SolveReport {
    pub fn empty() -> SolveReport {
        SolveReport {
            size: crate::conic::ProgramSize::default(),
            status: crate::conic::SolveStatus::Optimal,
            objective: 0.0,
            iterations: 0,
            seconds: 0.0,
            tie_break: None,
            solves: 0,
            rounds: 0,
            regrown: 0,
        }
    }

    /// Adds another report's solves, iterations and time; its program size and status.
    pub fn absorb(&mut self, other: &SolveReport) {
        self.size = other.size.clone();
        self.status = other.status;
        self.objective = other.objective;
        self.iterations += other.iterations;
        self.seconds += other.seconds;
        self.solves += other.solves;
        self.rounds += other.rounds;
    }

    /// Accumulates one solve: the last program's size, the sum of iterations and times.
    pub fn add(&mut self, cp: &crate::conic::ConicProgram, sol: &crate::conic::Solution) {
        self.size = cp.size();
        self.status = sol.status;
        self.objective = sol.objective;
        self.iterations += sol.iterations;
        self.seconds += sol.solve_seconds;
        self.solves += 1;
    }
}
