//! ODE plants: the right-hand sides the checker produced (in SI, over slots: states, inputs,
//! disturbances, parameters) integrated between sampling instants with the adaptive
//! Dormand-Prince 5(4) Runge-Kutta method (Dormand and Prince, J. Comput. Appl. Math. 6, 1980;
//! the coefficients as in Hairer, Norsett and Wanner, Solving ODEs I, table 5.2).

use crate::ir::{Expr, OdePlant};

/// Evaluates a scalar plant expression at the slot values. An expression without a value there
/// gives NaN, which the integrator reports as a right-hand side that is not finite.
pub fn eval(e: &Expr, slots: &[f64]) -> f64 {
    crate::ir::eval::value(e, slots).unwrap_or(f64::NAN)
}

/// Why an integration stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum OdeError {
    /// The right-hand side became NaN or infinite (e.g. `sqrt` of a negative volume).
    NotFinite { t: f64 },
    /// The step size fell below the floor: the problem is too stiff for this method.
    StepTooSmall { t: f64 },
}

/// Integrates the autonomous dx/dt = f(x) from `x` over `duration` seconds with relative and absolute
/// tolerance `tol`, inputs and disturbances held constant.
pub fn integrate(
    f: &dyn Fn(&[f64], &mut [f64]),
    x: &[f64],
    duration: f64,
    tol: f64,
) -> Result<Vec<f64>, OdeError> {
    const A: [[f64; 6]; 7] = [
        [0.0; 6],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
        [
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
            0.0,
            0.0,
        ],
        [
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
            0.0,
        ],
        [
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ];
    const B5: [f64; 7] = [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
        0.0,
    ];
    const B4: [f64; 7] = [
        5179.0 / 57600.0,
        0.0,
        7571.0 / 16695.0,
        393.0 / 640.0,
        -92097.0 / 339200.0,
        187.0 / 2100.0,
        1.0 / 40.0,
    ];
    let n = x.len();
    let mut x = x.to_vec();
    let mut t = 0.0;
    let mut h = duration / 10.0;
    let mut k = vec![vec![0.0; n]; 7];
    let mut tmp = vec![0.0; n];
    while t < duration {
        h = h.min(duration - t);
        if h < duration * 1e-14 {
            return Err(OdeError::StepTooSmall { t });
        }
        for s in 0..7 {
            for i in 0..n {
                tmp[i] = x[i] + h * (0..s).map(|j| A[s][j] * k[j][i]).sum::<f64>();
            }
            f(&tmp, &mut k[s]);
        }
        let mut err: f64 = 0.0;
        let mut next = vec![0.0; n];
        for i in 0..n {
            let y5 = x[i] + h * (0..7).map(|s| B5[s] * k[s][i]).sum::<f64>();
            let y4 = x[i] + h * (0..7).map(|s| B4[s] * k[s][i]).sum::<f64>();
            let scale = tol * (1.0 + x[i].abs().max(y5.abs()));
            err = err.max(((y5 - y4) / scale).abs());
            next[i] = y5;
        }
        if !err.is_finite() || next.iter().any(|v| !v.is_finite()) {
            return Err(OdeError::NotFinite { t });
        }
        if err <= 1.0 {
            t += h;
            x = next;
        }
        // Standard step-size control with safety factor 0.9 and growth limited to [0.2, 5].
        let factor = if err == 0.0 {
            5.0
        } else {
            (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
        };
        h *= factor;
    }
    Ok(x)
}

/// One sampling interval of an ODE plant: states `x`, inputs `u` and disturbances `d` (SI).
pub fn step(
    plant: &OdePlant,
    x: &[f64],
    u: &[f64],
    d: &[f64],
    dt: f64,
) -> Result<Vec<f64>, OdeError> {
    let mut slots: Vec<f64> = Vec::with_capacity(x.len() + u.len() + d.len() + plant.params.len());
    slots.extend_from_slice(x);
    slots.extend_from_slice(u);
    slots.extend_from_slice(d);
    slots.extend(plant.params.iter().map(|p| p.1));
    let nx = x.len();
    let f = |xs: &[f64], out: &mut [f64]| {
        let mut s = slots.clone();
        s[..nx].copy_from_slice(xs);
        for (o, e) in out.iter_mut().zip(&plant.derivatives) {
            *o = eval(e, &s);
        }
    };
    integrate(&f, x, dt, 1e-10)
}
