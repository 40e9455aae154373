//! A splitter: a fraction of every component flow (or a flow) to outlet `a`, the rest to `b`.

use super::{Evaluated, OpError, Params, Signature, UnitModel};
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::StreamState;

pub const SIGNATURE: Signature = Signature {
    one_of: &[&["fraction_a", "flow_a"]],
    ..Signature::new(
        &["feed"],
        &["a", "b"],
        &["fraction_a", "flow_a"],
        // `shortfall`: what outlet `a` was asked for beyond the feed (mol/s); a converged
        // flowsheet with one is an error.
        &["fraction_a", "shortfall"],
    )
};

const FRACTION_A: usize = SIGNATURE.param("fraction_a");
pub const FLOW_A: usize = SIGNATURE.param("flow_a");
pub const SHORTFALL: usize = SIGNATURE.result("shortfall");

/// The splitter's mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SplitSpec {
    /// The fraction of the feed to `a`.
    Fraction(f64),
    /// The molar flow to `a`, mol/s.
    Flow(f64),
}

/// A splitter: `fraction_a` of every component flow to outlet `a`, the rest to `b`.
pub struct Splitter;

impl UnitModel for Splitter {
    fn evaluate(&self, i: &[&StreamState], p: &Params, _: &Thermo) -> Result<Evaluated, OpError> {
        let feed = i[0];
        let mut shortfall = 0.0;
        let spec = match (p.get(FRACTION_A), p.get(FLOW_A)) {
            (Some(f), _) => SplitSpec::Fraction(f),
            (None, Some(q)) => SplitSpec::Flow(q),
            (None, None) => {
                return Err(OpError::Param {
                    name: "fraction_a".into(),
                    reason: "or `flow_a` must be given".into(),
                })
            }
        };
        let f = match spec {
            SplitSpec::Fraction(f) => {
                if !(0.0..=1.0).contains(&f) {
                    return Err(OpError::Param {
                        name: "fraction_a".into(),
                        reason: format!("is {f}, outside [0, 1]"),
                    });
                }
                f
            }
            SplitSpec::Flow(q) => {
                let total = feed.total();
                if q.is_nan() || q < 0.0 {
                    return Err(OpError::Param {
                        name: "flow_a".into(),
                        reason: format!("({q} mol/s) is negative"),
                    });
                }
                // More than the feed goes all to `a`; the shortfall is reported, and a
                // converged flowsheet with one is an error (inside a loop an early pass may
                // see less feed than the answer has).
                shortfall = (q - total).max(0.0);
                if total > 0.0 {
                    (q / total).min(1.0)
                } else {
                    0.0
                }
            }
        };
        let a: Vec<f64> = feed.flows.iter().map(|x| x * f).collect();
        let b: Vec<f64> = feed.flows.iter().zip(&a).map(|(x, y)| x - y).collect();
        Ok(Evaluated {
            outlets: vec![
                StreamState {
                    flows: a,
                    ..feed.clone()
                },
                StreamState {
                    flows: b,
                    ..feed.clone()
                },
            ],
            // In the order of the signature's results.
            results: vec![f, shortfall],
        })
    }
}
