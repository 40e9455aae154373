//! No input makes the front end or the flowsheet backend panic: mutated and truncated versions
//! of every shipped model (numbers made awkward for the flowsheets, which are then solved),
//! and random bytes, all go through parse, import resolution, checking and rendering.
//! The mutations come from a fixed-seed generator, so a failure reproduces.

mod common;

use std::path::{Path, PathBuf};

/// xorshift64*: small, deterministic, good enough to pick mutations.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

const TOKENS: &[&str] = &[
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ",",
    ";",
    ":",
    "=",
    "==",
    "<=",
    ">=",
    "+-",
    "..",
    "^",
    "'",
    "\"",
    "\n",
    " ",
    "-",
    "*",
    "/",
    ".*",
    "K",
    "degC",
    "kg/h",
    "m^(3/2)",
    "%",
    "0",
    "1e400",
    "-1",
    "x",
    "eye(2)",
    "sum(t in 1..3, t)",
    "system",
    "state",
    "input",
    "use",
    "const",
    "depends on",
    "in",
    "for t in 1..2:",
    "der(V)",
    "box(",
    "stdlib::mpc",
    "\u{e9}",
    "\u{1F600}",
    "\\",
    "/*",
    "//",
    "\t",
];

fn snap(s: &str, mut i: usize) -> usize {
    while i < s.len() && !s.is_char_boundary(i) {
        i += 1;
    }
    i.min(s.len())
}

fn mutate(src: &str, rng: &mut Rng) -> String {
    let mut s = src.to_string();
    for _ in 0..1 + rng.below(4) {
        let a = snap(&s, rng.below(s.len() + 1));
        let b = snap(&s, a + rng.below(40));
        match rng.below(6) {
            0 => s.replace_range(a..b, ""),
            1 => s.insert_str(a, TOKENS[rng.below(TOKENS.len())]),
            2 => {
                let piece = s[a..b].to_string();
                s.insert_str(a, &piece);
            }
            3 => s.truncate(a),
            4 => s.replace_range(a..b, TOKENS[rng.below(TOKENS.len())]),
            _ => {
                let lines: Vec<&str> = s.lines().collect();
                if lines.len() > 2 {
                    let (i, j) = (rng.below(lines.len()), rng.below(lines.len()));
                    let mut l: Vec<String> = lines.iter().map(|x| x.to_string()).collect();
                    l.swap(i, j);
                    s = l.join("\n");
                }
            }
        }
    }
    s
}

fn exercise(path: &Path, text: &str) {
    let (model, sources, errors) = common::check_text(path, text);
    let rendered = aro::diagnostics::render(&sources, &errors, false);
    let _ = aro::diagnostics::to_json(&sources, &errors);
    if errors.is_empty() {
        let _ = aro::ir::dump(&model).expect("serialises");
    } else {
        assert!(!rendered.is_empty(), "errors but nothing rendered");
    }
}

fn run_cases() {
    let mut inputs: Vec<(PathBuf, String)> = Vec::new();
    for dir in ["models", "stdlib", "tests/lower"] {
        for f in common::aro_files(dir) {
            let t = std::fs::read_to_string(&f).expect("readable");
            inputs.push((f, t));
        }
    }
    let mut rng = Rng(0x5EED_0A40);
    let mut cases = 0;
    for (path, text) in &inputs {
        for _ in 0..300 {
            let m = mutate(text, &mut rng);
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| exercise(path, &m)));
            assert!(
                r.is_ok(),
                "checking a mutation of {} panicked; input:\n{m}",
                path.display()
            );
            cases += 1;
        }
        // Every prefix at a coarse stride: truncated files.
        for cut in (0..text.len()).step_by(97) {
            let t = &text[..snap(text, cut)];
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| exercise(path, t)));
            assert!(
                r.is_ok(),
                "checking {} truncated at {cut} panicked",
                path.display()
            );
            cases += 1;
        }
    }
    for _ in 0..300 {
        let len = rng.below(400);
        let bytes: Vec<u8> = (0..len).map(|_| rng.next() as u8).collect();
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            exercise(Path::new("random.aro"), &text)
        }));
        assert!(r.is_ok(), "random input panicked: {bytes:?}");
        cases += 1;
    }
    assert!(cases > 3000, "only {cases} cases ran");
}

