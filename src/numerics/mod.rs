//! Dense linear algebra for the backends' small systems: LU solves with a condition number,
//! least squares by Householder QR (by the SVD, to the minimum-norm solution, where the
//! columns are dependent) and numerical rank, the last two on nalgebra. The fixed-point
//! accelerators the flowsheet solver uses are in [`fixed_point`].
//!
//! nalgebra rather than faer: every matrix here is small (a design spec's Jacobian, a tear
//! set's, a unit's residual equations, a bounded-factor map of a few states), where faer's
//! blocked, parallel kernels buy nothing, and nalgebra's dense decompositions (LU, QR, SVD)
//! are a stable, well-tested API.
//!
//! Matrices come in as rows (`&[Vec<f64>]`) or row-major data, as the callers hold them.

pub mod fixed_point;

use nalgebra::{DMatrix, DVector};

/// Why a dense solve has no answer.
#[derive(Clone, Debug, PartialEq)]
pub enum NumericsError {
    /// The matrix is singular: a zero pivot, or entries that are not finite.
    Singular,
    /// The shapes of a matrix and a right-hand side do not agree.
    Shape {
        rows: usize,
        cols: usize,
        rhs: usize,
    },
}

impl std::fmt::Display for NumericsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NumericsError::Singular => f.write_str("the matrix is singular"),
            NumericsError::Shape { rows, cols, rhs } => write!(
                f,
                "a {rows} x {cols} matrix cannot be solved with a right-hand side of {rhs}"
            ),
        }
    }
}

/// An LU factorisation with partial pivoting of a square matrix that is not singular.
///
/// Written out rather than taken from nalgebra: nalgebra's LU orders its floating-point
/// operations differently, and a design spec's Newton step that differs in the last bit moves
/// a pattern search over Monte-Carlo objectives onto another sequence of polls (seen on the
/// acid plant's studies). The elimination below is the one the flowsheet solver has always
/// used, bit for bit; the tests check it against nalgebra's.
pub struct Lu {
    /// The rows of `U` on and above the diagonal and of `L` (without its unit diagonal) below.
    a: Vec<Vec<f64>>,
    /// Row `k` of the factors is row `perm[k]` of the matrix.
    perm: Vec<usize>,
    /// The 1-norm of the matrix, for its condition number.
    norm1: f64,
}

impl Lu {
    /// Factors the square matrix given by its rows; `Singular` when a pivot is zero or an
    /// entry is not finite.
    pub fn new(a: &[Vec<f64>]) -> Result<Lu, NumericsError> {
        let n = a.len();
        if a.iter().any(|r| r.len() != n) {
            let cols = a.iter().map(Vec::len).max().unwrap_or(0);
            return Err(NumericsError::Shape {
                rows: n,
                cols,
                rhs: n,
            });
        }
        if a.iter().flatten().any(|v| !v.is_finite()) {
            return Err(NumericsError::Singular);
        }
        let norm1 = (0..n)
            .map(|j| a.iter().map(|r| r[j].abs()).sum::<f64>())
            .fold(0.0, f64::max);
        let mut a = a.to_vec();
        let mut perm: Vec<usize> = (0..n).collect();
        for k in 0..n {
            let p = (k..n)
                .max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))
                .unwrap_or(k);
            if a[p][k].abs() < 1e-300 {
                return Err(NumericsError::Singular);
            }
            a.swap(k, p);
            perm.swap(k, p);
            for i in k + 1..n {
                let f = a[i][k] / a[k][k];
                for j in k + 1..n {
                    a[i][j] -= f * a[k][j];
                }
                a[i][k] = f;
            }
        }
        Ok(Lu { a, perm, norm1 })
    }

    /// `x` with `A x = b`.
    pub fn solve(&self, b: &[f64]) -> Result<Vec<f64>, NumericsError> {
        let n = self.a.len();
        if b.len() != n {
            return Err(NumericsError::Shape {
                rows: n,
                cols: n,
                rhs: b.len(),
            });
        }
        let mut y: Vec<f64> = self.perm.iter().map(|&r| b[r]).collect();
        for i in 0..n {
            for k in 0..i {
                y[i] -= self.a[i][k] * y[k];
            }
        }
        let mut x = vec![0.0; n];
        for k in (0..n).rev() {
            let s: f64 = (k + 1..n).map(|j| self.a[k][j] * x[j]).sum();
            x[k] = (y[k] - s) / self.a[k][k];
        }
        Ok(x)
    }

    /// The inverse, by rows.
    pub fn inverse(&self) -> Vec<Vec<f64>> {
        let n = self.a.len();
        let mut inv = vec![vec![0.0; n]; n];
        for j in 0..n {
            let mut e = vec![0.0; n];
            e[j] = 1.0;
            let col = self.solve(&e).expect("the shapes agree");
            for i in 0..n {
                inv[i][j] = col[i];
            }
        }
        inv
    }

    /// The reciprocal condition number in the 1-norm, 1 / (||A||_1 ||A^-1||_1): 1 for an
    /// orthogonal matrix, near machine epsilon for one that is numerically singular. Computed
    /// from the inverse, which costs a solve per column.
    pub fn rcond(&self) -> f64 {
        let n = self.a.len();
        let inv = self.inverse();
        let inv1 = (0..n)
            .map(|j| inv.iter().map(|r| r[j].abs()).sum::<f64>())
            .fold(0.0, f64::max);
        if self.norm1 == 0.0 || inv1 == 0.0 || !inv1.is_finite() {
            0.0
        } else {
            1.0 / (self.norm1 * inv1)
        }
    }
}

