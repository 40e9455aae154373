//! The evaluator of units written in aro: outlets start as copies of the first inlet, then
//! each equation sets an outlet attribute or a result, in order; unknowns and residual
//! equations are solved by Newton's method with a Jacobian carried in forward mode through the
//! outlets (`DualStream`). Parameters are read by slot and results written by slot, both as
//! [`units::layout`] names them; the names are resolved once per evaluation.

use super::thermo::Thermo;
use super::units::{self, Evaluated, OpError, Params};
use super::{Phase, StreamState};
use crate::ir::{Quantity, StreamAttr, UnitEquations, UnitTarget};

/// Where a name read by a unit's equations (`Quantity::Param`) takes its value: the output
/// slot an equation sets, the unknown, the parameter slot.
#[derive(Clone, Copy, Debug, Default)]
struct Source {
    output: Option<usize>,
    unknown: Option<usize>,
    param: Option<usize>,
}

/// The sources of every quantity of a unit's equations and the result slot of each unknown.
struct Sources {
    of: Vec<Source>,
    results: usize,
    unknown_slot: Vec<Option<usize>>,
    names: Vec<String>,
}

impl Sources {
    fn new(eq: &UnitEquations, layout: &units::Layout) -> Sources {
        let find = |names: &[String], n: &str| names.iter().position(|x| x == n);
        let of = eq
            .quantities
            .iter()
            .map(|q| match q {
                Quantity::Param { name, .. } => Source {
                    output: eq
                        .steps
                        .iter()
                        .any(|(t, _)| matches!(t, UnitTarget::Output { name: o } if o == name))
                        .then(|| find(&layout.results, name))
                        .flatten(),
                    unknown: eq.unknowns.iter().position(|(n, _)| n == name),
                    param: find(&layout.params, name),
                },
                Quantity::Stream { .. } | Quantity::Block { .. } | Quantity::Output { .. } => {
                    Source::default()
                }
            })
            .collect();
        Sources {
            of,
            results: layout.results.len(),
            unknown_slot: eq
                .unknowns
                .iter()
                .map(|(n, _)| find(&layout.results, n))
                .collect(),
            names: layout.results.clone(),
        }
    }

    /// The result slot of an output.
    fn output(&self, name: &str) -> Result<usize, OpError> {
        self.names
            .iter()
            .position(|x| x == name)
            .ok_or_else(|| OpError::Failed(format!("the unit has no result `{name}`")))
    }
}

#[derive(Clone)]
struct DualStream {
    st: StreamState,
    flows: Vec<Vec<f64>>,
    t: Vec<f64>,
    p: Vec<f64>,
}

impl DualStream {
    fn constant(st: &StreamState, nu: usize) -> DualStream {
        DualStream {
            flows: vec![vec![0.0; nu]; st.flows.len()],
            t: vec![0.0; nu],
            p: vec![0.0; nu],
            st: st.clone(),
        }
    }

