//! "Did you mean" suggestions by edit distance.

/// Levenshtein distance over chars.
pub fn distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The candidate closest to `name`, if it is close enough to be a plausible typo (a third of
/// the length, at least one edit); ties go to the alphabetically first candidate so the choice
/// is deterministic.
pub fn closest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<String> {
    let limit = (name.chars().count() / 3).max(1);
    let lower = name.to_lowercase();
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        if c == name {
            continue;
        }
        let dist = if c.to_lowercase() == lower {
            0
        } else {
            distance(name, c)
        };
        if dist <= limit && best.is_none_or(|(bd, bc)| dist < bd || (dist == bd && c < bc)) {
            best = Some((dist, c));
        }
    }
    best.map(|(_, c)| c.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_counts_edits() {
        assert_eq!(distance("kitten", "sitting"), 3);
        assert_eq!(distance("", "abc"), 3);
        assert_eq!(distance("phi0", "phi0"), 0);
    }

    #[test]
    fn closest_prefers_small_edits() {
        assert_eq!(
            closest("phi_0", ["phi0", "beta", "initial"]).as_deref(),
            Some("phi0")
        );
        assert_eq!(closest("zzz", ["phi0", "beta"]), None);
    }
}
