//! What defines a robust counterpart, as a value with derived `Hash`, `Eq` and `Ord`: the key of
//! the closed-loop law cache and of a horizon sweep's chains.
//!
//! Every field that enters [`super::aro_mpc::AroMpc::build`] is taken apart by an exhaustive
//! destructuring, so that a field added to the controller, its system or its set does not
//! compile until it is either part of the key or said not to matter here. Numbers are kept by
//! their bits: two counterparts share laws only when every number is the same, bit for bit.

use crate::base::{ObjectiveKind, Span};
use crate::ir::{
    BoundedFactor, Bounds, Controller, ControllerKind, Matrix, Name, Shown, Signal, System,
};
use crate::robust::Dualisation;
use crate::units::Dim;

use super::aro_mpc::Slopes;

/// A list of numbers by their bits.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
struct Bits(Vec<u64>);

impl Bits {
    fn of(v: &[f64]) -> Bits {
        Bits(v.iter().map(|x| x.to_bits()).collect())
    }
}

/// A dense matrix: its shape and its entries' bits.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
struct MatrixKey {
    rows: usize,
    cols: usize,
    data: Bits,
}

impl MatrixKey {
    fn of(m: &Matrix) -> MatrixKey {
        let Matrix { rows, cols, data } = m;
        MatrixKey {
            rows: *rows,
            cols: *cols,
            data: Bits::of(data),
        }
    }
}

/// A signal of a system: its name, size and units (they name rows in messages) and where it
/// was declared.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
struct SignalKey {
    name: String,
    size: usize,
    unit: String,
    dim: Dim,
    span: Span,
    shown_unit: String,
    shown_scale: u64,
    shown_offset: u64,
}

impl SignalKey {
    fn of(s: &Signal) -> SignalKey {
        let Signal {
            name,
            size,
            unit,
            dim,
            span,
            shown,
        } = s;
        let Shown {
            unit: shown_unit,
            scale,
            offset,
        } = shown;
        SignalKey {
            name: name.clone(),
            size: *size,
            unit: unit.clone(),
            dim: *dim,
            span: *span,
            shown_unit: shown_unit.clone(),
            shown_scale: scale.to_bits(),
            shown_offset: offset.to_bits(),
        }
    }
}

/// A system with its name and where it was written left out (a system copied under another
/// name meets the same counterparts).
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
struct SystemKey {
    states: SignalKey,
    inputs: SignalKey,
    disturbances: SignalKey,
    a: MatrixKey,
    b: MatrixKey,
    d: MatrixKey,
    state_bounds: [Bits; 2],
    input_bounds: [Bits; 2],
    sample_time: Option<u64>,
}

fn bounds(b: &Bounds) -> [Bits; 2] {
    let Bounds { lower, upper } = b;
    [Bits::of(lower), Bits::of(upper)]
}

impl SystemKey {
    fn of(s: &System) -> SystemKey {
        let System {
            name: _,
            states,
            inputs,
            disturbances,
            a,
            b,
            d,
            state_bounds,
            input_bounds,
            sample_time,
            span: _,
            bound_spans: _,
        } = s;
        SystemKey {
            states: SignalKey::of(states),
            inputs: SignalKey::of(inputs),
            disturbances: SignalKey::of(disturbances),
            a: MatrixKey::of(a),
            b: MatrixKey::of(b),
            d: MatrixKey::of(d),
            state_bounds: bounds(state_bounds),
            input_bounds: bounds(input_bounds),
            sample_time: sample_time.map(f64::to_bits),
        }
    }
}

/// A controller's settings, its name and where it was written left out.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
struct ControllerKey {
    kind: ControllerKind,
    system: Name,
    uncertainty: Option<Name>,
    control_horizon: usize,
    prediction_horizon: usize,
    q: Bits,
    w: Bits,
    r: Bits,
    objective: ObjectiveKind,
}

impl ControllerKey {
    fn of(c: &Controller) -> ControllerKey {
        let Controller {
            name: _,
            kind,
            system,
            uncertainty,
            control_horizon,
            prediction_horizon,
            q,
            w,
            r,
            objective,
            span: _,
        } = c;
        ControllerKey {
            kind: kind.clone(),
            system: system.name,
            uncertainty: uncertainty.map(|u| u.name),
            control_horizon: *control_horizon,
            prediction_horizon: *prediction_horizon,
            q: Bits::of(q),
            w: Bits::of(w),
            r: Bits::of(r),
            objective: *objective,
        }
    }
}

/// A bounded-factor set.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
struct FactorKey {
    factors: usize,
    beta: u64,
    phi0: MatrixKey,
    phi1: MatrixKey,
    x_nominal: Bits,
    x_lower: Bits,
    x_upper: Bits,
    e_lower: Bits,
    e_upper: Bits,
    x_dim: Dim,
    e_dim: Dim,
}

impl FactorKey {
    fn of(f: &BoundedFactor) -> FactorKey {
        let BoundedFactor {
            factors,
            beta,
            phi0,
            phi1,
            x_nominal,
            x_lower,
            x_upper,
            e_lower,
            e_upper,
            x_dim,
            e_dim,
        } = f;
        FactorKey {
            factors: *factors,
            beta: beta.to_bits(),
            phi0: MatrixKey::of(phi0),
            phi1: MatrixKey::of(phi1),
            x_nominal: Bits::of(x_nominal),
            x_lower: Bits::of(x_lower),
            x_upper: Bits::of(x_upper),
            e_lower: Bits::of(e_lower),
            e_upper: Bits::of(e_upper),
            x_dim: *x_dim,
            e_dim: *e_dim,
        }
    }
}

/// What defines a counterpart: the controller, its system, its set, the nominal state it is
/// built around, the dualisation and which slopes the run needs.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct CounterpartKey {
    controller: ControllerKey,
    system: SystemKey,
    factor: FactorKey,
    x_nominal: Bits,
    mode: Dualisation,
    slopes: Slopes,
}

impl CounterpartKey {
    /// The key of the counterpart of `ctl` on `sys` and `bf` around `x_nom`.
    pub fn new(
        sys: &System,
        ctl: &Controller,
        bf: &BoundedFactor,
        x_nom: &[f64],
        mode: Dualisation,
        slopes: Slopes,
    ) -> CounterpartKey {
        CounterpartKey {
            controller: ControllerKey::of(ctl),
            system: SystemKey::of(sys),
            factor: FactorKey::of(bf),
            x_nominal: Bits::of(x_nom),
            mode,
            slopes,
        }
    }

    /// The same key with the horizons left out: what the counterparts of one controller at
    /// every horizon share.
    pub fn without_horizons(&self) -> CounterpartKey {
        let mut k = self.clone();
        k.controller.control_horizon = 0;
        k.controller.prediction_horizon = 0;
        k
    }
}