    /// An attribute and its gradient.
    fn attribute(&self, a: &StreamAttr, th: &Thermo) -> Result<(f64, Vec<f64>), OpError> {
        let nu = self.t.len();
        let st = &self.st;
        let sum = |w: &dyn Fn(usize) -> f64| -> (f64, Vec<f64>) {
            let mut v = 0.0;
            let mut g = vec![0.0; nu];
            for i in 0..st.flows.len() {
                let wi = w(i);
                v += wi * st.flows[i];
                for k in 0..nu {
                    g[k] += wi * self.flows[i][k];
                }
            }
            (v, g)
        };
        let ratio = |(a, ga): (f64, Vec<f64>), (b, gb): (f64, Vec<f64>)| {
            if b > 0.0 {
                let g = (0..nu).map(|k| (ga[k] * b - a * gb[k]) / (b * b)).collect();
                (a / b, g)
            } else {
                (0.0, vec![0.0; nu])
            }
        };
        let mass = |i: usize| th.species[i].molar_mass;
        Ok(match a {
            StreamAttr::T => (st.t, self.t.clone()),
            StreamAttr::P => (st.p, self.p.clone()),
            StreamAttr::MolarFlow => sum(&|_| 1.0),
            StreamAttr::MassFlow => sum(&mass),
            StreamAttr::ComponentFlow(c) => (st.flows[c.index], self.flows[c.index].clone()),
            StreamAttr::MoleFraction(c) => ratio(
                (st.flows[c.index], self.flows[c.index].clone()),
                sum(&|_| 1.0),
            ),
            StreamAttr::MassFraction(c) => {
                let m = mass(c.index);
                ratio(
                    (
                        m * st.flows[c.index],
                        self.flows[c.index].iter().map(|g| m * g).collect(),
                    ),
                    sum(&mass),
                )
            }
            StreamAttr::EnthalpyFlow if st.phase != Phase::Vapour => {
                // Liquids and water: the derivatives by central differences.
                let v = th.enthalpy(st)?;
                let mut g = vec![0.0; nu];
                let at = |f: &dyn Fn(&mut StreamState)| -> Result<f64, OpError> {
                    let mut s2 = st.clone();
                    f(&mut s2);
                    Ok(th.enthalpy(&s2)?)
                };
                let dt = 1e-4 * st.t.max(1.0);
                let dh_dt = (at(&|s| s.t += dt)? - at(&|s| s.t -= dt)?) / (2.0 * dt);
                for k in 0..nu {
                    g[k] += dh_dt * self.t[k];
                }
                for i in 0..st.flows.len() {
                    if self.flows[i].iter().all(|x| *x == 0.0) {
                        continue;
                    }
                    let dn = 1e-6 * st.total().max(1e-12);
                    let dh_dn =
                        (at(&|s| s.flows[i] += dn)? - at(&|s| s.flows[i] -= dn)?) / (2.0 * dn);
                    for k in 0..nu {
                        g[k] += dh_dn * self.flows[i][k];
                    }
                }
                (v, g)
            }
            StreamAttr::EnthalpyFlow => {
                let mut v = 0.0;
                let mut g = vec![0.0; nu];
                for (i, sp) in th.species.iter().enumerate() {
                    let moving = self.flows[i].iter().any(|x| *x != 0.0);
                    if st.flows[i] == 0.0 && !moving {
                        continue;
                    }
                    let (h, cp) = (sp.h(st.t)?, sp.cp(st.t)?);
                    v += st.flows[i] * h;
                    for k in 0..nu {
                        g[k] += self.flows[i][k] * h + st.flows[i] * cp * self.t[k];
                    }
                }
                (v, g)
            }
            // Changes of phase are not followed through a unit's unknowns.
            StreamAttr::VaporFraction => (st.vf, vec![0.0; nu]),
            StreamAttr::Power => {
                return Err(OpError::Failed(
                    "a unit written in aro has no energy streams".into(),
                ))
            }
        })
    }
}

/// One pass over a unit's equations at unknowns `u`: outlets, results, and the residuals
/// with their Jacobian (exact: forward-mode derivatives of every expression, chained through
/// the outlets' flows, temperatures and enthalpies) and scales.
struct Pass {
    outlets: Vec<StreamState>,
    /// The outputs computed, by result slot (NaN where an equation has not set one).
    results: Vec<f64>,
    residuals: Vec<f64>,
    jacobian: Vec<Vec<f64>>,
    scales: Vec<f64>,
}

/// The state of one pass: the unit's inlets and outlets so far, and the outputs set so far.
struct PassState<'a> {
    eq: &'a UnitEquations,
    src: &'a Sources,
    p: &'a Params,
    th: &'a Thermo,
    u: &'a [f64],
    ins: Vec<DualStream>,
    outlets: Vec<DualStream>,
    /// The outputs computed so far, by result slot, with their gradients.
    values: Vec<Option<(f64, Vec<f64>)>>,
    results: Vec<f64>,
}

