//! Explicit laws as dependency-free C99: a header and a source per model, the laws of each
//! aro-MPC controller as `static const` tables and one step function that does what
//! [`super::closed_loop::OnlineLaws`] does (the factor from the measurement, then the law,
//! switching blocks), with no heap, no libm and no other header than the model's own.
//!
//! A block's laws hold for its nominal state; the blocks after the first are solved along the
//! nominal closed loop (the system with its model error at zero), as [`super::closed_loop`]
//! re-solves around the last prediction. The exported controller is therefore that closed
//! loop for as many blocks as are exported while the model error stays at zero, and within the
//! first block for every realisation. After its last block it starts that block again, and its
//! step function says so.

use super::aro_mpc::AroMpc;
use super::closed_loop::{LinearPlant, OnlineLaws, Plant};
use super::laws::ControlLaws;
use super::ControlError;
use crate::ir::{BoundedFactor, Controller, Matrix, System};
use crate::robust::{lstsq, Dualisation};
use std::fmt::Write;

/// One controller ready to export: its blocks' laws and the maps from a measurement error to
/// the factors.
pub struct Exported {
    pub name: String,
    pub blocks: Vec<ControlLaws>,
    /// F x Nx: the least-squares inverse of Phi0 (first interval of a block).
    pub pinv0: Matrix,
    /// F x Nx: the least-squares inverse of D Phi1 (later intervals).
    pub pinv1: Matrix,
}

/// The least-squares inverse of `m` (rows x cols) as a cols x rows matrix: column r is the
/// least-squares solution for the r-th unit vector, so `pinv e` is `lstsq(m, e)`.
fn pseudo_inverse(m: &Matrix) -> Matrix {
    let mut out = Matrix::filled(m.cols, m.rows, 0.0);
    for r in 0..m.rows {
        let mut e = vec![0.0; m.rows];
        e[r] = 1.0;
        for (f, v) in lstsq(m, &e).into_iter().enumerate() {
            out.data[f * m.rows + r] = v;
        }
    }
    out
}

/// Solves `blocks` blocks of `ctl` along its nominal closed loop: each block around the
/// prediction the one before ends with, the system stepped with its model error at zero.
pub fn solve_blocks(
    sys: &System,
    ctl: &Controller,
    bf: &BoundedFactor,
    blocks: usize,
    mode: Dualisation,
) -> Result<Exported, ControlError> {
    let dphi1 = sys.d.matmul(&bf.phi1);
    let mut x_nom = bf.x_nominal.clone();
    let mut x = x_nom.clone();
    let mut out = Vec::new();
    // The system as a plant, stepped as a closed-loop simulation steps it.
    let mut plant = LinearPlant {
        a: sys.a.clone(),
        b: sys.b.clone(),
        d: sys.d.clone(),
    };
    for _ in 0..blocks.max(1) {
        let a = AroMpc::build(sys, ctl, bf, &x_nom);
        let (laws, _, _) = a.solve(mode).map_err(ControlError::from_solve)?;
        let next = {
            let mut online = OnlineLaws::new(&laws, &bf.phi0, &dphi1);
            for _ in 0..ctl.control_horizon {
                let u = online.step(&x);
                x = plant.step(&x, &u, &[])?;
            }
            online.next_nominal()
        };
        out.push(laws);
        x_nom = next;
    }
    Ok(Exported {
        name: ctl.name.clone(),
        blocks: out,
        pinv0: pseudo_inverse(&bf.phi0),
        pinv1: pseudo_inverse(&dphi1),
    })
}

/// A C double literal that reads back as `v`.
fn lit(v: f64) -> Result<String, ControlError> {
    if !v.is_finite() {
        return Err(ControlError::NonFiniteLaw { value: v });
    }
    Ok(format!("{v:?}"))
}

fn array(out: &mut String, values: &[f64]) -> Result<(), ControlError> {
    out.push('{');
    for (i, v) in values.iter().enumerate() {
        if i > 0 {
            out.push_str(if i % 4 == 0 { ",\n    " } else { ", " });
        }
        out.push_str(&lit(*v)?);
    }
    out.push('}');
    Ok(())
}