/// Solves the square system `a x = b` (`a` by rows) by LU with partial pivoting.
pub fn solve(a: &[Vec<f64>], b: &[f64]) -> Result<Vec<f64>, NumericsError> {
    Lu::new(a)?.solve(b)
}

/// Columns whose QR diagonal is below this fraction of the largest are dependent.
const RANK_TOL: f64 = 1e-12;

/// The least-squares solution of `min ||M x - b||` with `M` given row-major (`rows` x
/// `cols`): by Householder QR when the columns are independent, otherwise the minimum-norm
/// solution by the SVD (the pseudo-inverse's), so a dependent column gets no arbitrary share.
pub fn lstsq(rows: usize, cols: usize, data: &[f64], b: &[f64]) -> Result<Vec<f64>, NumericsError> {
    if data.len() != rows * cols || b.len() != rows {
        return Err(NumericsError::Shape {
            rows,
            cols,
            rhs: b.len(),
        });
    }
    if cols == 0 {
        return Ok(vec![]);
    }
    if data.iter().any(|v| !v.is_finite()) {
        return Err(NumericsError::Singular);
    }
    let m = DMatrix::from_row_slice(rows, cols, data);
    let rhs = DVector::from_column_slice(b);
    if rows >= cols {
        let qr = m.clone().qr();
        let r = qr.r();
        let big = (0..cols).map(|k| r[(k, k)].abs()).fold(0.0, f64::max);
        if big.is_finite() && big > 0.0 && (0..cols).all(|k| r[(k, k)].abs() > RANK_TOL * big) {
            let mut qtb = rhs.clone();
            qr.q_tr_mul(&mut qtb);
            let top = qtb.rows(0, cols).into_owned();
            if let Some(x) = r.solve_upper_triangular(&top) {
                return Ok(x.iter().copied().collect());
            }
        }
    }
    // Bounded iterations: the SVD of finite data converges long before.
    let svd = nalgebra::SVD::try_new(m, true, true, f64::EPSILON, 10_000)
        .ok_or(NumericsError::Singular)?;
    let big = svd.singular_values.iter().copied().fold(0.0, f64::max);
    let x = svd
        .solve(&rhs, RANK_TOL * big.max(f64::MIN_POSITIVE))
        .map_err(|_| NumericsError::Singular)?;
    Ok(x.iter().copied().collect())
}