impl PassState<'_> {
    /// The value and gradient of quantity `v` of the unit's equations.
    fn quantity(&self, v: usize, what: &str) -> Result<(f64, Vec<f64>), OpError> {
        let nu = self.u.len();
        Ok(match (&self.eq.quantities[v], &self.src.of[v]) {
            (Quantity::Stream { stream, attribute }, _) => {
                let st = if stream.index < self.ins.len() {
                    &self.ins[stream.index]
                } else {
                    &self.outlets[stream.index - self.ins.len()]
                };
                st.attribute(attribute, self.th)?
            }
            // An output once an equation has set it, else an unknown, else a parameter.
            (Quantity::Param { name, .. }, s) => {
                if let Some(Some(x)) = s.output.map(|k| &self.values[k]) {
                    x.clone()
                } else if let Some(k) = s.unknown {
                    let mut g = vec![0.0; nu];
                    g[k] = 1.0;
                    (self.u[k], g)
                } else if let Some(x) = s.param.and_then(|k| self.p.get(k)) {
                    (x, vec![0.0; nu])
                } else {
                    return Err(OpError::Failed(format!("{what}: `{name}` has no value")));
                }
            }
            (Quantity::Block { .. } | Quantity::Output { .. }, _) => (f64::NAN, vec![0.0; nu]),
        })
    }

    /// The value and gradient (with respect to the unknowns) of an expression.
    fn eval(&self, e: &crate::ir::Expr, what: &str) -> Result<(f64, Vec<f64>), OpError> {
        let nu = self.u.len();
        let mut slots = vec![f64::NAN; self.eq.quantities.len()];
        let mut grads = vec![vec![0.0; nu]; self.eq.quantities.len()];
        for v in e.vars() {
            let (x, g) = self.quantity(v, what)?;
            slots[v] = x;
            grads[v] = g;
        }
        let (x, de) = crate::ir::eval::value_and_gradient(e, &slots)
            .map_err(|err| OpError::Failed(format!("{what}: {err}")))?;
        if !x.is_finite() {
            return Err(OpError::Failed(format!("{what} gives {x}")));
        }
        let mut g = vec![0.0; nu];
        for (s, d) in de.iter().enumerate() {
            if *d != 0.0 {
                for k in 0..nu {
                    g[k] += d * grads[s][k];
                }
            }
        }
        Ok((x, g))
    }

    /// Runs one equation: sets its output or outlet attribute to `v` with gradient `g`.
    fn set(&mut self, target: &UnitTarget, v: f64, g: Vec<f64>, what: &str) -> Result<(), OpError> {
        let bad = |q: &str| Err(OpError::Failed(format!("{what} sets {q} to {v}")));
        match target {
            UnitTarget::Output { name } => {
                let k = self.src.output(name)?;
                self.values[k] = Some((v, g));
                self.results[k] = v;
            }
            UnitTarget::Outlet { port, attribute } => {
                let o = &mut self.outlets[*port];
                match attribute {
                    StreamAttr::T if v > 0.0 => (o.st.t, o.t) = (v, g),
                    StreamAttr::P if v > 0.0 => (o.st.p, o.p) = (v, g),
                    StreamAttr::T => return bad("a temperature"),
                    StreamAttr::P => return bad("a pressure"),
                    StreamAttr::ComponentFlow(c) if v >= 0.0 => {
                        o.st.flows[c.index] = v;
                        o.flows[c.index] = g;
                    }
                    StreamAttr::ComponentFlow(_) => return bad("a component flow"),
                    StreamAttr::MolarFlow | StreamAttr::MassFlow => {
                        let (now, gnow) = o.attribute(attribute, self.th)?;
                        if v < 0.0 {
                            return bad("a flow");
                        }
                        if now == 0.0 && v > 0.0 {
                            return Err(OpError::Failed(format!(
                                "{what} scales an empty stream to a flow of {v}"
                            )));
                        }
                        scale_flows(o, now, &gnow, v, &g);
                    }
                    StreamAttr::VaporFraction
                    | StreamAttr::EnthalpyFlow
                    | StreamAttr::Power
                    | StreamAttr::MoleFraction(_)
                    | StreamAttr::MassFraction(_) => return bad("an attribute it cannot set"),
                }
            }
        }
        Ok(())
    }

    /// A residual equation's value, gradient and scale: that of `lhs - rhs` is the larger of
    /// its sides.
    fn residual(&self, r: &crate::ir::Expr, what: &str) -> Result<(f64, Vec<f64>, f64), OpError> {
        let (v, g) = self.eval(r, what)?;
        let scale = match r {
            crate::ir::Expr::Sub { lhs, rhs } => {
                let (a, _) = self.eval(lhs, what)?;
                let (b, _) = self.eval(rhs, what)?;
                a.abs().max(b.abs())
            }
            crate::ir::Expr::Const { .. }
            | crate::ir::Expr::Var { .. }
            | crate::ir::Expr::Elem { .. }
            | crate::ir::Expr::ConstElem { .. }
            | crate::ir::Expr::Binder { .. }
            | crate::ir::Expr::Neg { .. }
            | crate::ir::Expr::Add { .. }
            | crate::ir::Expr::Mul { .. }
            | crate::ir::Expr::Div { .. }
            | crate::ir::Expr::ElemMul { .. }
            | crate::ir::Expr::ElemDiv { .. }
            | crate::ir::Expr::Pow { .. }
            | crate::ir::Expr::Call { .. }
            | crate::ir::Expr::Sum { .. } => v.abs(),
        };
        Ok((v, g, scale))
    }
}