#[test]
fn mutated_and_random_inputs_never_panic() {
    // The CLI checks on a thread with a large stack; so does this test.
    let h = std::thread::Builder::new()
        .stack_size(256 << 20)
        .spawn(run_cases)
        .expect("thread");
    h.join().expect("no panic");
}

#[test]
fn pathological_nesting_and_chains_are_errors() {
    let h = std::thread::Builder::new()
        .stack_size(256 << 20)
        .spawn(|| {
            for src in [
                format!("const x = {}1{}\n", "(".repeat(5000), ")".repeat(5000)),
                format!("const x = {}\n", vec!["1"; 20_000].join(" + ")),
                format!("const x = 2{}\n", "^2".repeat(5000)),
                format!("const x = {}1\n", "-".repeat(20_000)),
            ] {
                let (_, sources, errors) = common::check_text(Path::new("deep.aro"), &src);
                let r = aro::diagnostics::render(&sources, &errors, false);
                assert!(
                    !errors.is_empty() || src.contains("---"),
                    "accepted: {}",
                    &src[..40]
                );
                let _ = r;
            }
        })
        .expect("thread");
    h.join().expect("no panic");
}

/// Replaces one number of `src` with an awkward value (zero, negative, tiny, huge).
fn mutate_number(src: &str, rng: &mut Rng) -> String {
    let starts: Vec<usize> = src
        .char_indices()
        .filter(|&(i, c)| {
            c.is_ascii_digit()
                && !src[..i]
                    .chars()
                    .next_back()
                    .is_some_and(|p| p.is_ascii_alphanumeric() || p == '.' || p == '_')
        })
        .map(|(i, _)| i)
        .collect();
    if starts.is_empty() {
        return src.to_string();
    }
    let at = starts[rng.below(starts.len())];
    let end = at
        + src[at..]
            .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e'))
            .unwrap_or(src.len() - at);
    let values = ["0", "1e-9", "1e9", "3.7", "0.999999", "1e30", "123456"];
    let neg = rng.below(4) == 0;
    format!(
        "{}{}{}{}",
        &src[..at],
        if neg { "-" } else { "" },
        values[rng.below(values.len())],
        &src[end..]
    )
}

fn run_flowsheet_cases() {
    let mut rng = Rng(0xF10E_5EED);
    let mut solved = 0;
    for path in [
        "models/converter.aro",
        "models/acid.aro",
        "tests/lower/flowsheet.aro",
        "tests/models/inert_recycle.aro",
    ] {
        let text = std::fs::read_to_string(path).expect("readable");
        for _ in 0..100 {
            let mut m = mutate_number(&text, &mut rng);
            if rng.below(3) == 0 {
                m = mutate_number(&m, &mut rng);
            }
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                let (model, _, errors) = common::check_text(Path::new(path), &m);
                if !errors.is_empty() {
                    return 0;
                }
                let mut n = 0;
                for run in aro::driver::flowsheet::run_flowsheets(&model) {
                    // A result says whether it converged, and one that did not says why.
                    if let Some(sol) = &run.solution {
                        assert_eq!(sol.converged, sol.error.is_none(), "{:?}", sol.error);
                        if sol.converged {
                            accepted(&model, &run.name, sol);
                        }
                    }
                    n += 1;
                }
                n
            }));
            match r {
                Ok(n) => solved += n,
                Err(_) => panic!("solving a mutation of {path} panicked; input:\n{m}"),
            }
        }
    }
    eprintln!("{solved} mutated flowsheets solved");
    assert!(solved > 100, "only {solved} flowsheets were solved");
}

