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
