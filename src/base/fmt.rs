//! Numbers and counts as messages and reports write them.

/// A number with six significant digits and no trailing zeros (`0.1`, `283.15`, `1e-7` as
/// `0.0000001`); infinities and NaN as Rust writes them.
pub fn fmt_number(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let digits = (6 - 1 - x.abs().log10().floor() as i32).clamp(0, 15) as usize;
    let s = format!("{x:.digits$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// Four significant digits without trailing zeros, in exponent form outside 1e-3..1e4 (`65.14`,
/// `1.235e4`); zero as `0`, infinities and NaN as Rust writes them.
pub fn fmt_four(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if !v.is_finite() {
        return format!("{v}");
    }
    let e = v.abs().log10().floor() as i32;
    if !(-3..4).contains(&e) {
        return format!("{v:.3e}");
    }
    let decimals = usize::try_from(3 - e).unwrap_or(0);
    let t = format!("{v:.decimals$}");
    if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t
    }
}

/// `1 state`, `2 states`.
/// A count with its thousands grouped: `10,000,000`.
pub fn fmt_count(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, ch) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(ch);
    }
    out
}

pub fn plural(n: usize, word: &str) -> String {
    if n == 1 {
        format!("1 {word}")
    } else {
        format!("{n} {word}s")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn six_significant_digits() {
        assert_eq!(fmt_number(283.15), "283.15");
        assert_eq!(fmt_number(1.0 / 3.0), "0.333333");
        assert_eq!(fmt_number(-0.0000001), "-0.0000001");
        assert_eq!(fmt_number(2000.0), "2000");
        assert_eq!(plural(1, "row"), "1 row");
        assert_eq!(plural(3, "row"), "3 rows");
        assert_eq!(fmt_count(10_000_000), "10,000,000");
        assert_eq!(fmt_count(999), "999");
        assert_eq!(fmt_count(1000), "1,000");
    }
}