/// What a converged result must be, checked here independently of the solver's own test:
/// finite streams without negative flows (beyond rounding), finite results and outputs, and
/// every block's mass balance closed to 1e-5 of what the feeds bring.
fn accepted(m: &aro::ir::Model, name: &str, sol: &aro::flowsheet::Solution) {
    let fs = m
        .flowsheets
        .iter()
        .find(|f| f.name == name)
        .expect("flowsheet");
    let fed: f64 = fs
        .streams
        .iter()
        .zip(&sol.streams)
        .filter(|(s, _)| s.feed.is_some())
        .map(|(_, st)| st.mass_flow(m))
        .sum();
    let molar: f64 = fs
        .streams
        .iter()
        .zip(&sol.streams)
        .filter(|(s, _)| s.feed.is_some())
        .map(|(_, st)| st.total())
        .sum();
    for st in &sol.streams {
        assert!(
            st.flows
                .iter()
                .all(|x| x.is_finite() && *x >= -1e-12 * molar),
            "{name}: {st:?}"
        );
        assert!(st.t.is_finite() && st.t > 0.0 && st.p.is_finite() && st.p > 0.0);
    }
    for (n, v) in &sol.outputs {
        assert!(v.is_finite(), "{name}: output {n} = {v}");
    }
    for (b, block) in fs.blocks.iter().enumerate() {
        assert!(
            sol.result_slots[b].iter().all(|v| v.is_finite()),
            "{name}.{}",
            block.name
        );
        let (inlets, outlets) = aro::flowsheet::units::ports(&m[block.unit]);
        let side = |ports: &[&str]| -> f64 {
            ports
                .iter()
                .flat_map(|p| &block.connections[*p])
                .map(|s| sol.streams[s.index].mass_flow(m))
                .sum()
        };
        let (a, z) = (side(&inlets), side(&outlets));
        assert!(
            (a - z).abs() <= 1e-5 * fed.max(1e-300),
            "{name}.{}: {a} kg/s in, {z} kg/s out (feeds {fed})",
            block.name
        );
    }
}

#[test]
fn flowsheets_with_awkward_numbers_end_in_a_result_or_an_error() {
    let h = std::thread::Builder::new()
        .stack_size(256 << 20)
        .spawn(run_flowsheet_cases)
        .expect("thread");
    h.join().expect("no panic");
}

#[test]
fn non_ascii_text_in_comments_and_strings_is_accepted() {
    let src = "const a = 3 /* 25 °C */ + 1 // été\nconst s = \"café\"\n/* over\n two lines µ */\nconst b = 2 K\n";
    let (_, sources, errors) = common::check_text(Path::new("comments.aro"), src);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    let (_, _, errors) = common::check_text(Path::new("name.aro"), "const a = 3 /* ok */ + café\n");
    assert!(
        errors[0].message.contains("found `é`"),
        "{}",
        errors[0].message
    );
}

/// Counts of what the fuzzer's cases reached.
#[derive(Default, Debug)]
struct Reached {
    cases: usize,
    checked: usize,
    lowered: usize,
    solved: usize,
}

/// A model small enough to lower and solve in a fuzz case: aro-MPC horizons up to 30 with up to
/// 6 states, problems with up to 100 variables and constraints of up to 100 rows.
fn small(m: &aro::ir::Model) -> bool {
    let ctl_ok = m.controllers.iter().all(|c| {
        c.control_horizon <= 30
            && c.prediction_horizon <= 30
            && m[c.system].states.size <= 6
            && m[c.system].inputs.size <= 6
    });
    let prob_ok = m.problems.iter().all(|p| {
        p.vars.iter().map(|v| v.size).sum::<usize>() <= 100
            && p.constraints.iter().all(|c| {
                c.loops
                    .iter()
                    .map(|l| (l.hi - l.lo + 1).max(0) as usize)
                    .product::<usize>()
                    <= 100
            })
    });
    // Sums that expand to at most 100,000 terms (the language allows ten million, which takes
    // minutes to lower: a case for a benchmark, not for a fuzz case).
    let terms_ok = m.problems.iter().all(|p| {
        let rows = |c: &aro::ir::Constraint| {
            c.loops
                .iter()
                .map(|l| (l.hi - l.lo + 1).max(1) as u64)
                .product::<u64>()
        };
        p.objective
            .as_ref()
            .is_none_or(|o| terms(&o.expr) <= 100_000)
            && p.constraints
                .iter()
                .all(|c| rows(c).saturating_mul(terms(&c.lhs) + terms(&c.rhs)) <= 100_000)
    });
    ctl_ok && prob_ok && terms_ok && m.uncertainty_sets.iter().all(|u| u.dim <= 100)
}

