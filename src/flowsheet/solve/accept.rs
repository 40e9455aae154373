//! The acceptance test of a converged state, whatever accelerator reached it: a residual below
//! the tolerance says only that the last pass changed the tears little, which a loop whose
//! flows grow without bound also satisfies (relatively). A state is converged only when it is
//! also physical and balanced:
//! - every stream finite, with flows that are not negative (beyond rounding) and a positive
//!   temperature and pressure, every block result and output finite;
//! - the flowsheet's mass balance closed: what its feeds bring leaves by its products;
//! - every block's mass balance and (when every component's formula can be read) its element
//!   balances closed.
//!
//! Balances are closed to a tolerance relative to what the feeds bring (mass, or atoms of
//! each element), not to the size of the streams themselves: `1000 rtol`, at least 1e-6 and at
//! most 1e-2 of it (a tear converged to `rtol` leaves its consumer unbalanced by `rtol` of
//! the tear, and a recycle may carry many times the throughput).

use super::work::Work;
use crate::base::fmt::fmt_number;
use crate::flowsheet::FlowError;
use std::collections::BTreeMap;

/// The first failed test of the state in `w` with its outputs, or `None` when it passes.
pub(super) fn accept(w: &Work, outputs: &[(String, f64)]) -> Option<FlowError> {
    finite(w, outputs)
        .or_else(|| not_negative(w))
        .or_else(|| balances(w))
}

fn mass(w: &Work, s: usize) -> f64 {
    w.streams[s].mass_flow_of(w.th)
}

/// The block that computes stream `s`, if one does.
fn producer(w: &Work, s: usize) -> Option<usize> {
    w.ports.iter().position(|(_, outs)| outs.contains(&s))
}

/// Where a stream's value comes from, for messages: its block, or the stream itself.
fn at_stream(w: &Work, s: usize, e: FlowError) -> FlowError {
    match producer(w, s) {
        Some(b) => e.at(w.fs.blocks[b].span, "computed by this block"),
        None => e.at(w.fs.streams[s].span, "this stream"),
    }
}

fn finite(w: &Work, outputs: &[(String, f64)]) -> Option<FlowError> {
    for (s, st) in w.streams.iter().enumerate() {
        let name = &w.fs.streams[s].name;
        if let Some((i, x)) = st.flows.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            let c = &w.m.components[i].name;
            return Some(at_stream(
                w,
                s,
                FlowError::new(format!(
                    "the converged state is not finite: stream `{name}` carries {x} mol/s of `{c}`"
                )),
            ));
        }
        for (what, v) in [("temperature", st.t), ("pressure", st.p)] {
            if !(v.is_finite() && v > 0.0) {
                return Some(at_stream(
                    w,
                    s,
                    FlowError::new(format!(
                        "the converged state is not physical: stream `{name}` has {what} {v}"
                    )),
                ));
            }
        }
    }
    for (b, results) in w.results.iter().enumerate() {
        if let Some((i, v)) = results.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            let block = &w.fs.blocks[b];
            let field = w.layouts[b].results.get(i).map_or("?", String::as_str);
            return Some(
                FlowError::new(format!(
                    "the converged state is not finite: `{}.{field}` is {v}",
                    block.name
                ))
                .at(block.span, "this block"),
            );
        }
    }
    if let Some((name, v)) = outputs.iter().find(|(_, v)| !v.is_finite()) {
        return Some(
            FlowError::new(format!("output `{name}` is {v}, not a finite number")).note(
                "an output of zero over zero (a conversion of a feed without flow) is not a number",
            ),
        );
    }
    None
}

fn not_negative(w: &Work) -> Option<FlowError> {
    let total: f64 = feed_streams(w).map(|s| w.streams[s].total()).sum();
    let floor = -1e-12 * total.max(1e-300);
    for (s, st) in w.streams.iter().enumerate() {
        if let Some((i, x)) = st.flows.iter().enumerate().find(|(_, x)| **x < floor) {
            let name = &w.fs.streams[s].name;
            let c = &w.m.components[i].name;
            return Some(
                at_stream(
                    w,
                    s,
                    FlowError::new(format!(
                        "the converged state is not physical: stream `{name}` carries {} mol/s of `{c}`",
                        fmt_number(*x)
                    )),
                )
                .note("a flow cannot be negative"),
            );
        }
    }
    None
}

/// The material feeds of the flowsheet.
fn feed_streams<'w>(w: &'w Work) -> impl Iterator<Item = usize> + 'w {
    (0..w.streams.len()).filter(|&s| w.feeds[s].is_some())
}

/// The fraction of the throughput balances are closed to.
fn tolerance(w: &Work) -> f64 {
    (1e3 * w.opt.rtol).clamp(1e-6, 1e-2)
}