/// The bytes of a controller's tables and the multiply-adds of its costliest step.
pub fn footprint(e: &Exported) -> (usize, usize) {
    let l = &e.blocks[0];
    let (nx, nu, nf, m) = (l.states, l.inputs, l.factors, l.control_horizon);
    let per_block =
        m * nu + m * (m + 1) / 2 * nu * nf + (m - 1) * nx + m * (m - 1) / 2 * nx * nf + nx;
    let doubles = e.blocks.len() * per_block + 2 * nf * nx;
    // The last interval of a block: the factor (F Nx), the prediction ((M - 1) Nx F) and the
    // law (M Nu F).
    let flops = nf * nx + (m - 1) * nx * nf + m * nu * nf;
    (doubles * 8, flops)
}

/// The header and the source of `controllers` for a model named `model` (a C identifier).
/// States and inputs are the controller's system's, in SI units.
pub fn c_source(
    model: &str,
    source: &str,
    controllers: &[Exported],
) -> Result<(String, String), ControlError> {
    let guard = format!("ARO_{}_H", model.to_uppercase());
    let mut seen: Vec<String> = Vec::new();
    for e in controllers {
        let up = e.name.to_uppercase();
        if let Some(other) = seen.iter().find(|s| s.to_uppercase() == up) {
            return Err(ControlError::CaseClash {
                first: other.clone(),
                second: e.name.clone(),
            });
        }
        seen.push(e.name.clone());
    }
    let mut h = String::new();
    let mut c = String::new();
    let banner = format!(
        "/* Generated by `aro export {source}`: the explicit laws of its aro-MPC controllers.\n * C99, no heap, no libm. Do not edit; export again instead. */\n"
    );
    h.push_str(&banner);
    let _ = writeln!(h, "#ifndef {guard}\n#define {guard}\n");
    c.push_str(&banner);
    let _ = writeln!(c, "#include \"{model}.h\"\n");
    for e in controllers {
        let l = &e.blocks[0];
        let (nx, nu, nf, m) = (l.states, l.inputs, l.factors, l.control_horizon);
        let nb = e.blocks.len();
        let p = format!("aro_{}", e.name);
        let up = p.to_uppercase();
        let (bytes, flops) = footprint(e);
        let _ = writeln!(
            h,
            "/* Controller `{}`: {nx} states, {nu} inputs, {nf} factors, blocks of M = {m} intervals,\n * {nb} block{} solved along the nominal closed loop. Tables: {bytes} bytes of\n * `static const double`. A step costs at most {flops} multiply-adds (the last interval of a\n * block: the factor, the prediction and the law). */",
            e.name,
            if nb == 1 { "" } else { "s" }
        );
        let _ = writeln!(
            h,
            "#define {up}_STATES {nx}\n#define {up}_INPUTS {nu}\n#define {up}_FACTORS {nf}\n#define {up}_HORIZON {m}\n#define {up}_BLOCKS {nb}\n"
        );
        let _ = writeln!(
            h,
            "/* The controller's memory: the block, the interval in it, and the factors realised. */\ntypedef struct {{\n    int block;\n    int interval;\n    double xi[{up}_HORIZON][{up}_FACTORS];\n}} {p}_state;\n"
        );
        let _ = writeln!(
            h,
            "/* Starts at the first interval of the first block. */\nvoid {p}_init({p}_state *s);\n\n/* The input for the measured state `x` at the current interval, then the next interval.\n * `x` and `u` are the variables of the controller's system (deviations from the operating\n * point for a linearised one), in SI units.\n * Returns 0, or 1 when the exported blocks are over and the last one starts again. */\nint {p}_step({p}_state *s, const double x[{up}_STATES], double u[{up}_INPUTS]);\n"
        );
        // Tables: per block, packed lower-triangular slopes.
        let mut v0 = Vec::new();
        let mut us = Vec::new();
        let mut chi = Vec::new();
        let mut xs = Vec::new();
        let mut xn = Vec::new();
        for b in &e.blocks {
            xn.extend(&b.x_nominal);
            for i in 0..m {
                v0.extend(&b.input_intercepts[i]);
                for j in 0..=i {
                    us.extend(&b.input_slopes[i][j]);
                }
            }
            // Predictions of intervals 1..M-1 from the factors before them.
            for i in 1..m {
                chi.extend(&b.state_intercepts[i - 1]);
                for j in 0..i {
                    xs.extend(&b.state_slopes[i - 1][j]);
                }
            }
        }
        let mut table = |name: &str, what: &str, values: &[f64]| -> Result<(), ControlError> {
            let _ = write!(
                c,
                "/* {what} */\nstatic const double {p}_{name}[{}] = ",
                values.len().max(1)
            );
            if values.is_empty() {
                c.push_str("{0.0}");
            } else {
                array(&mut c, values)?;
            }
            c.push_str(";\n\n");
            Ok(())
        };
        table("x_nominal", "nominal state of each block", &xn)?;
        table(
            "v0",
            "input intercepts v0_i, block by block, i = 0..M-1",
            &v0,
        )?;
        table(
            "U",
            "input slopes U_{i,j}, j = 0..i, each inputs x factors, row-major",
            &us,
        )?;
        table(
            "chi0",
            "predicted-state intercepts of intervals 1..M-1",
            &chi,
        )?;
        table(
            "X",
            "predicted-state slopes X_{i,j}, j = 0..i-1, each states x factors",
            &xs,
        )?;
        table(
            "pinv0",
            "least-squares inverse of Phi0, factors x states",
            &e.pinv0.data,
        )?;
        table(
            "pinv1",
            "least-squares inverse of D Phi1, factors x states",
            &e.pinv1.data,
        )?;
        let per_u = m * (m + 1) / 2 * nu * nf;
        let per_x = m * (m - 1) / 2 * nx * nf;
        let _ = writeln!(
            c,
            "void {p}_init({p}_state *s)\n{{\n    int i, f;\n    s->block = 0;\n    s->interval = 0;\n    for (i = 0; i < {up}_HORIZON; i++)\n        for (f = 0; f < {up}_FACTORS; f++)\n            s->xi[i][f] = 0.0;\n}}\n"
        );
        let _ = writeln!(
            c,
            r#"int {p}_step({p}_state *s, const double x[{up}_STATES], double u[{up}_INPUTS])
{{
    const int b = s->block, i = s->interval;
    double e[{up}_STATES];
    int n, k, f, j, over = 0;
    if (i == 0) {{
        /* eq. (4): the first factor from the nominal state of the block */
        for (n = 0; n < {up}_STATES; n++)
            e[n] = x[n] - {p}_x_nominal[b * {up}_STATES + n];
        for (f = 0; f < {up}_FACTORS; f++) {{
            double v = 0.0;
            for (n = 0; n < {up}_STATES; n++)
                v += {p}_pinv0[f * {up}_STATES + n] * e[n];
            s->xi[0][f] = v;
        }}
    }} else {{
        /* eq. (5): the factor from the error of the prediction */
        const double *c0 = &{p}_chi0[(b * ({up}_HORIZON - 1) + i - 1) * {up}_STATES];
        const double *sx = &{p}_X[b * {per_x} + (i - 1) * i / 2 * {up}_STATES * {up}_FACTORS];
        for (n = 0; n < {up}_STATES; n++) {{
            double pred = c0[n];
            for (j = 0; j < i; j++)
                for (f = 0; f < {up}_FACTORS; f++)
                    pred += sx[(j * {up}_STATES + n) * {up}_FACTORS + f] * s->xi[j][f];
            e[n] = x[n] - pred;
        }}
        for (f = 0; f < {up}_FACTORS; f++) {{
            double v = 0.0;
            for (n = 0; n < {up}_STATES; n++)
                v += {p}_pinv1[f * {up}_STATES + n] * e[n];
            s->xi[i][f] = v;
        }}
    }}
    {{
        /* the law of interval i */
        const double *c = &{p}_v0[(b * {up}_HORIZON + i) * {up}_INPUTS];
        const double *su = &{p}_U[b * {per_u} + i * (i + 1) / 2 * {up}_INPUTS * {up}_FACTORS];
        for (k = 0; k < {up}_INPUTS; k++) {{
            double v = c[k];
            for (j = 0; j <= i; j++)
                for (f = 0; f < {up}_FACTORS; f++)
                    v += su[(j * {up}_INPUTS + k) * {up}_FACTORS + f] * s->xi[j][f];
            u[k] = v;
        }}
    }}
    if (i + 1 < {up}_HORIZON) {{
        s->interval = i + 1;
    }} else {{
        s->interval = 0;
        if (b + 1 < {up}_BLOCKS)
            s->block = b + 1;
        else
            over = 1;
    }}
    return over;
}}
"#
        );
    }
    let _ = writeln!(h, "#endif");
    Ok((h, c))
}
