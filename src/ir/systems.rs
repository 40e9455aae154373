//! Values and linear systems: dense matrices, bounds, signals and the units they are shown in,
//! linear discrete-time systems, uncertainty sets, and the controllers built on them.

use super::Id;
use crate::base::{ObjectiveKind, Span};
use crate::units::Dim;
use serde::Serialize;

/// A dense matrix, row-major. Vectors are columns (`n x 1`), scalars `1 x 1`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Matrix {
    pub rows: usize,
    pub cols: usize,
    pub data: Vec<f64>,
}

impl Matrix {
    pub fn scalar(v: f64) -> Matrix {
        Matrix {
            rows: 1,
            cols: 1,
            data: vec![v],
        }
    }
    pub fn filled(rows: usize, cols: usize, v: f64) -> Matrix {
        Matrix {
            rows,
            cols,
            data: vec![v; rows * cols],
        }
    }
    pub fn column(data: Vec<f64>) -> Matrix {
        Matrix {
            rows: data.len(),
            cols: 1,
            data,
        }
    }
    pub fn identity(n: usize) -> Matrix {
        let mut m = Matrix::filled(n, n, 0.0);
        for i in 0..n {
            m.data[i * n + i] = 1.0;
        }
        m
    }
    pub fn get(&self, r: usize, c: usize) -> f64 {
        self.data[r * self.cols + c]
    }
    pub fn is_scalar(&self) -> bool {
        self.rows == 1 && self.cols == 1
    }
    pub fn is_vector(&self) -> bool {
        self.cols == 1 || self.rows == 1
    }
    pub fn len(&self) -> usize {
        self.data.len()
    }
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }
    pub fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }
    /// The matrix product; the caller guarantees `self.cols == other.rows`.
    pub fn matmul(&self, other: &Matrix) -> Matrix {
        let mut out = Matrix::filled(self.rows, other.cols, 0.0);
        for i in 0..self.rows {
            for k in 0..self.cols {
                let x = self.get(i, k);
                if x == 0.0 {
                    continue;
                }
                for j in 0..other.cols {
                    out.data[i * other.cols + j] += x * other.get(k, j);
                }
            }
        }
        out
    }
}

/// A vector of `n` bounds; infinite where the model sets none (written `"inf"` and `"-inf"` in
/// JSON, which has no infinities).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Bounds {
    #[serde(serialize_with = "finite_or_word")]
    pub lower: Vec<f64>,
    #[serde(serialize_with = "finite_or_word")]
    pub upper: Vec<f64>,
}

fn finite_or_word<S: serde::Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    let mut seq = s.serialize_seq(Some(v.len()))?;
    for x in v {
        if x.is_finite() {
            seq.serialize_element(x)?;
        } else if *x > 0.0 {
            seq.serialize_element("inf")?;
        } else {
            seq.serialize_element("-inf")?;
        }
    }
    seq.end()
}

