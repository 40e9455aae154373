//! The language tour in README.md stays true: every `aro` code block parses.

#[test]
fn readme_examples_parse() {
    let text = std::fs::read_to_string("README.md").expect("README.md");
    let mut blocks = Vec::new();
    let mut current: Option<String> = None;
    for line in text.lines() {
        match (&mut current, line.trim_start()) {
            (None, l) if l.starts_with("```aro") => current = Some(String::new()),
            (Some(b), l) if l.starts_with("```") => {
                blocks.push(std::mem::take(b));
                current = None;
            }
            (Some(b), _) => {
                b.push_str(line);
                b.push('\n');
            }
            _ => {}
        }
    }
    assert!(blocks.len() >= 4, "found {} aro blocks", blocks.len());
    for b in &blocks {
        if let Err(e) = aro::syntax::parse(0, b) {
            panic!("a README example does not parse: {e:?}\n{b}");
        }
    }
}
