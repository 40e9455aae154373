//! Unit operations: one Rust implementation per `ir::Implementation`, behind the
//! [`UnitModel`] trait. Each computes its outlets and named results from its inlets and
//! parameters; mass balances close exactly (component flows are moved, never rescaled) and
//! energy balances close to the temperature solve's tolerance.

use super::thermo::{Species, Thermo, ThermoError, P_STANDARD, R};
use super::{Phase, StreamState};
use crate::ir::{Implementation, Quantity, StreamAttr, UnitEquations, UnitTarget};
use std::collections::BTreeMap;

/// Why a unit could not be computed.
#[derive(Clone, Debug, PartialEq)]
pub enum OpError {
    Thermo(ThermoError),
    /// A parameter outside what the unit accepts.
    Param {
        name: String,
        reason: String,
    },
    /// A component the unit needs is not declared.
    MissingComponent {
        component: &'static str,
    },
    /// The unit's model is not in this version of the backend.
    NotAvailable {
        reason: &'static str,
    },
    /// Anything else, in words.
    Failed(String),
}

impl From<ThermoError> for OpError {
    fn from(e: ThermoError) -> OpError {
        OpError::Thermo(e)
    }
}

impl std::fmt::Display for OpError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OpError::Thermo(e) => write!(f, "{e}"),
            OpError::Param { name, reason } => write!(f, "parameter `{name}` {reason}"),
            OpError::MissingComponent { component } => {
                write!(
                    f,
                    "the unit needs component `{component}`, which the model does not declare"
                )
            }
            OpError::NotAvailable { reason } => f.write_str(reason),
            OpError::Failed(s) => f.write_str(s),
        }
    }
}

/// Parameters of one block, SI, by name (defaults applied by the checker).
pub type Params = BTreeMap<String, f64>;

pub(super) fn param(p: &Params, name: &str) -> Result<f64, OpError> {
    p.get(name).copied().ok_or_else(|| OpError::Param {
        name: name.to_string(),
        reason: "is not set".to_string(),
    })
}

/// What a unit computed: outlets in the implementation's port order, and named results.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluated {
    pub outlets: Vec<StreamState>,
    pub results: Vec<(&'static str, f64)>,
    /// Results a unit written in aro names itself.
    pub named: Vec<(String, f64)>,
}

/// A unit operation's model.
pub trait UnitModel {
    /// Outlets and results from the inlets (in the implementation's port order).
    fn evaluate(
        &self,
        inlets: &[&StreamState],
        p: &Params,
        th: &Thermo,
    ) -> Result<Evaluated, OpError>;
}

/// The model behind an implementation.
pub fn model(i: Implementation) -> &'static dyn UnitModel {
    match i {
        Implementation::Heater => &Heater,
        Implementation::Compressor => &Compressor,
        Implementation::HeatExchanger => &HeatExchanger,
        Implementation::Mixer => &Mixer,
        Implementation::Splitter => &Splitter,
        Implementation::ConverterBed => &KineticBed,
        Implementation::EquilibriumBed => &EquilibriumBed,
        Implementation::SulfurBurner => &SulfurBurner,
        Implementation::Absorber => &super::towers::Absorber,
        Implementation::NaohScrubber => &super::towers::Scrubber,
        Implementation::Pump => &super::utility::Pump,
        Implementation::SteamDrum => &super::utility::SteamDrum,
        Implementation::Deaerator => &super::utility::Deaerator,
        Implementation::CoolingTower => &super::utility::CoolingTower,
        Implementation::MultiSplitter => &MultiSplitter,
        // Evaluated by `equations`, which needs the unit's equations.
        Implementation::Equations => {
            &Unavailable("a unit written in aro is evaluated from its equations")
        }
    }
}

/// A stream state with its gradient with respect to a unit's unknowns (empty without any).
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
    results: Vec<(String, f64)>,
    residuals: Vec<f64>,
    jacobian: Vec<Vec<f64>>,
    scales: Vec<f64>,
}