impl Bounds {
    pub fn free(n: usize) -> Bounds {
        Bounds {
            lower: vec![f64::NEG_INFINITY; n],
            upper: vec![f64::INFINITY; n],
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Signal {
    pub name: String,
    pub size: usize,
    /// The SI unit of the signal, written out (`m^3`), or `1`.
    pub unit: String,
    #[serde(skip)]
    pub dim: Dim,
    #[serde(skip)]
    pub span: Span,
    /// The unit the signal was declared in, for results (SI when it has none).
    #[serde(skip)]
    pub shown: Shown,
}

/// A unit to show values in: SI value = shown value * `scale` + `offset`.
#[derive(Clone, Debug, PartialEq)]
pub struct Shown {
    /// As declared (`m^3/h`, `degC`); empty for a value shown in SI.
    pub unit: String,
    pub scale: f64,
    pub offset: f64,
}

impl Default for Shown {
    fn default() -> Shown {
        Shown {
            unit: String::new(),
            scale: 1.0,
            offset: 0.0,
        }
    }
}

impl Shown {
    /// An SI value in this unit.
    pub fn of(&self, si: f64) -> f64 {
        (si - self.offset) / self.scale
    }
    /// A difference of SI values (a temperature difference) in this unit.
    pub fn of_difference(&self, si: f64) -> f64 {
        si / self.scale
    }
    /// The unit's name, or `si` when it shows SI values.
    pub fn name_or<'a>(&'a self, si: &'a str) -> &'a str {
        if self.unit.is_empty() {
            si
        } else {
            &self.unit
        }
    }
}

/// A linear discrete-time system x+ = A x + B u + D d.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct System {
    pub name: String,
    pub states: Signal,
    pub inputs: Signal,
    /// The disturbance or model-error signal that `D` multiplies.
    pub disturbances: Signal,
    pub a: Matrix,
    pub b: Matrix,
    pub d: Matrix,
    pub state_bounds: Bounds,
    pub input_bounds: Bounds,
    /// Sampling time in seconds, when the model gives one.
    pub sample_time: Option<f64>,
    #[serde(skip)]
    pub span: Span,
    /// Where each bound was written: per element, the lower and the upper bound's statement
    /// (empty for a derived system, whose bounds are the plant's).
    #[serde(skip)]
    pub bound_spans: BoundSpans,
}

/// The statements that set a system's bounds, per element `[lower, upper]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BoundSpans {
    pub state: Vec<[Option<Span>; 2]>,
    pub input: Vec<[Option<Span>; 2]>,
}

/// An uncertainty set over a vector of primitive uncertain parameters.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SetKind {
    /// lower <= xi <= upper
    Box {
        lower: Vec<f64>,
        upper: Vec<f64>,
    },
    /// ||xi - center||_1 <= radius
    Budget {
        center: Vec<f64>,
        radius: f64,
    },
    /// { center + shape u : ||u||_2 <= radius }
    Ellipsoid {
        center: Vec<f64>,
        shape: Matrix,
        radius: f64,
    },
    /// G xi <= h
    Polyhedron {
        g: Matrix,
        h: Vec<f64>,
    },
    /// The bounded-factor set of the thesis's eq. (6), one stage set per sampling interval.
    BoundedFactor(Box<BoundedFactor>),
    Intersection {
        parts: Vec<SetKind>,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BoundedFactor {
    pub factors: usize,
    pub beta: f64,
    pub phi0: Matrix,
    pub phi1: Matrix,
    pub x_nominal: Vec<f64>,
    pub x_lower: Vec<f64>,
    pub x_upper: Vec<f64>,
    pub e_lower: Vec<f64>,
    pub e_upper: Vec<f64>,
    /// Dimensions of the initial state (and `phi0`) and of the model error (and `phi1`); the
    /// factors themselves are dimensionless.
    #[serde(skip)]
    pub x_dim: Dim,
    #[serde(skip)]
    pub e_dim: Dim,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UncertaintySet {
    pub name: String,
    /// Dimension of the uncertain vector the set is over (for a bounded-factor set: factors per
    /// stage).
    pub dim: usize,
    /// The SI unit of the uncertain parameters (`1` for factors).
    pub unit: String,
    #[serde(skip)]
    pub quantity: Dim,
    pub set: SetKind,
    #[serde(skip)]
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// Explicit MPC by adjustable robust optimisation.
    AroMpc,
    /// Nominal online MPC, eqs. (1a)-(1f).
    Mpc,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Controller {
    pub name: String,
    pub kind: ControllerKind,
    pub system: Id<System>,
    pub uncertainty: Option<Id<UncertaintySet>>,
    pub control_horizon: usize,
    pub prediction_horizon: usize,
    pub q: Vec<f64>,
    pub w: Vec<f64>,
    pub r: Vec<f64>,
    pub objective: ObjectiveKind,
    #[serde(skip)]
    pub span: Span,
}