/// The numerical rank of `M` (row-major, `rows` x `cols`): singular values above `rtol` of the
/// largest.
pub fn rank(rows: usize, cols: usize, data: &[f64], rtol: f64) -> usize {
    if rows == 0 || cols == 0 || data.len() != rows * cols {
        return 0;
    }
    if data.iter().any(|v| !v.is_finite()) {
        return 0;
    }
    let Some(svd) = nalgebra::SVD::try_new(
        DMatrix::from_row_slice(rows, cols, data),
        false,
        false,
        f64::EPSILON,
        10_000,
    ) else {
        return 0;
    };
    let s = svd.singular_values;
    let big = s.iter().copied().fold(0.0, f64::max);
    if big <= 0.0 {
        return 0;
    }
    s.iter().filter(|v| **v > rtol * big).count()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn from_rows(a: &[Vec<f64>]) -> DMatrix<f64> {
        let n = a.len();
        let m = a.first().map_or(0, Vec::len);
        DMatrix::from_fn(n, m, |i, j| a[i][j])
    }

    #[test]
    fn lu_solves_and_reports_the_condition_of_a_hilbert_matrix() {
        // The 4 x 4 Hilbert matrix: 1-norm condition number 28375 (Higham, Accuracy and
        // Stability of Numerical Algorithms, table 28.1).
        let h: Vec<Vec<f64>> = (0..4)
            .map(|i| (0..4).map(|j| 1.0 / (i + j + 1) as f64).collect())
            .collect();
        let lu = Lu::new(&h).unwrap();
        let x = lu.solve(&[1.0, 0.0, 0.0, 0.0]).unwrap();
        // The first column of the exact inverse: 16, -120, 240, -140.
        for (a, b) in x.iter().zip([16.0, -120.0, 240.0, -140.0]) {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
        let kappa = 1.0 / lu.rcond();
        assert!((kappa - 28375.0).abs() < 1e-6 * 28375.0, "{kappa}");
    }

    #[test]
    fn lu_agrees_with_nalgebra_on_random_systems() {
        // A fixed linear congruential stream, so the test is the same everywhere.
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for n in [1, 2, 5, 12, 30] {
            let a: Vec<Vec<f64>> = (0..n).map(|_| (0..n).map(|_| next()).collect()).collect();
            let b: Vec<f64> = (0..n).map(|_| next()).collect();
            let x = solve(&a, &b).unwrap();
            let m = from_rows(&a);
            let y = m.lu().solve(&DVector::from_column_slice(&b)).unwrap();
            let scale = y.iter().fold(1.0f64, |s, v| s.max(v.abs()));
            for (u, v) in x.iter().zip(y.iter()) {
                assert!((u - v).abs() < 1e-10 * scale, "n = {n}: {u} vs {v}");
            }
            // And the residual is small.
            for i in 0..n {
                let r: f64 = (0..n).map(|j| a[i][j] * x[j]).sum::<f64>() - b[i];
                assert!(r.abs() < 1e-12 * scale, "n = {n}: residual {r}");
            }
        }
    }

    #[test]
    fn a_singular_matrix_is_an_error_not_a_number() {
        let a = vec![vec![1.0, 2.0], vec![2.0, 4.0]];
        assert_eq!(solve(&a, &[1.0, 2.0]), Err(NumericsError::Singular));
        let nan = vec![vec![f64::NAN, 0.0], vec![0.0, 1.0]];
        assert_eq!(solve(&nan, &[1.0, 2.0]), Err(NumericsError::Singular));
        assert!(matches!(
            solve(&[vec![1.0, 0.0], vec![0.0, 1.0]], &[1.0]),
            Err(NumericsError::Shape { rhs: 1, .. })
        ));
    }

    #[test]
    fn least_squares_fits_a_line_as_the_normal_equations_do() {
        // y = 1 + 2 t sampled with residuals that sum to zero against both columns.
        let t = [0.0, 1.0, 2.0, 3.0];
        let data: Vec<f64> = t.iter().flat_map(|&t| [1.0, t]).collect();
        let y = [1.1, 2.9, 5.1, 6.9];
        let x = lstsq(4, 2, &data, &y).unwrap();
        // Closed form: slope = cov(t, y) / var(t), intercept = mean(y) - slope mean(t).
        let (mt, my) = (1.5, 4.0);
        let slope: f64 = t
            .iter()
            .zip(&y)
            .map(|(a, b)| (a - mt) * (b - my))
            .sum::<f64>()
            / t.iter().map(|a| (a - mt) * (a - mt)).sum::<f64>();
        assert!((x[1] - slope).abs() < 1e-13);
        assert!((x[0] - (my - slope * mt)).abs() < 1e-13);
    }

    #[test]
    fn least_squares_with_dependent_columns_is_the_minimum_norm_solution() {
        // Two equal columns: every x with x0 + x1 = 2 fits exactly; the pseudo-inverse gives
        // the one of least norm, (1, 1), where the normal equations gave (2, 0).
        let data = [1.0, 1.0, 1.0, 1.0];
        let x = lstsq(2, 2, &data, &[2.0, 2.0]).unwrap();
        assert!(
            (x[0] - 1.0).abs() < 1e-12 && (x[1] - 1.0).abs() < 1e-12,
            "{x:?}"
        );
    }

    #[test]
    fn rank_counts_independent_columns() {
        assert_eq!(rank(3, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0], 1e-12), 2);
        assert_eq!(rank(3, 2, &[1.0, 2.0, 2.0, 4.0, 3.0, 6.0], 1e-12), 1);
        assert_eq!(rank(2, 3, &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0], 1e-12), 2);
        assert_eq!(rank(2, 2, &[0.0; 4], 1e-12), 0);
    }
}