/// Scales every component flow of `o` (whose flow is `now`, gradient `gnow`) to a flow of `v`
/// (gradient `g`), chaining the gradients.
fn scale_flows(o: &mut DualStream, now: f64, gnow: &[f64], v: f64, g: &[f64]) {
    let nu = g.len();
    let f = if now > 0.0 { v / now } else { 0.0 };
    let gf: Vec<f64> = (0..nu)
        .map(|k| {
            if now > 0.0 {
                (g[k] - f * gnow[k]) / now
            } else {
                0.0
            }
        })
        .collect();
    for i in 0..o.st.flows.len() {
        let n = o.st.flows[i];
        for k in 0..nu {
            o.flows[i][k] = o.flows[i][k] * f + n * gf[k];
        }
        o.st.flows[i] = n * f;
    }
}

/// One pass over the unit's equations at unknowns `u`: runs the equations in order, then
/// evaluates the residual equations.
fn pass(
    eq: &UnitEquations,
    src: &Sources,
    n_out: usize,
    inlets: &[&StreamState],
    p: &Params,
    th: &Thermo,
    u: &[f64],
) -> Result<Pass, OpError> {
    let nu = u.len();
    let first = inlets
        .first()
        .ok_or_else(|| OpError::Failed("a unit written in equations needs an inlet".into()))?;
    let mut st = PassState {
        eq,
        src,
        p,
        th,
        u,
        ins: inlets.iter().map(|s| DualStream::constant(s, nu)).collect(),
        outlets: vec![DualStream::constant(first, nu); n_out],
        values: vec![None; src.results],
        results: vec![f64::NAN; src.results],
    };
    for (k, (target, e)) in eq.steps.iter().enumerate() {
        let what = format!("equation {}", k + 1);
        let (v, g) = st.eval(e, &what)?;
        st.set(target, v, g, &what)?;
    }
    let mut residuals = Vec::new();
    let mut jacobian = Vec::new();
    let mut scales = Vec::new();
    for (j, r) in eq.residuals.iter().enumerate() {
        let what = format!("residual equation {}", j + 1);
        let (v, g, scale) = st.residual(r, &what)?;
        residuals.push(v);
        jacobian.push(g);
        scales.push(scale.max(1e-300));
    }
    Ok(Pass {
        outlets: st.outlets.into_iter().map(|o| o.st).collect(),
        results: st.results,
        residuals,
        jacobian,
        scales,
    })
}

