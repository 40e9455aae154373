//! An infeasible or failed counterpart as an error, with the rows its certificate weighs
//! gathered by what the model says.

use crate::conic::{BoundRef, Place, RowOrigin};
use crate::robust::SolveReport;

/// How the message of an infeasible counterpart begins.
pub const INFEASIBLE: &str = "the robust problem is infeasible";

#[derive(Clone, Debug)]
pub enum AroError {
    /// The robust problem is infeasible; the rows the certificate weighs most, heaviest first.
    Infeasible {
        culprits: Vec<(RowOrigin, f64)>,
        report: Box<SolveReport>,
        /// The solver's proof, in a form a longer horizon can be checked against.
        proof: Option<std::sync::Arc<crate::conic::Infeasibility>>,
    },
    Failed {
        report: Box<SolveReport>,
    },
}

/// The rows of an infeasibility certificate gathered by what the model says: a bound with the
/// steps its rows weigh at, or one state's model equation with its steps.
#[derive(Clone, Debug, PartialEq)]
pub struct CulpritGroup {
    /// `the state bound x[2] >= -0.5`, `model eq. (3) for state 2`.
    pub constraint: String,
    /// The steps that carry at least a tenth of the group's heaviest step, ascending.
    pub steps: Vec<usize>,
    /// The group's share of the certificate.
    pub weight: f64,
    /// The bound the model declares that the group is (none for a model equation).
    pub bound: Option<BoundRef>,
}

impl CulpritGroup {
    /// `the state bound x[2] >= -0.5 at steps 12-30`.
    pub fn describe(&self) -> String {
        self.describe_as(&self.constraint)
    }

    /// The group's steps after other words for its constraint (`x[2] >= -0.5 at steps 12-30`).
    pub fn describe_as(&self, constraint: &str) -> String {
        if self.steps.is_empty() {
            return constraint.to_string();
        }
        format!("{constraint} at {}", step_ranges(&self.steps))
    }

    /// Whether the group is a bound the model declares (not a model equation).
    pub fn is_bound(&self) -> bool {
        self.bound.is_some()
    }
}

/// `step 3`, `steps 3-9`, `steps 1, 3-9`.
pub fn step_ranges(steps: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < steps.len() {
        let mut j = i;
        while j + 1 < steps.len() && steps[j + 1] == steps[j] + 1 {
            j += 1;
        }
        parts.push(if j == i {
            steps[i].to_string()
        } else {
            format!("{}-{}", steps[i], steps[j])
        });
        i = j + 1;
    }
    let word = if steps.len() == 1 { "step" } else { "steps" };
    format!("{word} {}", parts.join(", "))
}

/// Gathers the culprits of an infeasible counterpart (`the state bound x[2] >= -0.5 at step
/// 25`, `model eq. (3) step 18 state 2`) by bound and by state equation, bounds first, each
/// kind heaviest first.
pub fn group_culprits(culprits: &[(RowOrigin, f64)]) -> Vec<CulpritGroup> {
    let mut groups: Vec<(CulpritGroup, Vec<(usize, f64)>)> = Vec::new();
    for (origin, w) in culprits {
        let (constraint, step, bound) = match &origin.place {
            Place::Step(step) => (origin.constraint.clone(), Some(*step), origin.bound),
            Place::StepState { step, state } => (
                format!("{} for state {state}", origin.constraint),
                Some(*step),
                None,
            ),
            Place::Whole | Place::Instance { .. } | Place::Named(_) => {
                (origin.to_string(), None, None)
            }
        };
        let at = match groups.iter().position(|(g, _)| g.constraint == constraint) {
            Some(i) => i,
            None => {
                groups.push((
                    CulpritGroup {
                        constraint,
                        steps: vec![],
                        weight: 0.0,
                        bound,
                    },
                    vec![],
                ));
                groups.len() - 1
            }
        };
        groups[at].0.weight += w;
        if let Some(st) = step {
            groups[at].1.push((st, *w));
        }
    }
    let mut out: Vec<CulpritGroup> = groups
        .into_iter()
        .map(|(mut g, steps)| {
            let top = steps.iter().map(|(_, w)| *w).fold(0.0, f64::max);
            let mut st: Vec<usize> = steps
                .iter()
                .filter(|(_, w)| *w >= 0.1 * top)
                .map(|(s, _)| *s)
                .collect();
            st.sort_unstable();
            st.dedup();
            g.steps = st;
            g
        })
        .collect();
    out.sort_by(|a, b| {
        b.is_bound()
            .cmp(&a.is_bound())
            .then(b.weight.total_cmp(&a.weight))
            .then(a.constraint.cmp(&b.constraint))
    });
    out
}

