//! Constant values and their arithmetic, with shapes and dimensions. Span-free: errors are
//! [`OpError`]s that the evaluator places.

use crate::error::{codes, OpError};
use crate::ir::Matrix;
use crate::syntax::ast::{BinOp, DeclKind};
use crate::units::{Dim, Ratio};

/// A numeric matrix with a dimension, in SI. `absolute` marks an absolute temperature.
#[derive(Clone, Debug, PartialEq)]
pub struct Num {
    pub m: Matrix,
    pub dim: Dim,
    pub absolute: bool,
}

impl Num {
    pub fn scalar(v: f64) -> Num {
        Num {
            m: Matrix::scalar(v),
            dim: Dim::NONE,
            absolute: false,
        }
    }
    pub fn plain(m: Matrix) -> Num {
        Num {
            m,
            dim: Dim::NONE,
            absolute: false,
        }
    }
    pub fn shape_str(&self) -> String {
        shape_str(self.m.rows, self.m.cols)
    }
}

pub use crate::base::fmt::fmt_number as fmt_num;

pub fn shape_str(rows: usize, cols: usize) -> String {
    if rows == 1 && cols == 1 {
        "a scalar".into()
    } else if cols == 1 {
        format!("a vector of {rows}")
    } else {
        format!("{rows} x {cols}")
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Num(Num),
    Bool(bool),
    Str(String),
    /// `lo..hi`, inclusive.
    Range(i64, i64),
    /// `centre +- half`
    Interval(Num, Num),
    Record(Vec<(String, Value)>),
    List(Vec<Value>),
    /// A reference to a declared item.
    Ref(DeclKind, String),
}

impl Value {
    pub fn describe(&self) -> String {
        match self {
            Value::Num(n) => format!("{} in {}", n.shape_str(), n.dim),
            Value::Bool(_) => "a boolean".into(),
            Value::Str(_) => "a string".into(),
            Value::Range(..) => "a range".into(),
            Value::Interval(..) => "an interval `c +- h`".into(),
            Value::Record(_) => "a record `{...}`".into(),
            Value::List(_) => "a list".into(),
            Value::Ref(k, n) => format!("the {} `{n}`", k.word()),
        }
    }
}

fn dim_err(what: &str, a: &Dim, b: &Dim) -> OpError {
    OpError::new(
        codes::DIMENSION,
        format!("cannot {what} quantities in {a} and {b}"),
        format!("{a} and {b}"),
    )
}

/// Combines the absolute-temperature flags of an addition or subtraction.
pub fn temperature_sum(op: BinOp, a: bool, b: bool) -> Result<bool, OpError> {
    match (op, a, b) {
        (BinOp::Add, true, true) => Err(OpError::new(
            codes::TEMPERATURE,
            "cannot add two absolute temperatures",
            "both sides are absolute temperatures",
        )
        .help("write one side as a difference, e.g. `10 delta_K`")),
        (BinOp::Sub, false, true) => Err(OpError::new(
            codes::TEMPERATURE,
            "cannot subtract an absolute temperature from a temperature difference",
            "a difference minus an absolute temperature",
        )),
        (BinOp::Sub, true, true) => Ok(false),
        (_, a, b) => Ok(a || b),
    }
}

/// Shape of an element-wise result, broadcasting scalars.
pub fn broadcast(
    a: (usize, usize),
    b: (usize, usize),
    op: &str,
) -> Result<(usize, usize), OpError> {
    if a == b || b == (1, 1) {
        Ok(a)
    } else if a == (1, 1) {
        Ok(b)
    } else {
        Err(OpError::new(
            codes::SHAPE,
            format!(
                "cannot {op} {} and {}",
                shape_str(a.0, a.1),
                shape_str(b.0, b.1)
            ),
            format!("{} and {}", shape_str(a.0, a.1), shape_str(b.0, b.1)),
        ))
    }
}

/// Shape of `a * b`: scaling when one is a scalar, else the matrix product.
pub fn product_shape(a: (usize, usize), b: (usize, usize)) -> Result<(usize, usize), OpError> {
    if a == (1, 1) {
        Ok(b)
    } else if b == (1, 1) {
        Ok(a)
    } else if a.1 == b.0 {
        Ok((a.0, b.1))
    } else {
        Err(OpError::new(
            codes::SHAPE,
            format!("cannot multiply {} x {} by {} x {}", a.0, a.1, b.0, b.1),
            format!("{} columns on the left, {} rows on the right", a.1, b.0),
        )
        .help("`*` is the matrix product; use `.*` for element-wise products"))
    }
}

/// Dimension of `base ^ e`.
pub fn pow_dim(dim: &Dim, e: f64) -> Result<Dim, OpError> {
    if dim.is_none() {
        return Ok(Dim::NONE);
    }
    let r = Ratio::from_f64(e).ok_or_else(|| {
        OpError::new(
            codes::EXPONENT,
            format!("a quantity in {dim} cannot be raised to the power {e}"),
            "the exponent of a dimensioned quantity must be a simple fraction",
        )
    })?;
    Ok(dim.pow(r))
}

fn zip(a: &Matrix, b: &Matrix, shape: (usize, usize), f: impl Fn(f64, f64) -> f64) -> Matrix {
    let at = |m: &Matrix, i: usize| if m.is_scalar() { m.data[0] } else { m.data[i] };
    Matrix {
        rows: shape.0,
        cols: shape.1,
        data: (0..shape.0 * shape.1)
            .map(|i| f(at(a, i), at(b, i)))
            .collect(),
    }
}

pub fn transpose(a: &Matrix) -> Matrix {
    let mut out = Matrix::filled(a.cols, a.rows, 0.0);
    for i in 0..a.rows {
        for j in 0..a.cols {
            out.data[j * a.rows + i] = a.get(i, j);
        }
    }
    out
}

/// Arithmetic on two constant numbers.
pub fn binary(op: BinOp, a: &Num, b: &Num) -> Result<Num, OpError> {
    match op {
        BinOp::Add | BinOp::Sub => {
            if a.dim != b.dim {
                return Err(dim_err(
                    if op == BinOp::Add { "add" } else { "subtract" },
                    &a.dim,
                    &b.dim,
                ));
            }
            let absolute = temperature_sum(op, a.absolute, b.absolute)?;
            let shape = broadcast(
                a.m.shape(),
                b.m.shape(),
                if op == BinOp::Add { "add" } else { "subtract" },
            )?;
            let m = if op == BinOp::Add {
                zip(&a.m, &b.m, shape, |x, y| x + y)
            } else {
                zip(&a.m, &b.m, shape, |x, y| x - y)
            };
            Ok(Num {
                m,
                dim: a.dim,
                absolute,
            })
        }
        BinOp::Mul => {
            let shape = product_shape(a.m.shape(), b.m.shape())?;
            let m = if a.m.is_scalar() || b.m.is_scalar() {
                zip(&a.m, &b.m, shape, |x, y| x * y)
            } else {
                a.m.matmul(&b.m)
            };
            Ok(Num {
                m,
                dim: a.dim.mul(&b.dim),
                absolute: false,
            })
        }
        BinOp::ElemMul | BinOp::ElemDiv => {
            let shape = broadcast(a.m.shape(), b.m.shape(), "combine element-wise")?;
            let (m, dim) = if op == BinOp::ElemMul {
                (zip(&a.m, &b.m, shape, |x, y| x * y), a.dim.mul(&b.dim))
            } else {
                (zip(&a.m, &b.m, shape, |x, y| x / y), a.dim.div(&b.dim))
            };
            Ok(Num {
                m,
                dim,
                absolute: false,
            })
        }
        BinOp::Div => {
            if !b.m.is_scalar() {
                return Err(OpError::new(
                    codes::SHAPE,
                    format!("cannot divide by {}", b.shape_str()),
                    "the divisor must be a scalar",
                )
                .help("use `./` to divide element by element"));
            }
            let shape = a.m.shape();
            Ok(Num {
                m: zip(&a.m, &b.m, shape, |x, y| x / y),
                dim: a.dim.div(&b.dim),
                absolute: false,
            })
        }
        BinOp::Pow => {
            if !b.dim.is_none() || !b.m.is_scalar() {
                return Err(OpError::new(
                    codes::EXPONENT,
                    "an exponent must be a dimensionless scalar",
                    format!("found {} in {}", b.shape_str(), b.dim),
                ));
            }
            if !a.m.is_scalar() {
                return Err(OpError::new(
                    codes::SHAPE,
                    format!("cannot raise {} to a power", a.shape_str()),
                    "`^` takes a scalar base",
                ));
            }
            let e = b.m.data[0];
            let dim = pow_dim(&a.dim, e)?;
            Ok(Num {
                m: Matrix::scalar(a.m.data[0].powf(e)),
                dim,
                absolute: false,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(v: f64, dim: Dim, absolute: bool) -> Num {
        Num {
            m: Matrix::scalar(v),
            dim,
            absolute,
        }
    }

    #[test]
    fn temperatures_follow_affine_rules() {
        let k = Dim::base(3);
        let t1 = q(300.0, k, true);
        let t2 = q(350.0, k, true);
        let dt = q(10.0, k, false);
        assert!(binary(BinOp::Add, &t1, &t2).is_err());
        let diff = binary(BinOp::Sub, &t2, &t1).unwrap();
        assert!(!diff.absolute);
        assert_eq!(diff.m.data[0], 50.0);
        let warmer = binary(BinOp::Add, &t1, &dt).unwrap();
        assert!(warmer.absolute);
        assert!(binary(BinOp::Sub, &dt, &t1).is_err());
    }

    #[test]
    fn matrix_product_checks_inner_sizes() {
        let a = Num::plain(Matrix {
            rows: 2,
            cols: 2,
            data: vec![1.0, 2.0, 3.0, 4.0],
        });
        let x = Num::plain(Matrix::column(vec![1.0, 1.0]));
        let y = binary(BinOp::Mul, &a, &x).unwrap();
        assert_eq!(y.m.data, vec![3.0, 7.0]);
        let bad = Num::plain(Matrix::column(vec![1.0, 1.0, 1.0]));
        let e = binary(BinOp::Mul, &a, &bad).unwrap_err();
        assert!(e.message.contains("2 x 2 by 3 x 1"), "{}", e.message);
    }

    #[test]
    fn fractional_powers_keep_dimensions_exact() {
        let v = q(4.0, Dim::base(0).pow(Ratio::int(3)), false);
        let r = binary(BinOp::Pow, &v, &Num::scalar(0.5)).unwrap();
        assert_eq!(r.m.data[0], 2.0);
        assert_eq!(r.dim, Dim::base(0).pow(Ratio::new(3, 2)));
        assert!(binary(BinOp::Pow, &v, &Num::scalar(std::f64::consts::PI)).is_err());
    }
}