/// How many terms an expression expands to, its sums unrolled (an upper bound).
fn terms(e: &aro::ir::Expr) -> u64 {
    use aro::ir::Expr;
    match e {
        Expr::Sum { binder, body } => {
            ((binder.hi - binder.lo + 1).max(1) as u64).saturating_mul(terms(body))
        }
        Expr::Neg { arg } => terms(arg),
        Expr::Pow { base, .. } => terms(base),
        Expr::Add { lhs, rhs }
        | Expr::Sub { lhs, rhs }
        | Expr::Mul { lhs, rhs }
        | Expr::Div { lhs, rhs }
        | Expr::ElemMul { lhs, rhs }
        | Expr::ElemDiv { lhs, rhs } => terms(lhs).saturating_add(terms(rhs)),
        Expr::Call { args, .. } => args.iter().map(terms).fold(0, u64::saturating_add),
        _ => 1,
    }
}

/// One fuzz case: check; then dump, lower and, for small models, solve and certify every
/// robust controller and problem. Any outcome but a panic is fine.
fn fuzz_case(path: &Path, text: &str, reached: &mut Reached) {
    exercise(path, text);
    let (model, _, errors) = common::check_text(path, text);
    reached.cases += 1;
    if !errors.is_empty() {
        return;
    }
    reached.checked += 1;
    if !small(&model) {
        return;
    }
    let settings = aro::driver::Settings {
        memory_limit: 64.0 * (1u64 << 20) as f64,
        ..Default::default()
    };
    let Ok(ctls) = aro::driver::solve::controllers(&model, &settings) else {
        return;
    };
    let mut lowered = Vec::new();
    for (a, _) in &ctls {
        let _ = a.program.lower(Dualisation::Compact).dump();
        lowered.push(a);
    }
    let mut problems = Vec::new();
    for p in &model.problems {
        if let Ok(pp) = aro::robust::problem::lower_problem(&model, p) {
            let _ = pp.program.lower(Dualisation::Compact).dump();
            problems.push(pp);
        }
    }
    if !lowered.is_empty() || !problems.is_empty() {
        reached.lowered += 1;
    }
    for a in lowered {
        if let Ok((_, z, _)) = a.solve(Dualisation::Compact) {
            let _ = aro::robust::certify::certify(&a.program, &z);
            reached.solved += 1;
        }
    }
    for pp in problems {
        let (_, sol) = pp.solve(Dualisation::Compact);
        if sol.status == aro::conic::SolveStatus::Optimal {
            let _ = aro::robust::certify::certify(&pp.program, &sol.x[..pp.program.vars.len()]);
            reached.solved += 1;
        }
    }
}

use aro::robust::Dualisation;

