//! Why a closed-loop run, a simulation, an export or a figure of the control backend stopped,
//! as data: code branches on the variant (a horizon sweep notes infeasible points and fails on
//! the others); the message is rendered from it here, in one place.

use super::aro_mpc::AroError;
use super::ode::OdeError;

#[derive(Clone, Debug)]
pub enum ControlError {
    /// No robust controller exists at this point: the counterpart is infeasible. `shown_by`
    /// gives the horizons (M, P) of the same counterpart whose infeasibility proof settled this
    /// one without a solve.
    Infeasible {
        error: AroError,
        shown_by: Option<(usize, usize)>,
    },
    /// The counterpart's solver stopped without an answer.
    Solver(AroError),
    /// A controller that is not an aro-MPC controller was asked for its robust program.
    NotAroMpc { controller: String },
    /// An aro-MPC controller without an uncertainty set, or with one that is not a
    /// bounded-factor set.
    NoBoundedFactor {
        controller: String,
        set: Option<String>,
    },
    /// The online MPC's quadratic program could not be set up.
    OnlineMpcSetup,
    /// The plant's equations could not be integrated over an interval (counted from 1).
    Integration { interval: usize, error: OdeError },
    /// A point of a sweep that no worker evaluated.
    NotEvaluated,
    /// A law to export holds a number C cannot write.
    NonFiniteLaw { value: f64 },
    /// Two controllers whose C macros would clash.
    CaseClash { first: String, second: String },
    /// The figure backend failed.
    Figure(String),
}

impl ControlError {
    /// No robust controller exists at this point (as opposed to a run that broke): a finding
    /// of a horizon sweep, not a failure.
    pub fn is_infeasible(&self) -> bool {
        matches!(self, ControlError::Infeasible { .. })
    }

    /// From a failed solve of a counterpart.
    pub fn from_solve(error: AroError) -> ControlError {
        match error {
            AroError::Infeasible { .. } => ControlError::Infeasible {
                error,
                shown_by: None,
            },
            AroError::Failed { .. } => ControlError::Solver(error),
        }
    }
}

impl std::fmt::Display for ControlError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ControlError::Infeasible { error, shown_by } => {
                write!(f, "{error}")?;
                if let Some((m0, p0)) = shown_by {
                    writeln!(f, "  shown by the infeasibility proof of the same counterpart at M = {m0}, P = {p0} (every row it weighs is a row here; the bounds above are its own)")?;
                }
                Ok(())
            }
            ControlError::Solver(e) => write!(f, "{e}"),
            ControlError::NotAroMpc { controller } => {
                write!(f, "`{controller}` is not an aro-MPC controller")
            }
            ControlError::NoBoundedFactor {
                controller,
                set: None,
            } => write!(f, "aro-MPC controller `{controller}` has no uncertainty set"),
            ControlError::NoBoundedFactor {
                controller,
                set: Some(set),
            } => write!(
                f,
                "aro-MPC controller `{controller}` needs a bounded-factor set, and `{set}` is not one"
            ),
            ControlError::OnlineMpcSetup => f.write_str("the online MPC could not be set up"),
            ControlError::Integration { interval, error } => write!(
                f,
                "the plant's equations could not be integrated over interval {interval}: {error:?}"
            ),
            ControlError::NotEvaluated => f.write_str("a sweep point was not evaluated"),
            ControlError::NonFiniteLaw { value } => {
                write!(f, "a law holds a non-finite number ({value})")
            }
            ControlError::CaseClash { first, second } => write!(
                f,
                "controllers `{first}` and `{second}` differ only in case, so their C macros (`ARO_{}_*`) would clash; rename one",
                second.to_uppercase()
            ),
            ControlError::Figure(e) => f.write_str(e),
        }
    }
}

/// Two errors are equal when they say the same (the solver's reports they carry are not
/// compared).
impl PartialEq for ControlError {
    fn eq(&self, other: &ControlError) -> bool {
        self.to_string() == other.to_string()
    }
}

impl serde::Serialize for ControlError {
    /// As its message, which is what tables and JSON show.
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}