/// Evaluates a unit written in aro: every outlet starts as a copy of the first inlet, then the
/// equations run in order, each setting an outlet attribute or a result. With unknowns,
/// Newton's method (exact Jacobian, halving steps until the scaled residual falls) finds them
/// so that every residual equation holds to 1e-10 of its terms. The outlets are in declared
/// order and the results by the slots of [`units::layout`] (outputs, then unknowns).
pub fn equations(
    eq: &UnitEquations,
    layout: &units::Layout,
    n_out: usize,
    inlets: &[&StreamState],
    p: &Params,
    th: &Thermo,
) -> Result<Evaluated, OpError> {
    let src = Sources::new(eq, layout);
    let mut u: Vec<f64> = eq.unknowns.iter().map(|(_, g)| *g).collect();
    let norm = |ps: &Pass| -> f64 {
        ps.residuals
            .iter()
            .zip(&ps.scales)
            .map(|(r, s)| (r / s).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let mut cur = pass(eq, &src, n_out, inlets, p, th, &u)?;
    for _ in 0..100 {
        if cur
            .residuals
            .iter()
            .zip(&cur.scales)
            .all(|(r, s)| r.abs() <= 1e-10 * s)
        {
            let mut results = cur.results;
            for (k, v) in u.iter().enumerate() {
                if let Some(slot) = src.unknown_slot[k] {
                    results[slot] = *v;
                }
            }
            return Ok(Evaluated {
                outlets: cur.outlets,
                results,
            });
        }
        let minus_r: Vec<f64> = cur.residuals.iter().map(|r| -r).collect();
        let step = crate::numerics::solve(&cur.jacobian, &minus_r).map_err(|_| {
            OpError::Failed("the unit's residual equations have a singular Jacobian".into())
        })?;
        let base = norm(&cur);
        let mut t = 1.0;
        loop {
            let trial: Vec<f64> = u.iter().zip(&step).map(|(a, d)| a + t * d).collect();
            match pass(eq, &src, n_out, inlets, p, th, &trial) {
                Ok(next) if norm(&next) < base => {
                    (u, cur) = (trial, next);
                    break;
                }
                // A step that leaves the data or does not improve is halved.
                _ if t > 1e-6 => t *= 0.5,
                Ok(next) => {
                    (u, cur) = (trial, next);
                    break;
                }
                Err(e) => return Err(e),
            }
        }
    }
    Err(OpError::Failed(format!(
        "the unit's residual equations did not converge in 100 Newton steps (scaled residual {:.3e})",
        norm(&cur)
    )))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{Component, Id, ThermoForm, ThermoRange};

    fn gas(name: &str, m: f64, hf: f64, c: [f64; 8]) -> Component {
        Component {
            name: name.into(),
            formula: name.into(),
            molar_mass: m,
            formation_enthalpy: Some(hf),
            liquid_formation_enthalpy: None,
            ideal_gas: vec![ThermoRange {
                form: ThermoForm::Shomate,
                t_min: 100.0,
                t_max: 2000.0,
                coeffs: c.to_vec(),
            }],
            liquid: vec![],
            span: Default::default(),
        }
    }

    /// The gradients of stream attributes with respect to the unknowns, against central
    /// differences of the same attributes.
    #[test]
    fn dual_attributes_match_central_differences() {
        let th = Thermo::new(&[
            gas(
                "A",
                0.028,
                0.0,
                [28.98, 1.85, -9.65, 16.6, 0.0001, -8.67, 226.4, 0.0],
            ),
            gas(
                "B",
                0.044,
                -3.9e5,
                [24.99, 55.2, -33.7, 7.95, -0.137, -403.6, 228.2, -393.5],
            ),
        ]);
        // Two unknowns u: flows (1 + u0, 2 u1), temperature 500 + 40 u0 - 10 u1.
        let at = |u: [f64; 2]| DualStream {
            st: StreamState::gas(
                vec![1.0 + u[0], 2.0 * u[1]],
                500.0 + 40.0 * u[0] - 10.0 * u[1],
                1e5,
            ),
            flows: vec![vec![1.0, 0.0], vec![0.0, 2.0]],
            t: vec![40.0, -10.0],
            p: vec![0.0, 0.0],
        };
        let u = [0.3, 0.7];
        let attrs = [
            StreamAttr::EnthalpyFlow,
            StreamAttr::MassFlow,
            StreamAttr::MolarFlow,
            StreamAttr::MoleFraction(Id::new(1, "B")),
            StreamAttr::MassFraction(Id::new(0, "A")),
        ];
        for a in &attrs {
            let (_, g) = at(u).attribute(a, &th).unwrap();
            for k in 0..2 {
                let h = 1e-6;
                let mut up = u;
                let mut dn = u;
                up[k] += h;
                dn[k] -= h;
                let fd = (at(up).attribute(a, &th).unwrap().0
                    - at(dn).attribute(a, &th).unwrap().0)
                    / (2.0 * h);
                assert!(
                    (g[k] - fd).abs() <= 1e-6 * fd.abs().max(1.0),
                    "{a:?} d/du{k}: {} against {fd}",
                    g[k]
                );
            }
        }
    }
}
