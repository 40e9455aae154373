//! A splitter with any number of outlets, one fraction per outlet.

use super::{Evaluated, OpError, Params, Signature, UnitModel};
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::StreamState;

pub const SIGNATURE: Signature = Signature {
    many: &["products"],
    ..Signature::new(&["feed"], &["products"], &["fractions"], &[])
};

const FRACTIONS: usize = SIGNATURE.param("fractions");

/// A splitter with any number of outlets: `fractions[k]` of every component flow to outlet `k`
/// (one fraction per outlet, each in [0, 1], summing to 1).
pub struct MultiSplitter;

impl UnitModel for MultiSplitter {
    fn evaluate(&self, i: &[&StreamState], p: &Params, _: &Thermo) -> Result<Evaluated, OpError> {
        let feed = i[0];
        let fractions = p.list(FRACTIONS);
        if fractions.is_empty() {
            return Err(OpError::Param {
                name: "fractions".into(),
                reason: "is not set".into(),
            });
        }
        if let Some(f) = fractions.iter().find(|f| !(0.0..=1.0).contains(*f)) {
            return Err(OpError::Param {
                name: "fractions".into(),
                reason: format!("holds {f}, outside [0, 1]"),
            });
        }
        let sum: f64 = fractions.iter().sum();
        if (sum - 1.0).abs() > 1e-9 {
            return Err(OpError::Param {
                name: "fractions".into(),
                reason: format!("sum to {sum}, not 1"),
            });
        }
        // Every outlet but the last a share; the last the rest, so the balance is exact.
        let mut rest = feed.flows.clone();
        let mut outlets = Vec::new();
        for (k, f) in fractions.iter().enumerate() {
            let flows: Vec<f64> = if k + 1 == fractions.len() {
                rest.clone()
            } else {
                feed.flows.iter().map(|x| x * f).collect()
            };
            for (r, x) in rest.iter_mut().zip(&flows) {
                *r -= x;
            }
            outlets.push(StreamState {
                flows,
                ..feed.clone()
            });
        }
        Ok(Evaluated {
            outlets,
            results: vec![],
        })
    }
}