/// A number from the environment, or `default`.
fn env_or(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// Runs fuzz cases for `budget` seconds on a thread with a large stack: `make` draws a case's
/// input, `run` runs it and counts what it reached in `state`. A case that panics fails the
/// test with its input, and so does one that runs longer than `limit` (a hang), which this
/// thread watches for. Returns the counts.
fn fuzz_for<S: Send + 'static>(
    budget: u64,
    limit: std::time::Duration,
    seed: u64,
    state: S,
    mut make: impl FnMut(&mut Rng) -> (PathBuf, String) + Send + 'static,
    run: impl Fn(&Path, &str, &mut S) + Send + 'static,
) -> S {
    use std::sync::{Arc, Mutex};
    use std::time::{Duration, Instant};
    // The case being run: (index, when it started, its input); the watchdog reads it.
    let current = Arc::new(Mutex::new((0usize, Instant::now(), String::new())));
    let done = Arc::new(Mutex::new(None::<Result<S, String>>));
    let (cur, fin) = (current.clone(), done.clone());
    let deadline = Instant::now() + Duration::from_secs(budget);
    let worker = std::thread::Builder::new()
        .stack_size(256 << 20)
        .spawn(move || {
            let mut rng = Rng(seed.max(1));
            let mut state = state;
            let mut k = 0usize;
            while Instant::now() < deadline {
                let (path, text) = make(&mut rng);
                if let Ok(mut c) = cur.lock() {
                    *c = (k, Instant::now(), text.clone());
                }
                let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    run(&path, &text, &mut state)
                }));
                if r.is_err() {
                    if let Ok(mut d) = fin.lock() {
                        *d = Some(Err(format!(
                            "case {k} (a mutation of {}) failed; input:\n{text}",
                            path.display()
                        )));
                    }
                    return;
                }
                k += 1;
            }
            if let Ok(mut d) = fin.lock() {
                *d = Some(Ok(state));
            }
        })
        .expect("thread");
    loop {
        std::thread::sleep(Duration::from_millis(200));
        if let Some(r) = done.lock().expect("lock").take() {
            let _ = worker.join();
            match r {
                Ok(state) => return state,
                Err(msg) => panic!("{msg}"),
            }
        }
        let c = current.lock().expect("lock");
        assert!(
            c.1.elapsed() < limit,
            "case {} has run for over {} s; input:\n{}",
            c.0,
            limit.as_secs(),
            c.2
        );
    }
}

/// Mutations of every model, standard-library file and test input, and random bytes, through
/// parse, check, lower and (small models) solve, for `ARO_FUZZ_SECONDS` (default 40) from seed
/// `ARO_FUZZ_SEED`: no panic, abort or hang (a case that takes over two minutes fails). Run it
/// for an hour with `ARO_FUZZ_SECONDS=3600 cargo test --release --test robustness fuzz --
/// --nocapture`; it prints how many cases reached each stage.
#[test]
fn fuzz_parse_check_lower_solve_for_a_time_budget() {
    let budget = env_or("ARO_FUZZ_SECONDS", 40);
    let seed = env_or("ARO_FUZZ_SEED", 0x0F0F_5EED);
    let mut inputs: Vec<(PathBuf, String)> = Vec::new();
    for dir in [
        "models",
        "stdlib",
        "tests/lower",
        "tests/conic",
        "tests/ui",
        "tests/models",
    ] {
        for f in common::aro_files(dir) {
            let t = std::fs::read_to_string(&f).expect("readable");
            inputs.push((f, t));
        }
    }
    let make = move |rng: &mut Rng| {
        if rng.below(20) == 0 {
            let len = rng.below(600);
            let bytes: Vec<u8> = (0..len).map(|_| rng.next() as u8).collect();
            (
                PathBuf::from("random.aro"),
                String::from_utf8_lossy(&bytes).into_owned(),
            )
        } else {
            let (p, t) = &inputs[rng.below(inputs.len())];
            let m = if rng.below(3) == 0 {
                mutate_number(t, rng)
            } else {
                mutate(t, rng)
            };
            (p.clone(), m)
        }
    };
    let reached = fuzz_for(
        budget,
        std::time::Duration::from_secs(120),
        seed,
        Reached::default(),
        make,
        fuzz_case,
    );
    eprintln!(
        "fuzz: {} cases in {budget} s from seed {seed}: {} checked, {} lowered, {} robust programs solved",
        reached.cases, reached.checked, reached.lowered, reached.solved
    );
    assert!(reached.cases > 500, "only {} cases ran", reached.cases);
    assert!(
        reached.lowered > 10,
        "only {} cases were lowered",
        reached.lowered
    );
}

