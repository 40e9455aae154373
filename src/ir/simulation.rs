//! Plants (linear or ODE), scenarios, and the closed-loop simulations that run them.

use super::{Bounds, Controller, Expr, Id, Matrix, Signal, System};
use crate::base::Span;
use crate::units::Dim;
use serde::Serialize;

// ------------------------------------------------------------------------------------------
// Plants, scenarios, simulations

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PlantKind {
    /// x+ = A x + B u + D d with the plant's own D and disturbance bounds.
    Linear {
        system: Id<System>,
        d: Matrix,
        disturbance: Bounds,
        /// The dimension of the disturbance: the system's disturbance's with the system's `D`,
        /// the states' with a dimensionless `D` of the plant's own.
        #[serde(skip)]
        disturbance_dim: Dim,
    },
    /// dx/dt = f(x, u, d), integrated between samples.
    Ode(OdePlant),
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OdePlant {
    pub states: Vec<Signal>,
    pub inputs: Vec<Signal>,
    pub disturbances: Vec<Signal>,
    pub params: Vec<(String, f64)>,
    /// Initial state (SI).
    pub initial: Vec<f64>,
    pub state_bounds: Bounds,
    pub input_bounds: Bounds,
    pub disturbance_bounds: Bounds,
    /// One right-hand side per state, in SI per second. `Var { var }` is a slot: states, then
    /// inputs, then disturbances, then parameters.
    pub derivatives: Vec<Expr>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Plant {
    pub name: String,
    pub plant: PlantKind,
    #[serde(skip)]
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ScenarioKind {
    /// Every disturbance at its nominal (zero) value.
    Nominal,
    Constant {
        value: Vec<f64>,
    },
    /// Switches between the lower and upper disturbance bound every `period` intervals.
    Switching {
        period: usize,
    },
    /// `count` sequences drawn uniformly from the disturbance bounds, with initial states drawn
    /// from the initial-state set.
    Random {
        count: usize,
        seed: u64,
    },
    /// Set-point changes: `values[k]` from interval `times[k]` on.
    Setpoints {
        times: Vec<usize>,
        values: Matrix,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scenario {
    pub name: String,
    pub scenario: ScenarioKind,
    /// The unit of a constant disturbance or of the set-points (dimensionless otherwise).
    #[serde(skip)]
    pub dim: Dim,
    #[serde(skip)]
    pub span: Span,
}

/// What a simulation runs.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SimulationKind {
    /// Every controller on every scenario.
    ClosedLoop,
    /// Every controller on the scenario once per control horizon (with P = M).
    HorizonSweep { horizons: Vec<usize> },
}

/// The plant's state, input and disturbance (SI) at which the controllers' linear model was
/// obtained: controller state = plant state - `state`, plant input = controller input + `input`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OperatingPoint {
    pub state: Vec<f64>,
    pub input: Vec<f64>,
    pub disturbance: Vec<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Simulation {
    pub name: String,
    pub kind: SimulationKind,
    pub controllers: Vec<Id<Controller>>,
    pub plant: Id<Plant>,
    pub steps: usize,
    pub scenarios: Vec<Id<Scenario>>,
    /// The plant's operating point, when the controllers work in deviation variables from it.
    pub operating_point: Option<OperatingPoint>,
    #[serde(skip)]
    pub span: Span,
}