fn pass(
    eq: &UnitEquations,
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
    let ins: Vec<DualStream> = inlets.iter().map(|s| DualStream::constant(s, nu)).collect();
    let mut outlets: Vec<DualStream> = vec![DualStream::constant(first, nu); n_out];
    let mut values: BTreeMap<String, (f64, Vec<f64>)> = p
        .iter()
        .map(|(k, v)| (k.clone(), (*v, vec![0.0; nu])))
        .collect();
    for (k, (name, _)) in eq.unknowns.iter().enumerate() {
        let mut g = vec![0.0; nu];
        g[k] = 1.0;
        values.insert(name.clone(), (u[k], g));
    }
    let mut results = Vec::new();
    let eval = |e: &crate::ir::Expr,
                values: &BTreeMap<String, (f64, Vec<f64>)>,
                outlets: &[DualStream],
                what: &str|
     -> Result<(f64, Vec<f64>), OpError> {
        let mut slots = vec![f64::NAN; eq.quantities.len()];
        let mut grads = vec![vec![0.0; nu]; eq.quantities.len()];
        for v in e.vars() {
            let (x, g) = match &eq.quantities[v] {
                Quantity::Stream { stream, attribute } => {
                    let st = if stream.index < ins.len() {
                        &ins[stream.index]
                    } else {
                        &outlets[stream.index - ins.len()]
                    };
                    st.attribute(attribute, th)?
                }
                Quantity::Param { name } => values
                    .get(name)
                    .cloned()
                    .ok_or_else(|| OpError::Failed(format!("{what}: `{name}` has no value")))?,
                Quantity::Block { .. } | Quantity::Output { .. } => (f64::NAN, vec![0.0; nu]),
            };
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
    };
    for (k, (target, e)) in eq.steps.iter().enumerate() {
        let what = format!("equation {}", k + 1);
        let (v, g) = eval(e, &values, &outlets, &what)?;
        let bad = |q: &str| Err(OpError::Failed(format!("{what} sets {q} to {v}")));
        match target {
            UnitTarget::Output { name } => {
                values.insert(name.clone(), (v, g));
                results.push((name.clone(), v));
            }
            UnitTarget::Outlet { port, attribute } => {
                let o = &mut outlets[*port];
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
                        let (now, gnow) = o.attribute(attribute, th)?;
                        if v < 0.0 {
                            return bad("a flow");
                        }
                        if now == 0.0 && v > 0.0 {
                            return Err(OpError::Failed(format!(
                                "{what} scales an empty stream to a flow of {v}"
                            )));
                        }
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
                    StreamAttr::VaporFraction
                    | StreamAttr::EnthalpyFlow
                    | StreamAttr::Power
                    | StreamAttr::MoleFraction(_)
                    | StreamAttr::MassFraction(_) => return bad("an attribute it cannot set"),
                }
            }
        }
    }
    let mut residuals = Vec::new();
    let mut jacobian = Vec::new();
    let mut scales = Vec::new();
    for (j, r) in eq.residuals.iter().enumerate() {
        let what = format!("residual equation {}", j + 1);
        let (v, g) = eval(r, &values, &outlets, &what)?;
        // The scale of `lhs - rhs`: the larger of its sides.
        let scale = match r {
            crate::ir::Expr::Sub { lhs, rhs } => {
                let (a, _) = eval(lhs, &values, &outlets, &what)?;
                let (b, _) = eval(rhs, &values, &outlets, &what)?;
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
        residuals.push(v);
        jacobian.push(g);
        scales.push(scale.max(1e-300));
    }
    Ok(Pass {
        outlets: outlets.into_iter().map(|o| o.st).collect(),
        results,
        residuals,
        jacobian,
        scales,
    })
}

/// Evaluates a unit written in aro: every outlet starts as a copy of the first inlet, then the
/// equations run in order, each setting an outlet attribute or a result. With unknowns,
/// Newton's method (exact Jacobian, halving steps until the scaled residual falls) finds them
/// so that every residual equation holds to 1e-10 of its terms. The outlets are in declared
/// order and the results are `named`.
pub fn equations(
    eq: &UnitEquations,
    n_out: usize,
    inlets: &[&StreamState],
    p: &Params,
    th: &Thermo,
) -> Result<Evaluated, OpError> {
    let mut u: Vec<f64> = eq.unknowns.iter().map(|(_, g)| *g).collect();
    let norm = |ps: &Pass| -> f64 {
        ps.residuals
            .iter()
            .zip(&ps.scales)
            .map(|(r, s)| (r / s).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let mut cur = pass(eq, n_out, inlets, p, th, &u)?;
    for _ in 0..100 {
        if cur
            .residuals
            .iter()
            .zip(&cur.scales)
            .all(|(r, s)| r.abs() <= 1e-10 * s)
        {
            let mut results = cur.results;
            results.extend(
                eq.unknowns
                    .iter()
                    .zip(&u)
                    .map(|((n, _), v)| (n.clone(), *v)),
            );
            return Ok(Evaluated {
                outlets: cur.outlets,
                results: vec![],
                named: results,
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
            match pass(eq, n_out, inlets, p, th, &trial) {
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

struct Unavailable(&'static str);

impl UnitModel for Unavailable {
    fn evaluate(&self, _: &[&StreamState], _: &Params, _: &Thermo) -> Result<Evaluated, OpError> {
        Err(OpError::NotAvailable { reason: self.0 })
    }
}

/// The outlet pressure after a pressure drop `dp` (named `name`), which must leave a positive
/// pressure.
pub(super) fn after_drop(p_in: f64, p: &Params, name: &str) -> Result<f64, OpError> {
    let dp = p.get(name).copied().unwrap_or(0.0);
    if !(dp >= 0.0 && dp < p_in) {
        return Err(OpError::Param {
            name: name.into(),
            reason: format!(
                "({dp} Pa) must be at least 0 and below the inlet pressure ({p_in} Pa)"
            ),
        });
    }
    Ok(p_in - dp)
}

/// Heater or cooler, by outlet temperature or by duty, with a pressure drop; its results are
/// the duty and the outlet temperature.
struct Heater;

impl UnitModel for Heater {
    fn evaluate(&self, i: &[&StreamState], p: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let feed = i[0];
        let p_out = after_drop(feed.p, p, "dp")?;
        let h_in = th.enthalpy(feed)?;
        // The power of a connected energy inlet is the duty.
        let (out, duty) = match (p.get("T_out"), p.get("duty").or(p.get("heat_in"))) {
            (Some(&t), _) => {
                let out = th.state_at(&feed.flows, p_out, feed.phase, t, feed.vf);
                let q = th.enthalpy(&out)? - h_in;
                (out, q)
            }
            (None, Some(&q)) => (
                th.with_enthalpy(feed.flows.clone(), p_out, feed.phase, h_in + q, feed.t)?,
                q,
            ),
            (None, None) => {
                return Err(OpError::Param {
                    name: "T_out".into(),
                    reason: "or `duty` must be given".into(),
                })
            }
        };
        let t_out = out.t;
        Ok(Evaluated {
            outlets: vec![out],
            results: vec![("duty", duty), ("T_out", t_out), ("heat_out", -duty)],
            named: vec![],
        })
    }
}

/// A compressor or blower of a gas: to an outlet pressure (or a pressure ratio) with an
/// isentropic efficiency. The isentropic outlet keeps the inlet's entropy at the outlet
/// pressure; the work is the isentropic enthalpy rise over the efficiency.
struct Compressor;

impl UnitModel for Compressor {
    fn evaluate(&self, i: &[&StreamState], p: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let feed = i[0];
        let p_out = match (p.get("P_out"), p.get("ratio")) {
            (Some(&v), _) => v,
            (None, Some(&r)) => r * feed.p,
            (None, None) => {
                return Err(OpError::Param {
                    name: "P_out".into(),
                    reason: "or `ratio` must be given".into(),
                })
            }
        };
        let eff = param(p, "efficiency")?;
        if !(eff > 0.0 && eff <= 1.0) {
            return Err(OpError::Param {
                name: "efficiency".into(),
                reason: format!("is {eff}, outside (0, 1]"),
            });
        }
        if p_out.is_nan() || p_out < feed.p {
            return Err(OpError::Param {
                name: "P_out".into(),
                reason: format!(
                    "({p_out} Pa) is below the inlet pressure ({} Pa): a compressor raises the pressure",
                    feed.p
                ),
            });
        }
        if feed.phase != super::Phase::Vapour {
            return Err(OpError::Failed(format!(
                "a compressor takes a gas, and this feed is {}: a liquid is raised in pressure by a `Pump`",
                feed.phase.name()
            )));
        }
        let h_in = th.enthalpy_flow(&feed.flows, feed.t)?;
        let s_in = th.entropy_flow(&feed.flows, feed.t, feed.p)?;
        let t_s = th.temperature_at_entropy(&feed.flows, p_out, s_in, feed.t)?;
        let work = (th.enthalpy_flow(&feed.flows, t_s)? - h_in) / eff;
        let t_out = th.temperature(&feed.flows, h_in + work, t_s)?;
        Ok(Evaluated {
            outlets: vec![StreamState::gas(feed.flows.clone(), t_out, p_out)],
            // Its energy outlet carries the power it delivers: minus the work it takes.
            results: vec![
                ("work", work),
                ("T_out", t_out),
                ("T_isentropic", t_s),
                ("power", -work),
            ],
            named: vec![],
        })
    }
}

/// A counter-current two-stream exchanger, by one outlet temperature, the duty, or UA (with
/// the log-mean temperature difference). A temperature cross (at either end the hot stream
/// not hotter than the cold one) is an error that gives both temperatures.
struct HeatExchanger;

/// Both outlets and the LMTD of an exchanger moving duty `q` from hot to cold.
struct Exchange {
    hot: StreamState,
    cold: StreamState,
    lmtd: f64,
}

impl HeatExchanger {
    fn at_duty(
        hot: &StreamState,
        cold: &StreamState,
        q: f64,
        pressures: (f64, f64),
        th: &Thermo,
    ) -> Result<Exchange, OpError> {
        let hot_out = th.with_enthalpy(
            hot.flows.clone(),
            pressures.0,
            hot.phase,
            th.enthalpy(hot)? - q,
            hot.t,
        )?;
        let cold_out = th.with_enthalpy(
            cold.flows.clone(),
            pressures.1,
            cold.phase,
            th.enthalpy(cold)? + q,
            cold.t,
        )?;
        let (th_out, tc_out) = (hot_out.t, cold_out.t);
        let d1 = hot.t - tc_out;
        let d2 = th_out - cold.t;
        if q > 0.0 && (d1 <= 0.0 || d2 <= 0.0) {
            return Err(OpError::Failed(format!(
                "temperature cross: the hot side goes from {:.2} K to {:.2} K and the cold side from {:.2} K to {:.2} K; at each end of a counter-current exchanger the hot stream must stay hotter",
                hot.t, th_out, cold.t, tc_out
            )));
        }
        let lmtd = if (d1 - d2).abs() < 1e-9 * d1.abs().max(1e-300) {
            d1
        } else {
            (d1 - d2) / (d1 / d2).ln()
        };
        Ok(Exchange {
            hot: hot_out,
            cold: cold_out,
            lmtd,
        })
    }

    /// The duty at which `UA * LMTD` equals the duty: `UA * LMTD(q) - q` falls from positive
    /// to negative on (0, q_max), the largest duty without a cross; bisection.
    fn duty_for_ua(
        hot: &StreamState,
        cold: &StreamState,
        ua: f64,
        pressures: (f64, f64),
        th: &Thermo,
    ) -> Result<f64, OpError> {
        let q_hot = th.enthalpy(hot)?
            - th.enthalpy(&th.state_at(&hot.flows, pressures.0, hot.phase, cold.t, 0.0))?;
        let q_cold = th.enthalpy(&th.state_at(&cold.flows, pressures.1, cold.phase, hot.t, 1.0))?
            - th.enthalpy(cold)?;
        let q_max = q_hot.min(q_cold);
        let (mut lo, mut hi) = (0.0, q_max * (1.0 - 1e-12));
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            let x = Self::at_duty(hot, cold, mid, pressures, th)?;
            if ua * x.lmtd > mid {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo <= 1e-12 * q_max.abs().max(1e-300) {
                break;
            }
        }
        Ok(0.5 * (lo + hi))
    }
}

impl UnitModel for HeatExchanger {
    fn evaluate(&self, i: &[&StreamState], p: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let (hot, cold) = (i[0], i[1]);
        let pressures = (
            after_drop(hot.p, p, "hot_dp")?,
            after_drop(cold.p, p, "cold_dp")?,
        );
        if hot.t <= cold.t {
            return Err(OpError::Failed(format!(
                "the hot inlet ({:.2} K) is not hotter than the cold inlet ({:.2} K)",
                hot.t, cold.t
            )));
        }
        let q = if let Some(&t) = p.get("hot_T_out") {
            th.enthalpy(hot)?
                - th.enthalpy(&th.state_at(&hot.flows, pressures.0, hot.phase, t, hot.vf))?
        } else if let Some(&t) = p.get("cold_T_out") {
            th.enthalpy(&th.state_at(&cold.flows, pressures.1, cold.phase, t, cold.vf))?
                - th.enthalpy(cold)?
        } else if let Some(&q) = p.get("duty") {
            q
        } else if let Some(&ua) = p.get("UA") {
            if ua.is_nan() || ua < 0.0 {
                return Err(OpError::Param {
                    name: "UA".into(),
                    reason: format!("is {ua}, below 0"),
                });
            }
            Self::duty_for_ua(hot, cold, ua, pressures, th)?
        } else {
            return Err(OpError::Param {
                name: "duty".into(),
                reason: "or `hot_T_out`, `cold_T_out` or `UA` must be given".into(),
            });
        };
        if q < 0.0 {
            return Err(OpError::Failed(format!(
                "the duty asked for ({q:.6e} W) would move heat from the cold stream ({:.2} K) to the hot one ({:.2} K)",
                cold.t, hot.t
            )));
        }
        let x = Self::at_duty(hot, cold, q, pressures, th)?;
        let ua = if x.lmtd > 0.0 { q / x.lmtd } else { 0.0 };
        let results = vec![
            ("duty", q),
            ("hot_T_out", x.hot.t),
            ("cold_T_out", x.cold.t),
            ("UA", ua),
            ("LMTD", x.lmtd),
        ];
        Ok(Evaluated {
            outlets: vec![x.hot, x.cold],
            results,
            named: vec![],
        })
    }
}

/// Adiabatic mixer at the lowest inlet pressure.
struct Mixer;

impl UnitModel for Mixer {
    fn evaluate(&self, i: &[&StreamState], _: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let n = i[0].flows.len();
        let mut flows = vec![0.0; n];
        let mut h = 0.0;
        let mut p = f64::INFINITY;
        let mut guess = 0.0;
        let mut total = 0.0;
        let phase = mixed_phase(i)?;
        for s in i {
            for (a, b) in flows.iter_mut().zip(&s.flows) {
                *a += b;
            }
            h += th.enthalpy(s)?;
            let m = s.total();
            if m > 0.0 {
                p = p.min(s.p);
                guess += m * s.t;
                total += m;
            }
        }
        if total == 0.0 {
            p = i.iter().map(|s| s.p).fold(f64::INFINITY, f64::min);
            guess = i[0].t;
        } else {
            guess /= total;
        }
        let (flows, phase) = match phase {
            Phase::Liquid | Phase::Water => {
                let flows = th.react_liquid(flows);
                let phase = th.liquid_phase(&flows);
                (flows, phase)
            }
            Phase::Vapour => (flows, Phase::Vapour),
        };
        let out = th.with_enthalpy(flows, p, phase, h, guess)?;
        Ok(Evaluated {
            outlets: vec![out],
            results: vec![],
            named: vec![],
        })
    }
}

/// The phase of a mixture of streams: gases give a gas (steam joins them as a gas), liquids
/// and liquid water a liquid (pure water stays water by IAPWS-IF97); a gas and a liquid
/// together would need phase equilibrium, which no unit here computes.
fn mixed_phase(i: &[&StreamState]) -> Result<Phase, OpError> {
    let flowing: Vec<&&StreamState> = i.iter().filter(|s| s.total() > 0.0).collect();
    let Some(first) = flowing.first() else {
        return Ok(i[0].phase);
    };
    let gas = |s: &StreamState| s.phase == Phase::Vapour || s.phase == Phase::Water && s.vf >= 1.0;
    let liquid =
        |s: &StreamState| s.phase == Phase::Liquid || s.phase == Phase::Water && s.vf <= 0.0;
    if flowing.iter().all(|s| s.phase == Phase::Water) {
        Ok(Phase::Water)
    } else if flowing.iter().all(|s| gas(s)) {
        Ok(Phase::Vapour)
    } else if flowing.iter().all(|s| liquid(s)) {
        Ok(Phase::Liquid)
    } else {
        let g = flowing.iter().position(|s| gas(s)).unwrap_or(0);
        let l = flowing.iter().position(|s| !gas(s)).unwrap_or(0);
        let _ = first;
        Err(OpError::Failed(format!(
            "a gas (inlet {}) and a liquid (inlet {}) cannot be mixed here: that needs phase equilibrium, which the backend does not compute",
            g + 1,
            l + 1
        )))
    }
}

/// A splitter: `fraction_a` of every component flow to outlet `a`, the rest to `b`.
struct Splitter;

impl UnitModel for Splitter {
    fn evaluate(&self, i: &[&StreamState], p: &Params, _: &Thermo) -> Result<Evaluated, OpError> {
        let feed = i[0];
        let mut shortfall = 0.0;
        let f = match (p.get("fraction_a"), p.get("flow_a")) {
            (Some(&f), _) => {
                if !(0.0..=1.0).contains(&f) {
                    return Err(OpError::Param {
                        name: "fraction_a".into(),
                        reason: format!("is {f}, outside [0, 1]"),
                    });
                }
                f
            }
            (None, Some(&q)) => {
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
            (None, None) => {
                return Err(OpError::Param {
                    name: "fraction_a".into(),
                    reason: "or `flow_a` must be given".into(),
                })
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
            results: vec![("fraction_a", f), ("shortfall", shortfall)],
            named: vec![],
        })
    }
}

/// A splitter with any number of outlets: `fractions[k]` of every component flow to outlet `k`
/// (one fraction per outlet, each in [0, 1], summing to 1).
struct MultiSplitter;

impl UnitModel for MultiSplitter {
    fn evaluate(&self, i: &[&StreamState], p: &Params, _: &Thermo) -> Result<Evaluated, OpError> {
        let feed = i[0];
        let fractions = vector(p, "fractions");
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
            named: vec![],
        })
    }
}

/// A parameter given as a list (`fractions: [0.2, 0.3, 0.5]`): `name[0]`, `name[1]`, ... as the
/// solver passes them.
fn vector(p: &Params, name: &str) -> Vec<f64> {
    let v: Vec<f64> = (0..)
        .map_while(|k| p.get(&format!("{name}[{k}]")).copied())
        .collect();
    if v.is_empty() {
        p.get(name).copied().into_iter().collect()
    } else {
        v
    }
}

/// A sulfur furnace: all the sulfur of both inlets burns to SO2 (S + O2 -> SO2) with the air's
/// oxygen, adiabatically but for `heat_loss`; the gas leaves at the air's pressure. Not enough
/// oxygen is an error; `excess_O2` is the oxygen left over the oxygen burnt.
struct SulfurBurner;

impl UnitModel for SulfurBurner {
    fn evaluate(&self, i: &[&StreamState], p: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let find = |name: &'static str| {
            th.species
                .iter()
                .position(|s| s.name == name)
                .ok_or(OpError::MissingComponent { component: name })
        };
        let (s, o2, so2) = (find("S")?, find("O2")?, find("SO2")?);
        let (air, sulfur) = (i[0], i[1]);
        let mut n: Vec<f64> = air
            .flows
            .iter()
            .zip(&sulfur.flows)
            .map(|(a, b)| a + b)
            .collect();
        let burnt = n[s];
        if n[o2] < burnt {
            return Err(OpError::Failed(format!(
                "not enough oxygen: {:.6} mol/s of O2 for {:.6} mol/s of sulfur",
                n[o2], burnt
            )));
        }
        let heat_loss = p.get("heat_loss").copied().unwrap_or(0.0);
        let h = th.enthalpy(air)? + th.enthalpy(sulfur)? - heat_loss;
        n[s] = 0.0;
        n[o2] -= burnt;
        n[so2] += burnt;
        let t = th.temperature(&n, h, air.t.max(sulfur.t) + 500.0)?;
        let excess = if burnt > 0.0 {
            n[o2] / burnt
        } else {
            f64::INFINITY
        };
        Ok(Evaluated {
            outlets: vec![StreamState::gas(n, t, air.p)],
            results: vec![("T_out", t), ("excess_O2", excess)],
            named: vec![],
        })
    }
}

/// The species of SO2 + 1/2 O2 = SO3, by component index.
struct Oxidation<'a> {
    so2: usize,
    o2: usize,
    so3: usize,
    th: &'a Thermo,
}

impl<'a> Oxidation<'a> {
    fn new(th: &'a Thermo) -> Result<Oxidation<'a>, OpError> {
        let find = |name: &'static str| {
            th.species
                .iter()
                .position(|s| s.name == name)
                .ok_or(OpError::MissingComponent { component: name })
        };
        Ok(Oxidation {
            so2: find("SO2")?,
            o2: find("O2")?,
            so3: find("SO3")?,
            th,
        })
    }

    fn sp(&self, i: usize) -> &Species {
        &self.th.species[i]
    }

    /// The total flow of the gases: partial pressures are over the gas phase alone.
    fn gas_total(&self, n: &[f64]) -> f64 {
        self.th
            .species
            .iter()
            .zip(n)
            .filter(|(s, _)| s.is_gas())
            .map(|(_, x)| x)
            .sum()
    }

    /// ln K of SO2 + 1/2 O2 = SO3 at `t`, standard state 1 bar.
    fn ln_k(&self, t: f64) -> Result<f64, OpError> {
        let dg = self.sp(self.so3).g(t)? - self.sp(self.so2).g(t)? - 0.5 * self.sp(self.o2).g(t)?;
        Ok(-dg / (R * t))
    }

    /// Flows after extent `x` (mol/s) of the reaction.
    fn advance(&self, n0: &[f64], x: f64) -> Vec<f64> {
        let mut n = n0.to_vec();
        n[self.so2] -= x;
        n[self.o2] -= 0.5 * x;
        n[self.so3] += x;
        // The limiting species ends at zero, not at a rounding error below it.
        for k in [self.so2, self.o2, self.so3] {
            if n[k] < 0.0 && n[k] > -1e-12 * n0.iter().sum::<f64>().max(1e-300) {
                n[k] = 0.0;
            }
        }
        n
    }

    /// The extents the feed allows: SO3 all back to SO2, or the limiting reactant used up.
    fn extent_bounds(&self, n0: &[f64]) -> (f64, f64) {
        (-n0[self.so3], n0[self.so2].min(2.0 * n0[self.o2]))
    }

    /// ln K - ln Q at extent `x`, adiabatic from `feed` (Q on partial pressures over 1 bar).
    fn gap(&self, feed: &StreamState, h: f64, x: f64, t_guess: &mut f64) -> Result<f64, OpError> {
        let n = self.advance(&feed.flows, x);
        let t = self.th.temperature(&n, h, *t_guess)?;
        *t_guess = t;
        let total = self.gas_total(&n);
        let y = |k: usize| n[k] / total;
        let ln_q = y(self.so3).ln()
            - y(self.so2).ln()
            - 0.5 * y(self.o2).ln()
            - 0.5 * (feed.p / P_STANDARD).ln();
        Ok(self.ln_k(t)? - ln_q)
    }

    /// ln K - ln Q at extent `x` and its derivative in `x`: along the adiabat
    /// `dT/dx = -dH_r / Cp`, `d ln K / dT = dH_r / (R T^2)` (van 't Hoff, exact for these data),
    /// and `d ln Q / dx = 1/n_SO3 + 1/n_SO2 + 1/(4 n_O2) - 1/(4 n_gas)`.
    fn gap_slope(
        &self,
        feed: &StreamState,
        h: f64,
        x: f64,
        t_guess: &mut f64,
    ) -> Result<(f64, f64), OpError> {
        let g = self.gap(feed, h, x, t_guess)?;
        let t = *t_guess;
        let n = self.advance(&feed.flows, x);
        let dh = self.sp(self.so3).h(t)? - self.sp(self.so2).h(t)? - 0.5 * self.sp(self.o2).h(t)?;
        let cp = self.th.cp_flow(&n, t)?;
        let total = self.gas_total(&n);
        let dlnq = 1.0 / n[self.so3] + 1.0 / n[self.so2] + 0.25 / n[self.o2] - 0.25 / total;
        Ok((g, -dh * dh / (R * t * t * cp) - dlnq))
    }

    /// The adiabatic equilibrium extent: the root of ln K - ln Q, which decreases strictly in
    /// the extent (Q rises and, the reaction being exothermic, K falls) and is infinite at both
    /// ends of the allowed extents. Newton's method with its exact slope, kept inside a bracket
    /// that every evaluation narrows (bisection when a step would leave it), down to a few
    /// units in the last place of the extent: a kinetic bed integrates towards this extent,
    /// and its error shows as a bias that grows as the bed nears equilibrium.
    fn equilibrium(&self, feed: &StreamState, h: f64) -> Result<f64, OpError> {
        let (mut lo, mut hi) = self.extent_bounds(&feed.flows);
        if hi - lo <= 0.0 {
            return Ok(0.0);
        }
        let xtol = |lo: f64, hi: f64| 4.0 * f64::EPSILON * lo.abs().max(hi.abs()) + 1e-300;
        let mut t = feed.t;
        let mut x = 0.5 * (lo + hi);
        for _ in 0..300 {
            let (g, slope) = self.gap_slope(feed, h, x, &mut t)?;
            if g == 0.0 {
                return Ok(x);
            }
            if g > 0.0 {
                lo = x;
            } else {
                hi = x;
            }
            if hi - lo <= xtol(lo, hi) {
                break;
            }
            let newton = x - g / slope;
            let next = if newton.is_finite() && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            if (next - x).abs() <= xtol(lo, hi) {
                // The step is below the resolution of the extent: the root is found.
                return Ok(next);
            }
            x = next;
        }
        Ok(0.5 * (lo + hi))
    }
}

/// The results every bed reports: its conversion of SO2 and outlet temperature.
fn bed_result(ox: &Oxidation, feed: &StreamState, x: f64, h: f64) -> Result<Evaluated, OpError> {
    let n = ox.advance(&feed.flows, x);
    let t = ox.th.temperature(&n, h, feed.t)?;
    let conversion = if feed.flows[ox.so2] > 0.0 {
        x / feed.flows[ox.so2]
    } else {
        0.0
    };
    Ok(Evaluated {
        outlets: vec![StreamState::gas(n, t, feed.p)],
        results: vec![("conversion", conversion), ("T_out", t)],
        named: vec![],
    })
}

/// An adiabatic catalytic bed run to the SO2 oxidation equilibrium.
struct EquilibriumBed;

impl UnitModel for EquilibriumBed {
    fn evaluate(&self, i: &[&StreamState], _: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let ox = Oxidation::new(th)?;
        let feed = i[0];
        let h = th.enthalpy_flow(&feed.flows, feed.t)?;
        let x = ox.equilibrium(feed, h)?;
        bed_result(&ox, feed, x, h)
    }
}

/// Pre-exponential and activation terms of the Eklund-type rate on V2O5 catalyst:
/// `ln k1 = 12.07 - 31000 / (1.987 T)`, k1 in mol/(g s atm^1.5) (Eklund 1956, as used in
/// public converter models; see the engineering notes of the repository's design).
const EKLUND_LN_A: f64 = 12.07;
const EKLUND_E_OVER_R: f64 = 31000.0 / 1.987;
const ATM: f64 = 101_325.0;

/// An adiabatic packed bed with the Eklund-type rate
/// `r = a k1 (pSO2 pO2 - pSO3 sqrt(pO2) / Kp) / sqrt(pSO2)` (atm, mol per gram of catalyst per
/// second), whose reverse term uses the equilibrium constant of the same data so that a long
/// bed approaches the equilibrium bed. The rate is integrated along the catalyst volume in
/// `y = -ln((x_eq - x) / (x_eq - x_0))`, the logarithm of the distance to the adiabatic
/// equilibrium extent, which stays smooth where `dx/dV` vanishes; adaptive Dormand-Prince 5(4)
/// steps to 1e-10 in `y`.
struct KineticBed;

impl UnitModel for KineticBed {
    fn evaluate(&self, i: &[&StreamState], p: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let ox = Oxidation::new(th)?;
        let feed = i[0];
        let activity = param(p, "activity")?;
        let volume = param(p, "catalyst")?;
        let rho = param(p, "bulk_density")?;
        for (name, v) in [
            ("activity", activity),
            ("catalyst", volume),
            ("bulk_density", rho),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(OpError::Param {
                    name: name.into(),
                    reason: format!("is {v}, but must be a finite number >= 0"),
                });
            }
        }
        let h = th.enthalpy_flow(&feed.flows, feed.t)?;
        let x_eq = ox.equilibrium(feed, h)?;
        let mut res = {
            let x0 = 0.0;
            let span = x_eq - x0;
            if span.abs() <= 1e-14 * feed.total() || activity * volume * rho == 0.0 {
                bed_result(&ox, feed, 0.0, h)?
            } else {
                let t_guess = std::cell::Cell::new(feed.t);
                // dy/dV = rho a r(x) / (x_eq - x), with x = x_eq - span e^-y.
                let mut rhs = |y: f64| -> Result<f64, OpError> {
                    let gap = span * (-y).exp();
                    let x = x_eq - gap;
                    let n = ox.advance(&feed.flows, x);
                    let t = th.temperature(&n, h, t_guess.get())?;
                    t_guess.set(t);
                    let total = ox.gas_total(&n);
                    let pa = |k: usize| n[k] / total * feed.p / ATM;
                    let (p2, po, p3) = (pa(ox.so2), pa(ox.o2), pa(ox.so3));
                    let k1 = (EKLUND_LN_A - EKLUND_E_OVER_R / t).exp();
                    let kp_atm = (ox.ln_k(t)? + 0.5 * (ATM / P_STANDARD).ln()).exp();
                    // per gram per second, per m^3 of bed: * rho [kg/m^3] * 1000 g/kg
                    let r = if p2 > 0.0 {
                        k1 * (p2 * po - p3 * po.sqrt() / kp_atm) / p2.sqrt()
                    } else {
                        0.0
                    };
                    let dxdv = activity * rho * 1000.0 * r;
                    Ok(if gap.abs() > 0.0 { dxdv / gap } else { 0.0 })
                };
                // A bed that reaches its equilibrium within 90 % of its catalyst even by a
                // loose integration (1e-6 in `y`, whose error moves that point by far less
                // than the other 10 %) surely reaches it by its end: its outlet is the
                // equilibrium extent, whatever the path, found with a tenth of the steps. Any
                // other bed is integrated to the full tolerance.
                let y = match integrate(&mut rhs, 0.9 * volume, 1e-6, Y_EQUILIBRIUM) {
                    Ok(y) if y.is_infinite() => y,
                    _ => {
                        t_guess.set(feed.t);
                        integrate(&mut rhs, volume, 1e-10, Y_EQUILIBRIUM)?
                    }
                };
                bed_result(&ox, feed, x_eq - span * (-y).exp(), h)?
            }
        };
        let conv = res.results[0].1;
        let eq_conv = if feed.flows[ox.so2] > 0.0 {
            x_eq / feed.flows[ox.so2]
        } else {
            0.0
        };
        res.results.push(("equilibrium_conversion", eq_conv));
        res.results
            .push(("approach", if eq_conv > 0.0 { conv / eq_conv } else { 1.0 }));
        Ok(res)
    }
}

/// `y` at which a bed counts as at equilibrium: within e^-12 (6e-6) of the way from the inlet
/// extent to the equilibrium one, which the rest of the bed only approaches further. Closer
/// in, the driving force `1 - Q / K` is so small that rounding in the rate shows (at e^-15 it
/// is 1e-5 of it), and adaptive steps would shrink without end.
const Y_EQUILIBRIUM: f64 = 12.0;

/// Integrates `dy/dV = f(y)` from `y(0) = 0` to `V = end` (or until `y` reaches `y_max`) with
/// the adaptive Dormand-Prince 5(4) pair (Dormand & Prince 1980; first same as last), to the
/// absolute tolerance `tol` in `y`. At 1e-10 it takes about a twentieth of the steps of the
/// Bogacki-Shampine 3(2) pair it replaced, for the same outlet to 1e-10.
fn integrate(
    f: &mut dyn FnMut(f64) -> Result<f64, OpError>,
    end: f64,
    tol: f64,
    y_max: f64,
) -> Result<f64, OpError> {
    const A21: f64 = 1.0 / 5.0;
    const A31: f64 = 3.0 / 40.0;
    const A32: f64 = 9.0 / 40.0;
    const A41: f64 = 44.0 / 45.0;
    const A42: f64 = -56.0 / 15.0;
    const A43: f64 = 32.0 / 9.0;
    const A51: f64 = 19372.0 / 6561.0;
    const A52: f64 = -25360.0 / 2187.0;
    const A53: f64 = 64448.0 / 6561.0;
    const A54: f64 = -212.0 / 729.0;
    const A61: f64 = 9017.0 / 3168.0;
    const A62: f64 = -355.0 / 33.0;
    const A63: f64 = 46732.0 / 5247.0;
    const A64: f64 = 49.0 / 176.0;
    const A65: f64 = -5103.0 / 18656.0;
    const B1: f64 = 35.0 / 384.0;
    const B3: f64 = 500.0 / 1113.0;
    const B4: f64 = 125.0 / 192.0;
    const B5: f64 = -2187.0 / 6784.0;
    const B6: f64 = 11.0 / 84.0;
    // The fifth-order weights minus the fourth-order ones.
    const E1: f64 = 71.0 / 57600.0;
    const E3: f64 = -71.0 / 16695.0;
    const E4: f64 = 71.0 / 1920.0;
    const E5: f64 = -17253.0 / 339200.0;
    const E6: f64 = 22.0 / 525.0;
    const E7: f64 = -1.0 / 40.0;
    let mut v = 0.0;
    let mut y = 0.0;
    let mut k1 = f(y)?;
    let mut h = if k1 > 0.0 { (0.05 / k1).min(end) } else { end };
    for _ in 0..1_000_000 {
        // Past `y_max` the bed is at equilibrium: the outlet is the equilibrium extent.
        if y >= y_max {
            return Ok(f64::INFINITY);
        }
        if v >= end {
            return Ok(y);
        }
        h = h.min(end - v);
        let k2 = f(y + h * A21 * k1)?;
        let k3 = f(y + h * (A31 * k1 + A32 * k2))?;
        let k4 = f(y + h * (A41 * k1 + A42 * k2 + A43 * k3))?;
        let k5 = f(y + h * (A51 * k1 + A52 * k2 + A53 * k3 + A54 * k4))?;
        let k6 = f(y + h * (A61 * k1 + A62 * k2 + A63 * k3 + A64 * k4 + A65 * k5))?;
        let y_new = y + h * (B1 * k1 + B3 * k3 + B4 * k4 + B5 * k5 + B6 * k6);
        let k7 = f(y_new)?;
        let err = (h * (E1 * k1 + E3 * k3 + E4 * k4 + E5 * k5 + E6 * k6 + E7 * k7)).abs();
        if err <= tol || h <= 1e-12 * end {
            v += h;
            y = y_new;
            k1 = k7;
        }
        let factor = if err > 0.0 {
            0.9 * (tol / err).powf(0.2)
        } else {
            5.0
        };
        h *= factor.clamp(0.2, 5.0);
    }
    Err(OpError::Failed(
        "the bed's rate integration did not finish in 1,000,000 steps".into(),
    ))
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