/// Replaces the unit after one number of `src` with another unit, of the same dimension or
/// not (`kg/h` for `t/h`, `degC` for `K`, `bar` for `kPa`, `mol/s` for `K`).
fn mutate_unit(src: &str, rng: &mut Rng) -> String {
    const UNITS: [&str; 16] = [
        "K", "degC", "bar", "kPa", "Pa", "kg/h", "t/h", "kmol/h", "mol/s", "kg/s", "%", "MW", "kW",
        "m^3", "m", "s",
    ];
    let at: Vec<(usize, &str)> = UNITS
        .iter()
        .flat_map(|u| {
            let pat = format!(" {u}");
            src.match_indices(&pat)
                .filter(|(i, _)| src[..*i].ends_with(|c: char| c.is_ascii_digit()))
                .filter(|(i, m)| {
                    !src[i + m.len()..]
                        .starts_with(|c: char| c.is_ascii_alphanumeric() || c == '/' || c == '^')
                })
                .map(|(i, _)| (i + 1, *u))
                .collect::<Vec<_>>()
        })
        .collect();
    if at.is_empty() {
        return src.to_string();
    }
    let (i, u) = at[rng.below(at.len())];
    format!(
        "{}{}{}",
        &src[..i],
        UNITS[rng.below(UNITS.len())],
        &src[i + u.len()..]
    )
}

/// Counts of the flowsheet fuzz: cases, refused at check, flowsheets converged (each one
/// accepted by the independent test) and not converged (each with its reason).
#[derive(Default, Debug)]
struct FlowsheetsReached {
    cases: usize,
    refused: usize,
    converged: usize,
    failed: usize,
}

/// Every shipped flowsheet with one to three of its numbers or units mutated, checked and
/// solved, for `ARO_FLOWSHEET_FUZZ_SECONDS` (default 30) from seed `ARO_FUZZ_SEED`: every
/// flowsheet reported converged passes `accepted` (finite, no negative flow, every block
/// balanced), every one that did not converge says why, nothing panics or hangs (five minutes
/// a case at most). Run it for half an hour with `ARO_FLOWSHEET_FUZZ_SECONDS=1800 cargo test
/// --release --test robustness fuzz_flowsheets -- --nocapture`; it prints the counts.
#[test]
fn fuzz_flowsheets_numbers_and_units_for_a_time_budget() {
    let budget = env_or("ARO_FLOWSHEET_FUZZ_SECONDS", 30);
    let seed = env_or("ARO_FUZZ_SEED", 0x5EED_F10E);
    let mut inputs: Vec<(PathBuf, String)> = Vec::new();
    for dir in ["models", "tests/lower", "tests/models"] {
        for f in common::aro_files(dir) {
            let t = std::fs::read_to_string(&f).expect("readable");
            if t.contains("flowsheet ") {
                inputs.push((f, t));
            }
        }
    }
    assert!(inputs.len() >= 4, "{} flowsheet files", inputs.len());
    let make = move |rng: &mut Rng| {
        let (path, text) = &inputs[rng.below(inputs.len())];
        let mut m = text.clone();
        for _ in 0..1 + rng.below(3) {
            m = if rng.below(2) == 0 {
                mutate_number(&m, rng)
            } else {
                mutate_unit(&m, rng)
            };
        }
        (path.clone(), m)
    };
    let run = |path: &Path, text: &str, r: &mut FlowsheetsReached| {
        r.cases += 1;
        let (model, _, errors) = common::check_text(path, text);
        if !errors.is_empty() {
            r.refused += 1;
            return;
        }
        for run in aro::driver::flowsheet::run_flowsheets(&model) {
            let Some(sol) = &run.solution else {
                r.failed += 1;
                continue;
            };
            assert_eq!(sol.converged, sol.error.is_none(), "{:?}", sol.error);
            if sol.converged {
                accepted(&model, &run.name, sol);
                r.converged += 1;
            } else {
                r.failed += 1;
            }
        }
    };
    let r = fuzz_for(
        budget,
        std::time::Duration::from_secs(300),
        seed,
        FlowsheetsReached::default(),
        make,
        run,
    );
    eprintln!(
        "flowsheet fuzz: {} cases in {budget} s from seed {seed}: {} refused at check, {} flowsheets converged and accepted, {} not converged",
        r.cases, r.refused, r.converged, r.failed
    );
    assert!(r.converged > 5 && r.failed > 0, "{r:?}");
}