fn balances(w: &Work) -> Option<FlowError> {
    let tol = tolerance(w);
    let fed: f64 = feed_streams(w).map(|s| mass(w, s)).sum();
    let scale = tol * fed.max(1e-300);
    let consumed = |s: usize| w.ports.iter().any(|(ins, _)| ins.contains(&s));
    let energy = |s: usize| w.fs.streams[s].energy;
    // What leaves: the streams no block takes (their producer's products).
    let left: f64 = (0..w.streams.len())
        .filter(|&s| !consumed(s) && !energy(s) && w.feeds[s].is_none())
        .map(|s| mass(w, s))
        .sum();
    if (fed - left).abs() > scale {
        return Some(
            FlowError::new(format!(
                "the converged state is not balanced: {} kg/s enters by the feeds, {} kg/s leaves by the products",
                fmt_number(fed),
                fmt_number(left)
            ))
            .note(format!(
                "{} kg/s accumulates inside the flowsheet (or is made there); a recycle whose material cannot leave grows without bound",
                fmt_number(fed - left)
            )),
        );
    }
    let atoms = atoms(w);
    let fed_atoms: BTreeMap<&str, f64> = match &atoms {
        Some(a) => element_flows(w, a, feed_streams(w)),
        None => BTreeMap::new(),
    };
    for (b, (ins, outs)) in w.ports.iter().enumerate() {
        let block = &w.fs.blocks[b];
        let m_in: f64 = ins.iter().map(|&s| mass(w, s)).sum();
        let m_out: f64 = outs.iter().map(|&s| mass(w, s)).sum();
        if (m_in - m_out).abs() > scale {
            return Some(
                FlowError::new(format!(
                    "the converged state is not balanced: block `{}` takes {} kg/s and gives {} kg/s",
                    block.name,
                    fmt_number(m_in),
                    fmt_number(m_out)
                ))
                .at(block.span, "this block"),
            );
        }
        let Some(a) = &atoms else { continue };
        let e_in = element_flows(w, a, ins.iter().copied());
        let e_out = element_flows(w, a, outs.iter().copied());
        let all_fed: f64 = fed_atoms.values().sum();
        for el in e_in.keys().chain(e_out.keys()) {
            let (x, y) = (
                e_in.get(el).copied().unwrap_or(0.0),
                e_out.get(el).copied().unwrap_or(0.0),
            );
            // An element the feeds do not bring is measured against all the atoms they do.
            let fed = fed_atoms.get(el).copied().unwrap_or(all_fed);
            if (x - y).abs() > tol * fed.max(1e-300) {
                return Some(
                    FlowError::new(format!(
                        "the converged state is not balanced: block `{}` takes {} mol/s of {el} atoms and gives {} mol/s",
                        block.name,
                        fmt_number(x),
                        fmt_number(y)
                    ))
                    .at(block.span, "this block"),
                );
            }
        }
    }
    None
}

/// Each component's atoms by element, when every formula can be read.
fn atoms<'w>(w: &'w Work) -> Option<Vec<Vec<(&'w str, f64)>>> {
    w.m.components
        .iter()
        .map(|c| parse_formula(&c.formula))
        .collect()
}

/// Atom flows (mol/s) by element of streams `of`.
fn element_flows<'a>(
    w: &Work,
    atoms: &[Vec<(&'a str, f64)>],
    of: impl Iterator<Item = usize>,
) -> BTreeMap<&'a str, f64> {
    let mut out = BTreeMap::new();
    for s in of {
        for (n, a) in w.streams[s].flows.iter().zip(atoms) {
            for (el, k) in a {
                *out.entry(*el).or_insert(0.0) += n * k;
            }
        }
    }
    out
}

/// The atoms of a chemical formula (`H2SO4`, `Ca(OH)2`, `NaHSO3`) by element, or `None` when
/// it is not one.
pub fn parse_formula(f: &str) -> Option<Vec<(&str, f64)>> {
    fn group<'s>(
        b: &'s str,
        i: &mut usize,
        out: &mut Vec<(&'s str, f64)>,
        depth: usize,
    ) -> Option<()> {
        let bytes = b.as_bytes();
        while *i < bytes.len() {
            match bytes[*i] {
                b'(' if depth < 8 => {
                    *i += 1;
                    let mut inner = Vec::new();
                    group(b, i, &mut inner, depth + 1)?;
                    if bytes.get(*i) != Some(&b')') {
                        return None;
                    }
                    *i += 1;
                    let k = count(bytes, i);
                    out.extend(inner.into_iter().map(|(e, n)| (e, n * k)));
                }
                b')' => return Some(()),
                c if c.is_ascii_uppercase() => {
                    let start = *i;
                    *i += 1;
                    while *i < bytes.len() && bytes[*i].is_ascii_lowercase() {
                        *i += 1;
                    }
                    let el = &b[start..*i];
                    let k = count(bytes, i);
                    out.push((el, k));
                }
                _ => return None,
            }
        }
        Some(())
    }
    fn count(bytes: &[u8], i: &mut usize) -> f64 {
        let start = *i;
        while *i < bytes.len() && bytes[*i].is_ascii_digit() {
            *i += 1;
        }
        std::str::from_utf8(&bytes[start..*i])
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(1.0)
    }
    let mut out = Vec::new();
    let mut i = 0;
    group(f, &mut i, &mut out, 0)?;
    if i != f.len() || out.is_empty() {
        return None;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::parse_formula;

    #[test]
    fn formulas_are_read_by_element() {
        assert_eq!(
            parse_formula("H2SO4"),
            Some(vec![("H", 2.0), ("S", 1.0), ("O", 4.0)])
        );
        assert_eq!(
            parse_formula("NaHSO3"),
            Some(vec![("Na", 1.0), ("H", 1.0), ("S", 1.0), ("O", 3.0)])
        );
        assert_eq!(
            parse_formula("Ca(OH)2"),
            Some(vec![("Ca", 1.0), ("O", 2.0), ("H", 2.0)])
        );
        assert_eq!(parse_formula("S"), Some(vec![("S", 1.0)]));
        for bad in ["", "h2o", "H2)", "(H2", "H2O!", "air"] {
            assert_eq!(parse_formula(bad), None, "{bad}");
        }
    }
}