/// What makes an infeasible counterpart feasible, in words.
pub const LEVERS: &str = "a smaller uncertainty set (narrower initial-state or model-error bounds), a shorter horizon, or wider bounds";

impl std::fmt::Display for AroError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AroError::Infeasible { culprits, .. } => {
                writeln!(f, "{INFEASIBLE}: no affine control law keeps every constraint for every realisation in the set")?;
                let groups = group_culprits(culprits);
                for g in groups.iter().filter(|g| g.is_bound()).take(4) {
                    writeln!(f, "  {} (weight {:.3})", g.describe(), g.weight)?;
                }
                for g in groups.iter().filter(|g| !g.is_bound()).take(2) {
                    writeln!(f, "  through {} (weight {:.3})", g.describe(), g.weight)?;
                }
                writeln!(f, "  it may become feasible with {LEVERS}")
            }
            AroError::Failed { report } => write!(
                f,
                "the solver stopped with status {:?} after {} iterations",
                report.status, report.iterations
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conic::{Side, Signal};

    #[test]
    fn culprits_gather_by_bound_and_state_with_their_steps() {
        let eq = |step: usize, state: usize, w: f64| {
            let place = Place::StepState { step, state };
            (RowOrigin::new("model eq. (3)", place), w)
        };
        let bound = |c: &str, b: BoundRef, step: usize, w: f64| {
            (RowOrigin::new(c, Place::Step(step)).with_bound(b), w)
        };
        let x2 = BoundRef {
            signal: Signal::State,
            index: 1,
            side: Side::Lower,
        };
        let u1 = BoundRef {
            signal: Signal::Input,
            index: 0,
            side: Side::Upper,
        };
        let culprits = vec![
            eq(18, 2, 0.30),
            eq(17, 2, 0.25),
            bound("the state bound x[2] >= -0.5", x2, 25, 0.10),
            bound("the state bound x[2] >= -0.5", x2, 24, 0.08),
            bound("the state bound x[2] >= -0.5", x2, 3, 0.001),
            bound("the input bound u[1] <= 10", u1, 2, 0.12),
            eq(4, 1, 0.14),
        ];
        let g = group_culprits(&culprits);
        let names: Vec<&str> = g.iter().map(|g| g.constraint.as_str()).collect();
        assert_eq!(
            names,
            [
                "the state bound x[2] >= -0.5",
                "the input bound u[1] <= 10",
                "model eq. (3) for state 2",
                "model eq. (3) for state 1"
            ]
        );
        assert!((g[0].weight - 0.181).abs() < 1e-12);
        // Step 3 carries less than a tenth of step 25's weight.
        assert_eq!(g[0].steps, [24, 25]);
        assert_eq!(
            g[0].describe(),
            "the state bound x[2] >= -0.5 at steps 24-25"
        );
        assert_eq!(g[2].describe(), "model eq. (3) for state 2 at steps 17-18");
        assert_eq!(
            (g[0].bound, g[1].bound, g[2].bound),
            (Some(x2), Some(u1), None)
        );
        assert_eq!(
            g[0].describe_as("x[2] >= -0.5"),
            "x[2] >= -0.5 at steps 24-25"
        );
    }

    #[test]
    fn steps_print_as_ranges() {
        assert_eq!(step_ranges(&[3]), "step 3");
        assert_eq!(step_ranges(&[1, 3, 4, 5, 9]), "steps 1, 3-5, 9");
    }
}
