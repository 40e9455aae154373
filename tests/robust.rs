//! The robust compiler against independent computations: support functions against vertex
//! enumeration and closed forms, the dualised adjustable robust counterpart against a
//! brute-force vertex formulation, the two dualisations and the two aro-MPC formulations
//! against each other, the explicit laws against a simulation of the robust model, and the
//! certificate against a deliberately broken law.

mod common;

use aro::conic::{self, ConicProgram, Lin, RowOrigin, SolveStatus, SolverOptions};
use aro::control::aro_mpc::{AroMpc, Formulation};
use aro::ir::{Matrix, Model, SetKind};
use aro::robust::{certify, Dualisation, RobustProgram, RobustRow, RowKind, Stage, StageSet};
use std::path::Path;

fn model(src: &str) -> Model {
    let (m, sources, errors) = common::check_text(Path::new("models/test.aro"), src);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    m
}

/// Case study 1 with horizons M = P = `m`, a chosen objective and input bound.
fn cs1(m: usize, objective: &str, umax: f64, alpha: f64) -> AroMpc {
    cs1_with(m, objective, umax, alpha, "-0.5", Formulation::Sparse)
}

fn cs1_with(
    m: usize,
    objective: &str,
    umax: f64,
    alpha: f64,
    xmin: &str,
    form: Formulation,
) -> AroMpc {
    let src = format!(
        "system tank2 {{\n  state x[2]\n  input u[1]\n  A = [0.7326, -0.0861; 0.1722, 0.9909]\n  B = [0.0609; 0.0064]\n  D = eye(2)\n  x >= {xmin}\n  -{umax} <= u <= {umax}\n}}\n\
         uncertainty s = bounded_factor(factors: 2, beta: 1, phi0: eye(2), phi1: eye(2), initial: [1; 1] +- {alpha}, error: +- {alpha})\n\
         controller c = aro_mpc(tank2, s, control_horizon: {m}, prediction_horizon: {m}, q: [1, 1], w: [1], r: [0; 0], objective: {objective})\n"
    );
    let m = model(&src);
    let SetKind::BoundedFactor(bf) = &m.uncertainty_sets[0].set else {
        panic!("bounded factor")
    };
    AroMpc::build_with(&m.systems[0], &m.controllers[0], bf, &bf.x_nominal, form)
}

fn solve_value(prog: &RobustProgram, mode: Dualisation) -> f64 {
    let cp = prog.lower(mode);
    let sol = conic::solve(&cp, &SolverOptions::default());
    assert!(
        matches!(sol.status, SolveStatus::Optimal),
        "{mode:?}: {:?}",
        sol.status
    );
    sol.objective
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-12)
}

/// The vertices of a box, as a list of points.
fn vertices(lower: &[f64], upper: &[f64]) -> Vec<Vec<f64>> {
    let k = lower.len();
    (0..1usize << k)
        .map(|mask| {
            (0..k)
                .map(|j| {
                    if mask >> j & 1 == 1 {
                        upper[j]
                    } else {
                        lower[j]
                    }
                })
                .collect()
        })
        .collect()
}

/// The robust program with every inequality enforced at every vertex combination of the given
/// stage boxes, instead of dualised; equalities matched coefficient by coefficient.
fn brute_force(prog: &RobustProgram, boxes: &[(Vec<f64>, Vec<f64>)]) -> f64 {
    let points: Vec<Vec<Vec<f64>>> = boxes.iter().map(|(lo, hi)| vertices(lo, hi)).collect();
    brute_force_over(prog, &points)
}

/// The robust program with every inequality enforced at every combination of the given points
/// of each stage (a stage's vertices make it exact), equalities matched coefficient by
/// coefficient.
fn brute_force_over(prog: &RobustProgram, points: &[Vec<Vec<f64>>]) -> f64 {
    let mut cp = ConicProgram::default();
    for v in &prog.vars {
        cp.add_var(v.clone());
    }
    let o = RowOrigin::default();
    for row in &prog.rows {
        match row.kind {
            RowKind::Eq => {
                cp.add_eq(row.a0.clone(), &o);
                for (_, coefs) in &row.stages {
                    for c in coefs {
                        cp.add_eq(c.clone(), &o);
                    }
                }
            }
            RowKind::Le => {
                let active: Vec<&(usize, Vec<Lin>)> = row
                    .stages
                    .iter()
                    .filter(|(_, c)| c.iter().any(|l| !l.is_zero()))
                    .collect();
                let per_stage: Vec<Vec<Vec<f64>>> =
                    active.iter().map(|(s, _)| points[*s].clone()).collect();
                let total: usize = per_stage.iter().map(Vec::len).product();
                assert!(total <= 1 << 16, "too many vertices for brute force");
                for mut idx in 0..total {
                    let mut e = row.a0.clone();
                    for (k, (_, coefs)) in active.iter().enumerate() {
                        let n = per_stage[k].len();
                        let v = &per_stage[k][idx % n];
                        idx /= n;
                        for (c, x) in coefs.iter().zip(v) {
                            e.add_scaled(c, *x);
                        }
                    }
                    cp.add_le(e, &o);
                }
            }
        }
    }
    for (w, l) in &prog.squares {
        cp.add_square(*w, l);
    }
    cp.add_linear(&prog.linear);
    let sol = conic::solve(&cp, &SolverOptions::default());
    assert_eq!(sol.status, SolveStatus::Optimal, "brute force");
    sol.objective
}

#[test]
fn support_functions_match_vertex_enumeration_and_closed_forms() {
    let y = [0.7, -1.3, 0.4];
    let dot = |v: &[f64]| v.iter().zip(&y).map(|(a, b)| a * b).sum::<f64>();
    let max_over = |pts: &[Vec<f64>]| pts.iter().map(|p| dot(p)).fold(f64::NEG_INFINITY, f64::max);
    // Vertices of each set, written out independently of the code under test.
    let boxv = vertices(&[-1.0, 0.0, -2.0], &[1.0, 0.5, 1.0]);
    let l1v: Vec<Vec<f64>> = (0..3)
        .flat_map(|j| {
            [1.0, -1.0].map(|s| {
                let mut p = vec![0.2, -0.1, 0.0];
                p[j] += s * 1.5;
                p
            })
        })
        .collect();
    // Triangle x1 + x2 + x3 <= 1, x >= 0: vertices 0, e1, e2, e3.
    let triv = vec![
        vec![0.0; 3],
        vec![1.0, 0.0, 0.0],
        vec![0.0, 1.0, 0.0],
        vec![0.0, 0.0, 1.0],
    ];
    // Box [-1,1]^3 within the l1 ball of radius 1.5: its vertices lie on the grid of step 0.5.
    let grid: Vec<Vec<f64>> = (0..125)
        .map(|i| {
            vec![
                (i % 5) as f64 * 0.5 - 1.0,
                (i / 5 % 5) as f64 * 0.5 - 1.0,
                (i / 25) as f64 * 0.5 - 1.0,
            ]
        })
        .filter(|p| p.iter().map(|x: &f64| x.abs()).sum::<f64>() <= 1.5 + 1e-12)
        .collect();
    let shape = Matrix {
        rows: 3,
        cols: 3,
        data: vec![2.0, 0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0, 0.3],
    };
    let st_y: Vec<f64> = (0..3)
        .map(|c| (0..3).map(|r| y[r] * shape.get(r, c)).sum())
        .collect();
    let ell = 0.1 * y[0] + 0.5 * st_y.iter().map(|x| x * x).sum::<f64>().sqrt();
    let cases: Vec<(StageSet, f64)> = vec![
        (
            StageSet::Box {
                lower: vec![-1.0, 0.0, -2.0],
                upper: vec![1.0, 0.5, 1.0],
            },
            max_over(&boxv),
        ),
        (
            StageSet::L1Ball {
                center: vec![0.2, -0.1, 0.0],
                radius: 1.5,
            },
            max_over(&l1v),
        ),
        (
            StageSet::Polyhedron {
                g: Matrix {
                    rows: 4,
                    cols: 3,
                    data: vec![
                        1.0, 1.0, 1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0,
                    ],
                },
                h: vec![1.0, 0.0, 0.0, 0.0],
            },
            max_over(&triv),
        ),
        (
            StageSet::Ellipsoid {
                center: vec![0.1, 0.0, 0.0],
                shape,
                radius: 0.5,
            },
            ell,
        ),
        (
            StageSet::Intersection(vec![
                StageSet::Box {
                    lower: vec![-1.0; 3],
                    upper: vec![1.0; 3],
                },
                StageSet::L1Ball {
                    center: vec![0.0; 3],
                    radius: 1.5,
                },
            ]),
            max_over(&grid),
        ),
    ];
    for (set, want) in cases {
        // minimise tau subject to y'xi <= tau for every xi in the set.
        let mut prog = RobustProgram::default();
        let tau = prog.add_var("tau");
        prog.stages.push(Stage {
            name: "xi".into(),
            set: set.clone(),
        });
        prog.rows.push(RobustRow {
            a0: Lin::var(tau).scaled(-1.0),
            stages: vec![(0, y.iter().map(|v| Lin::constant(*v)).collect())],
            kind: RowKind::Le,
            origin: RowOrigin::default(),
        });
        prog.linear = Lin::var(tau);
        for mode in [Dualisation::Compact, Dualisation::Polyhedral] {
            let got = solve_value(&prog, mode);
            assert!(
                (got - want).abs() < 1e-7,
                "{set:?} {mode:?}: {got} against {want}"
            );
        }
        let primal = certify::max_linear(&set, &y).expect("primal maximum");
        assert!(
            (primal - want).abs() < 1e-7,
            "{set:?}: primal {primal} against {want}"
        );
    }
}

#[test]
fn dualised_counterpart_equals_brute_force_vertex_formulation() {
    for objective in ["nominal", "expected"] {
        let a = cs1(2, objective, 10.0, 0.05);
        // Stage sets of eq. (6) with Phi = I and beta = 1: the box [-alpha, alpha]^2.
        let boxes = vec![(vec![-0.05; 2], vec![0.05; 2]); a.program.stages.len()];
        let brute = brute_force(&a.program, &boxes);
        let compact = solve_value(&a.program, Dualisation::Compact);
        let poly = solve_value(&a.program, Dualisation::Polyhedral);
        assert!(
            rel(compact, brute) < 1e-6,
            "{objective}: compact {compact} against brute force {brute}"
        );
        assert!(
            rel(poly, brute) < 1e-6,
            "{objective}: polyhedral {poly} against brute force {brute}"
        );
    }
    // A binding case: a tight input bound makes the robustness cost something.
    let a = cs1(3, "expected", 2.0, 0.1);
    let boxes = vec![(vec![-0.1; 2], vec![0.1; 2]); a.program.stages.len()];
    let brute = brute_force(&a.program, &boxes);
    let nominal_only = {
        let loose = cs1(3, "expected", 1e6, 0.1);
        solve_value(&loose.program, Dualisation::Compact)
    };
    let compact = solve_value(&a.program, Dualisation::Compact);
    assert!(
        rel(compact, brute) < 1e-6,
        "binding: compact {compact} against brute force {brute}"
    );
    assert!(
        compact > nominal_only * (1.0 + 1e-4),
        "the input bound binds: {compact} vs {nominal_only}"
    );
}

#[test]
fn compact_and_polyhedral_dualisations_agree_on_case_study_1() {
    let a = cs1(50, "nominal", 10.0, 0.05);
    let c = solve_value(&a.program, Dualisation::Compact);
    let p = solve_value(&a.program, Dualisation::Polyhedral);
    assert!(rel(c, p) < 1e-6, "compact {c}, polyhedral {p}");
}

#[test]
fn row_generation_reaches_the_full_optimum() {
    // (M, objective, input bound, alpha); alpha = 0.2 at M = 10 makes the first relaxation's
    // intercepts impossible to make robust, so the relaxation has to grow.
    for (m, objective, umax, alpha) in [
        (20, "nominal", 3.0, 0.1),
        (20, "expected", 3.0, 0.1),
        (10, "nominal", 10.0, 0.2),
        (50, "nominal", 10.0, 0.05),
    ] {
        let a = cs1(m, objective, umax, alpha);
        let (_, z_full, full) = a
            .solve_with(Dualisation::Compact, Some(false))
            .expect("solves whole");
        let (_, z_gen, generated) = a
            .solve_with(Dualisation::Compact, Some(true))
            .expect("solves by rows");
        let case = format!("M = {m}, {objective}, alpha = {alpha}");
        assert!(
            generated.rounds > 1,
            "{case}: row generation ran {} round(s)",
            generated.rounds
        );
        if alpha == 0.2 {
            assert!(generated.regrown > 0, "{case}: the relaxation never grew");
        }
        assert!(
            rel(full.objective, generated.objective) < 1e-6,
            "{case}: whole {} against by rows {}",
            full.objective,
            generated.objective
        );
        // The tie-break has one optimum (strictly convex in the slopes of the inputs, which
        // fix those of the states): the same laws either way.
        if objective == "nominal" {
            let (tf, tg) = (
                full.tie_break.as_ref().expect("tie-break").objective,
                generated.tie_break.as_ref().expect("tie-break").objective,
            );
            assert!(
                rel(tf, tg) < 1e-5,
                "{case}: tie-break whole {tf} against by rows {tg}"
            );
            let gap = z_full
                .iter()
                .zip(&z_gen)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let scale = z_full.iter().map(|a| a.abs()).fold(1.0, f64::max);
            assert!(
                gap <= 1e-3 * scale,
                "{case}: laws differ by {gap} (scale {scale})"
            );
        }
        for z in [&z_full, &z_gen] {
            assert!(
                certify::certify(&a.program, z)
                    .expect("certifies")
                    .violation()
                    <= 1e-7
            );
        }
    }
}

#[test]
fn sparse_and_condensed_formulations_agree() {
    let s = cs1_with(12, "expected", 10.0, 0.1, "-0.5", Formulation::Sparse);
    let c = cs1_with(12, "expected", 10.0, 0.1, "-0.5", Formulation::Condensed);
    let (vs, vc) = (
        solve_value(&s.program, Dualisation::Compact),
        solve_value(&c.program, Dualisation::Compact),
    );
    assert!(rel(vs, vc) < 1e-6, "sparse {vs}, condensed {vc}");
}

/// xorshift64*, for reproducible factor draws.
fn draws(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            (s.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        })
        .collect()
}

#[test]
fn laws_keep_the_robust_model_within_bounds_and_predict_it_exactly() {
    let alpha = 0.05;
    let a = cs1(50, "nominal", 10.0, alpha);
    let (laws, z, report) = a.solve(Dualisation::Compact).expect("solves");
    assert!(
        report
            .tie_break
            .as_ref()
            .is_some_and(|t| t.status == SolveStatus::Optimal),
        "tie-break solved"
    );
    let cert = certify::certify(&a.program, &z).expect("certifies");
    assert!(cert.violation() <= 1e-7, "violation {}", cert.violation());
    let (am, bm) = ([0.7326, -0.0861, 0.1722, 0.9909], [0.0609, 0.0064]);
    let mut worst_x = f64::INFINITY;
    let mut worst_u: f64 = 0.0;
    for run in 0..40u64 {
        // Random factors in [-alpha, alpha]^2, and in the later runs the box's corners.
        let r = draws(run + 1, 2 * 51);
        let xi: Vec<Vec<f64>> = (0..51)
            .map(|j| {
                (0..2)
                    .map(|f| {
                        let u = r[2 * j + f];
                        if run >= 20 {
                            if u < 0.5 {
                                -alpha
                            } else {
                                alpha
                            }
                        } else {
                            alpha * (2.0 * u - 1.0)
                        }
                    })
                    .collect()
            })
            .collect();
        let mut x = [1.0 + xi[0][0], 1.0 + xi[0][1]];
        for i in 0..50 {
            let u = laws.input(i, &xi[..=i])[0];
            worst_u = worst_u.max(u.abs());
            let next = [
                am[0] * x[0] + am[1] * x[1] + bm[0] * u + xi[i + 1][0],
                am[2] * x[0] + am[3] * x[1] + bm[1] * u + xi[i + 1][1],
            ];
            let predicted = laws.state(i + 1, &xi[..=i + 1]);
            for n in 0..2 {
                assert!(
                    (predicted[n] - next[n]).abs() < 1e-7,
                    "run {run} step {}: law predicts {} but the model gives {}",
                    i + 1,
                    predicted[n],
                    next[n]
                );
                worst_x = worst_x.min(next[n]);
            }
            x = next;
        }
    }
    assert!(
        worst_x >= -0.5 - 1e-7,
        "a state went below its bound: {worst_x}"
    );
    assert!(
        worst_u <= 10.0 + 1e-7,
        "an input left its bounds: {worst_u}"
    );
}

#[test]
fn certificate_fails_on_a_broken_law() {
    let a = cs1(10, "nominal", 10.0, 0.05);
    let (_, mut z, _) = a.solve(Dualisation::Compact).expect("solves");
    assert!(
        certify::certify(&a.program, &z)
            .expect("certifies")
            .violation()
            <= 1e-7
    );
    // Break the first law's slope: the input then leaves its bounds for some xi_0.
    for &c in &a.layout.u_slope[0][0] {
        z[c] += 500.0;
    }
    let bad = certify::certify(&a.program, &z).expect("certifies");
    assert!(
        bad.violation() > 1.0,
        "a broken law passes: {}",
        bad.violation()
    );
}

#[test]
fn an_infeasible_controller_names_the_constraints_it_cannot_meet() {
    // The errors can push the states 0.3 per step; an input of at most 0.01 cannot hold x >= 0.9.
    let a = cs1_with(5, "nominal", 0.01, 0.3, "0.9", Formulation::Sparse);
    match a.solve(Dualisation::Compact) {
        Err(aro::control::aro_mpc::AroError::Infeasible { culprits, .. }) => {
            assert!(!culprits.is_empty());
            assert!(
                culprits
                    .iter()
                    .take(3)
                    .any(|(c, _)| c.to_string().contains("bound")),
                "culprits: {culprits:?}"
            );
        }
        other => panic!(
            "expected infeasibility, got {:?}",
            other.map(|r| r.2.status)
        ),
    }
}

#[test]
fn planning_problem_matches_brute_force_on_a_box() {
    let src = "const T = 3\nuncertainty dem = box(lower: 60 kg, upper: 140 kg, size: T)\n\
               problem plan {\n  uncertain d[T]: kg in dem\n  var cap: kg\n  adjustable p[t in 1..T]: kg depends on d[1..t-1]\n  adjustable s[t in 1..T]: kg depends on d[1..t]\n\
               \x20 opening: s[1] == 80 kg + p[1] - d[1]\n  balance[t in 2..T]: s[t] == s[t-1] + p[t] - d[t]\n  production[t in 1..T]: 0 kg <= p[t] <= cap\n  store[t in 1..T]: 0 kg <= s[t] <= 250 kg\n\
               \x20 minimize worst_case 0.05 * cap + sum(t in 1..T, 0.16 * p[t] + 0.02 * s[t])\n}\n";
    let m = model(src);
    let pp = aro::robust::problem::lower_problem(&m, &m.problems[0]).expect("lowers");
    let boxes = vec![(vec![60.0; 3], vec![140.0; 3])];
    let brute = brute_force(&pp.program, &boxes);
    let dual = solve_value(&pp.program, Dualisation::Compact);
    let poly = solve_value(&pp.program, Dualisation::Polyhedral);
    assert!(
        rel(dual, brute) < 1e-6 && rel(poly, brute) < 1e-6,
        "dualised {dual} / {poly}, brute force {brute}"
    );
    // Adjustability pays: the same plan with production fixed in advance costs more (the stock
    // stays adjustable: its balance is an equality in the demand).
    let static_src = src.replace("depends on d[1..t-1]", "depends on nothing");
    let ms = model(&static_src);
    let ps = aro::robust::problem::lower_problem(&ms, &ms.problems[0]).expect("lowers");
    let fixed = solve_value(&ps.program, Dualisation::Compact);
    assert!(
        fixed > dual + 1e-6,
        "static {fixed} should cost more than adjustable {dual}"
    );
}

#[test]
fn shipped_robust_models_certify() {
    for f in [
        "models/cs1.aro",
        "models/cs2.aro",
        "models/cs3.aro",
        "models/planning.aro",
        "models/portfolio.aro",
        "models/production.aro",
    ] {
        let (m, _, errors) = common::check_file(Path::new(f));
        assert!(errors.is_empty());
        let mut solved = 0;
        for a in
            aro::control::aro_controllers(&m, Formulation::Sparse).expect("aro-MPC controllers")
        {
            let (laws, z, _) = a
                .solve(Dualisation::Compact)
                .unwrap_or_else(|e| panic!("{f}: {e}"));
            let c = certify::certify(&a.program, &z).expect("certifies");
            assert!(c.violation() <= 1e-7, "{f}: violation {}", c.violation());
            assert_eq!(laws.input_intercepts.len(), laws.control_horizon);
            solved += 1;
        }
        for p in &m.problems {
            let pp = aro::robust::problem::lower_problem(&m, p).expect("lowers");
            let (_, sol) = pp.solve(Dualisation::Compact);
            assert_eq!(sol.status, SolveStatus::Optimal);
            let c =
                certify::certify(&pp.program, &sol.x[..pp.program.vars.len()]).expect("certifies");
            assert!(c.violation() <= 1e-7, "{f}: violation {}", c.violation());
            solved += 1;
        }
        assert!(solved > 0, "{f} has nothing to solve");
    }
}

#[test]
fn a_shifted_program_has_the_same_optimum() {
    // minimise (x0 - 1)^2 + 2 (x0 + x1)^2 + x2 subject to x0 + x1 + x2 = 3, x1 <= 0.5,
    // ||(x0, x1)|| <= x2: every kind of row and a coupled quadratic.
    let origin = RowOrigin::new("test", aro::conic::Place::Whole);
    let mut cp = ConicProgram::default();
    let x: Vec<usize> = (0..3).map(|i| cp.add_var(format!("x{i}"))).collect();
    let v = |i: usize| Lin::var(x[i]);
    let mut sum = v(0);
    sum.add_scaled(&v(1), 1.0);
    let mut eq = sum.clone();
    eq.add_scaled(&v(2), 1.0);
    eq.constant = -3.0;
    cp.add_eq(eq, &origin);
    let mut le = v(1);
    le.constant = -0.5;
    cp.add_le(le, &origin);
    cp.add_soc(v(2), vec![v(0), v(1)], &origin);
    let mut a = v(0);
    a.constant = -1.0;
    cp.add_square(1.0, &a);
    cp.add_square(2.0, &sum);
    cp.add_linear(&v(2));
    let opts = SolverOptions::default();
    let direct = conic::solve(&cp, &opts);
    assert_eq!(direct.status, SolveStatus::Optimal);
    for x_ref in [[0.3, -2.0, 5.0], [10.0, 4.0, -7.0]] {
        let mut shifted = cp.clone();
        shifted.shift(&x_ref);
        let s = conic::solve(&shifted, &opts);
        assert_eq!(s.status, SolveStatus::Optimal);
        assert!(
            (s.objective - direct.objective).abs() < 1e-6,
            "objective {} against {}",
            s.objective,
            direct.objective
        );
        for (i, (d, r)) in s.x.iter().zip(x_ref).enumerate() {
            let xi = d + r;
            assert!(
                (xi - direct.x[i]).abs() < 1e-5,
                "x{i}: {xi} against {}",
                direct.x[i]
            );
        }
    }
}

#[test]
fn emptiness_of_box_intersections_matches_the_closed_form() {
    use aro::robust::certify::{emptiness, Emptiness};
    use aro::robust::StageSet;
    // Two boxes in the plane meet exactly when, on every axis, the larger lower bound is at most
    // the smaller upper bound. Seeded pseudo-random boxes, both outcomes many times.
    let mut s: u64 = 0x2545_F491_4F6C_DD1D;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
    };
    let (mut empty, mut nonempty) = (0, 0);
    for _ in 0..200 {
        let mut b = || {
            let (a1, a2, b1, b2) = (next(), next(), next(), next());
            StageSet::Box {
                lower: vec![a1.min(a2), b1.min(b2)],
                upper: vec![a1.max(a2), b1.max(b2)],
            }
        };
        let (p, q) = (b(), b());
        let meets = match (&p, &q) {
            (
                StageSet::Box {
                    lower: l1,
                    upper: u1,
                },
                StageSet::Box {
                    lower: l2,
                    upper: u2,
                },
            ) => (0..2).all(|j| l1[j].max(l2[j]) <= u1[j].min(u2[j])),
            _ => unreachable!(),
        };
        let got = emptiness(&StageSet::Intersection(vec![p, q]));
        if meets {
            nonempty += 1;
            assert_eq!(got, Emptiness::HasPoint);
        } else {
            empty += 1;
            assert!(matches!(got, Emptiness::Empty { .. }), "{got:?}");
        }
    }
    assert!(
        empty > 20 && nonempty > 20,
        "both outcomes: {empty} empty, {nonempty} not"
    );
}

#[test]
fn emptiness_of_polyhedra_ellipsoids_and_lower_dimensional_sets() {
    use aro::robust::certify::{emptiness, Emptiness};
    let poly = |g: Vec<f64>, h: Vec<f64>| StageSet::Polyhedron {
        g: Matrix {
            rows: h.len(),
            cols: 2,
            data: g,
        },
        h,
    };
    // The segment d1 + d2 = 3.2 (two inequalities) inside the box [1, 3]^2: no interior, and
    // neither the origin nor the box's centre lies on it, so the solve decides.
    let segment = StageSet::Intersection(vec![
        poly(vec![1.0, 1.0, -1.0, -1.0], vec![3.2, -3.2]),
        StageSet::Box {
            lower: vec![1.0, 1.0],
            upper: vec![3.0, 3.0],
        },
    ]);
    assert_eq!(
        emptiness(&segment),
        Emptiness::HasPoint,
        "a set without interior"
    );
    // Two boxes that touch at a corner have exactly one point.
    let touching = StageSet::Intersection(vec![
        StageSet::Box {
            lower: vec![0.0, 0.0],
            upper: vec![1.0, 1.0],
        },
        StageSet::Box {
            lower: vec![1.0, 1.0],
            upper: vec![2.0, 2.0],
        },
    ]);
    assert_eq!(emptiness(&touching), Emptiness::HasPoint);
    // An ellipse around (5, 5) with half-axes 2 and 1 reaches x = 3: it meets x <= 3.5 and
    // misses x <= 2.5.
    let ellipse = StageSet::Ellipsoid {
        center: vec![5.0, 5.0],
        shape: Matrix {
            rows: 2,
            cols: 2,
            data: vec![2.0, 0.0, 0.0, 1.0],
        },
        radius: 1.0,
    };
    let meets = StageSet::Intersection(vec![ellipse.clone(), poly(vec![1.0, 0.0], vec![3.5])]);
    assert_eq!(emptiness(&meets), Emptiness::HasPoint);
    let misses = StageSet::Intersection(vec![ellipse, poly(vec![1.0, 0.0], vec![2.5])]);
    match emptiness(&misses) {
        Emptiness::Empty { conflicting } => {
            assert!(
                conflicting.iter().any(|r| r.contains("ellipsoid")),
                "{conflicting:?}"
            );
            assert!(
                conflicting.iter().any(|r| r.contains("row 1")),
                "{conflicting:?}"
            );
        }
        other => panic!("expected an empty set, got {other:?}"),
    }
    // A budget around (4, 4) of radius 1 against d2 <= 2, which it cannot meet.
    let budget = StageSet::Intersection(vec![
        StageSet::L1Ball {
            center: vec![4.0, 4.0],
            radius: 1.0,
        },
        poly(vec![0.0, 1.0], vec![2.0]),
    ]);
    assert!(matches!(emptiness(&budget), Emptiness::Empty { .. }));
    // Tiny but not empty, and tiny and empty: decided exactly, without a tolerance.
    let tiny = |a: f64, b: f64| {
        StageSet::Intersection(vec![
            StageSet::Box {
                lower: vec![0.0],
                upper: vec![a],
            },
            StageSet::Box {
                lower: vec![b],
                upper: vec![1e-9],
            },
        ])
    };
    assert_eq!(emptiness(&tiny(2e-10, 1e-10)), Emptiness::HasPoint);
    assert!(matches!(
        emptiness(&tiny(1e-10, 5e-10)),
        Emptiness::Empty { .. }
    ));
}

/// The size estimate that guards memory is close to the counterpart built: every aro-MPC
/// controller of the shipped case studies, both formulations.
#[test]
fn counterpart_size_estimates_match_the_programs_built() {
    let mut seen = 0;
    for f in ["models/cs1.aro", "models/cs2.aro", "models/cs3.aro"] {
        let (m, _, errors) = common::check_file(Path::new(f));
        assert!(errors.is_empty());
        for c in m
            .controllers
            .iter()
            .filter(|c| c.kind == aro::ir::ControllerKind::AroMpc)
        {
            let u = &m[c.uncertainty.expect("set")];
            let SetKind::BoundedFactor(bf) = &u.set else {
                panic!("bounded factor")
            };
            let sys = &m[c.system];
            for form in [Formulation::Sparse, Formulation::Condensed] {
                let est = aro::control::aro_mpc::estimate_size(sys, c, bf.factors, form);
                let built = AroMpc::build_with(sys, c, bf, &bf.x_nominal, form)
                    .program
                    .lower(Dualisation::Compact)
                    .size()
                    .nonzeros as f64;
                let ratio = est.nonzeros / built;
                eprintln!(
                    "{f} {} {form:?}: estimate {} built {built} ratio {ratio:.3}",
                    c.name, est.nonzeros
                );
                assert!(
                    (0.75..=1.33).contains(&ratio),
                    "{f} {} {form:?}: estimated {} nonzeros, built {built}",
                    c.name,
                    est.nonzeros
                );
                seen += 1;
            }
        }
    }
    assert!(seen >= 10, "{seen} controllers");
}

/// Solves problem `name` of a model: (objective in the model's sense, here-and-now values).
fn solve_problem(m: &Model, name: &str) -> (f64, std::collections::BTreeMap<String, Vec<f64>>) {
    let p = m.problems.iter().find(|p| p.name == name).expect("problem");
    let pp = aro::robust::problem::lower_problem(m, p).expect("lowers");
    let (_, sol) = pp.solve(Dualisation::Compact);
    assert_eq!(sol.status, SolveStatus::Optimal, "{name}");
    let s = pp.solution(&sol.x, sol.objective);
    (s.objective, s.here_and_now)
}

/// Uncertain coefficients on here-and-now decisions (Bertsimas-Sim budgets): the robust
/// portfolio against its hand-derived optimum and a brute force over the simplex, and a robust
/// capacity constraint against its hand-derived counterpart.
#[test]
fn uncertain_coefficients_of_decisions_match_hand_derived_counterparts() {
    let text = std::fs::read_to_string("models/portfolio.aro").expect("model");
    let (p, s) = ([1.10, 1.15, 1.20], [0.05, 0.10, 0.15]);
    for gamma in [0usize, 1, 2, 3] {
        let m = model(&text.replace("param gamma = 1", &format!("param gamma = {gamma}")));
        let (value, x) = solve_problem(&m, "portfolio");
        // Brute force: the worst case of sum (p + s z) x over |z| <= 1, sum |z| <= gamma is
        // sum p x minus the gamma largest s x (x >= 0), on a grid of the simplex.
        let worst = |x: [f64; 3]| {
            let mut d: Vec<f64> = (0..3).map(|i| s[i] * x[i]).collect();
            d.sort_by(|a, b| b.total_cmp(a));
            (0..3).map(|i| p[i] * x[i]).sum::<f64>() - d.iter().take(gamma).sum::<f64>()
        };
        let mut best = f64::NEG_INFINITY;
        let n = 200;
        for a in 0..=n {
            for b in 0..=n - a {
                let x = [
                    a as f64 / n as f64,
                    b as f64 / n as f64,
                    (n - a - b) as f64 / n as f64,
                ];
                best = best.max(worst(x));
            }
        }
        assert!(
            value >= best - 1e-7 && value <= best + 2e-3,
            "gamma {gamma}: aro {value}, brute force on the grid {best}"
        );
        assert!((worst([x["x"][0], x["x"][1], x["x"][2]]) - value).abs() < 1e-6);
        if gamma == 1 {
            // By hand: the optimum equalises s x over assets 2 and 3, x = (0, 0.6, 0.4), and
            // earns 1.15 * 0.6 + 1.2 * 0.4 - 0.06 = 1.11.
            assert!((value - 1.11).abs() < 1e-7, "{value}");
            for (xi, want) in x["x"].iter().zip([0.0, 0.6, 0.4]) {
                assert!((xi - want).abs() < 1e-6, "{:?}", x["x"]);
            }
        }
        if gamma == 0 {
            // No deviation: everything in the best asset.
            assert!((value - 1.2).abs() < 1e-7, "{value}");
        }
    }
    // max y1 + y2 with (1 + 0.5 g1) y1 + (1 + 0.5 g2) y2 <= 10 for g in [0, 1]^2, g1 + g2 <= 1:
    // the counterpart is y1 + y2 + 0.5 max(y1, y2) <= 10, so y = (4, 4) and the value is 8.
    let m = model(&text);
    let (value, y) = solve_problem(&m, "capacity");
    assert!((value - 8.0).abs() < 1e-7, "{value}");
    assert!((y["y"][0] - 4.0).abs() < 1e-6 && (y["y"][1] - 4.0).abs() < 1e-6);
}

/// The vertices of `{ |x - centre| <= delta elementwise, sum |x - centre| <= k delta }` in
/// `n` dimensions for a whole `k <= n`: exactly `k` coordinates at `centre +- delta`.
fn box_budget_vertices(n: usize, centre: f64, delta: f64, k: usize) -> Vec<Vec<f64>> {
    let mut out = Vec::new();
    for mask in 0..1usize << n {
        if mask.count_ones() as usize != k {
            continue;
        }
        for signs in 0..1usize << k {
            let mut x = vec![centre; n];
            let mut j = 0;
            for (i, xi) in x.iter_mut().enumerate() {
                if mask >> i & 1 == 1 {
                    *xi += if signs >> j & 1 == 1 { delta } else { -delta };
                    j += 1;
                }
            }
            out.push(x);
        }
    }
    out
}

/// The multi-product model over arrays against the same model written with one vector per
/// product, and against the vertex enumeration of its budget sets.
#[test]
fn array_problem_equals_its_vector_form_and_the_vertex_enumeration() {
    let text = std::fs::read_to_string("models/production.aro").expect("model");
    let m = model(&text);
    let p = m
        .problems
        .iter()
        .find(|p| p.name == "production")
        .expect("problem");
    let pp = aro::robust::problem::lower_problem(&m, p).expect("lowers");
    // The same data as models/production.aro, one vector per product.
    let vector_form = "const T = 4
uncertainty demand = intersect(box(lower: 40 kg, upper: 100 kg, size: T),
                               budget(center: 70 kg, size: T, radius: 60 kg))
const c1 = [0.16; 0.16; 0.18; 0.18] * 1 USD/kg
const c2 = [0.22; 0.22; 0.24; 0.24] * 1 USD/kg
problem production {
  uncertain e1[T]: kg in demand
  uncertain e2[T]: kg in demand
  var extra: h
  adjustable p1[t in 1..T]: kg depends on e1[1..t-1], e2[1..t-1]
  adjustable p2[t in 1..T]: kg depends on e1[1..t-1], e2[1..t-1]
  adjustable s1[t in 1..T]: kg depends on e1[1..t], e2[1..t]
  adjustable s2[t in 1..T]: kg depends on e1[1..t], e2[1..t]
  opening1: s1[1] == 60 kg + p1[1] - e1[1]
  opening2: s2[1] == 40 kg + p2[1] - e2[1]
  balance1[t in 2..T]: s1[t] == s1[t-1] + p1[t] - e1[t]
  balance2[t in 2..T]: s2[t] == s2[t-1] + p2[t] - e2[t]
  produce1[t in 1..T]: p1[t] >= 0 kg
  produce2[t in 1..T]: p2[t] >= 0 kg
  stock1[t in 1..T]: 0 kg <= s1[t] <= 120 kg
  stock2[t in 1..T]: 0 kg <= s2[t] <= 100 kg
  machine_time[t in 1..T]: 0.010 h/kg * p1[t] + 0.015 h/kg * p2[t] <= 1.6 h + extra
  bought: extra >= 0 h
  minimize worst_case 4 * 8 USD/h * extra +
    sum(t in 1..T, c1[t] * p1[t] + 0.02 USD/kg * s1[t] + c2[t] * p2[t] + 0.03 USD/kg * s2[t])
}
";
    let mv = model(vector_form);
    let pv = aro::robust::problem::lower_problem(&mv, &mv.problems[0]).expect("lowers");
    assert_eq!(pp.program.vars.len(), pv.program.vars.len());
    assert_eq!(pp.program.stages.len(), 2);
    let names: Vec<&str> = pp.program.stages.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["d[1,:]", "d[2,:]"]);
    let arrays = solve_value(&pp.program, Dualisation::Compact);
    let vectors = solve_value(&pv.program, Dualisation::Compact);
    let poly = solve_value(&pp.program, Dualisation::Polyhedral);
    // Each product's demand: 70 +- 30 kg, at most two periods away from 70 (radius 60 kg).
    let stage = box_budget_vertices(4, 70.0, 30.0, 2);
    assert_eq!(stage.len(), 24);
    let brute = brute_force_over(&pp.program, &[stage.clone(), stage]);
    assert!(
        rel(arrays, vectors) < 1e-7 && rel(arrays, poly) < 1e-6 && rel(arrays, brute) < 1e-6,
        "arrays {arrays}, vectors {vectors}, polyhedral {poly}, vertex enumeration {brute}"
    );
    // The machine binds: extra time is bought (here in seconds, SI).
    let (value, here) = solve_problem(&m, "production");
    assert!(rel(value, arrays) < 1e-7, "{value} against {arrays}");
    assert!(here["extra"][0] > 60.0, "{:?}", here["extra"]);
}

/// Arrays are stored row-major, whatever their rank; constants of two indices are picked by
/// loop indices element by element.
#[test]
fn array_elements_are_stored_row_major() {
    let m = model(
        "const c = [1, 2, 3; 4, 5, 6]
problem p {
  var x[i in 1..2, j in 1..3, k in 1..2]
  var y[2, 3]
  var z[3]
  fix_x[i in 1..2, j in 1..3, k in 1..2]: x[i, j, k] == 100 * i + 10 * j + k
  fix_y[i in 1..2, j in 1..3]: y[i, j] == c[i, j] + c[2, j]
  fix_z[j in 1..3]: z[j] == sum(i in 1..2, k in 1..2, x[i, j, k])
  minimize sum(i in 1..2, j in 1..3, y[i, j]) + sum(z)
}
",
    );
    let (value, here) = solve_problem(&m, "p");
    let x: Vec<f64> = (1..=2)
        .flat_map(|i| {
            (1..=3).flat_map(move |j| (1..=2).map(move |k| (100 * i + 10 * j + k) as f64))
        })
        .collect();
    let y = [5.0, 7.0, 9.0, 8.0, 10.0, 12.0];
    let z: Vec<f64> = (1..=3)
        .map(|j| {
            (1..=2)
                .flat_map(|i| (1..=2).map(move |k| (100 * i + 10 * j + k) as f64))
                .sum()
        })
        .collect();
    for (got, want) in [
        (&here["x"], &x[..]),
        (&here["y"], &y[..]),
        (&here["z"], &z[..]),
    ] {
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-6, "{got:?} against {want:?}");
        }
    }
    let total = y.iter().sum::<f64>() + z.iter().sum::<f64>();
    assert!((value - total).abs() < 1e-6, "{value} against {total}");
}

/// Solutions are also given in the units the variables were declared in: scales and the offset
/// of an absolute temperature carried through the decision rules.
#[test]
fn solutions_are_given_in_declared_units() {
    let m = model(
        "uncertainty flows = box(lower: 1 m^3/h, upper: 3 m^3/h, size: 2)
problem p {
  uncertain d[2]: m^3/h in flows
  var cap: L/min
  adjustable y: L/min depends on d[1..1]
  adjustable w: degC depends on d[1..1]
  cover: y >= d[1] + 0.5 m^3/h
  warm: w >= 300 K + 1 delta_degC*h/m^3 * d[1]
  limit: y <= cap
  minimize cap + 60 L/min / 1 K * (w - 0 K) + 10 * y
}
",
    );
    let p = &m.problems[0];
    let pp = aro::robust::problem::lower_problem(&m, p).expect("lowers");
    let (_, sol) = pp.solve(Dualisation::Compact);
    assert_eq!(sol.status, SolveStatus::Optimal);
    let s = pp.solution(&sol.x, sol.objective);
    // cap covers y = d1 + 0.5 m^3/h at d1 = 3 m^3/h: 3.5 m^3/h = 58.33 L/min.
    let cap = &s.here_and_now_declared["cap"];
    assert_eq!(cap.unit, "L/min");
    assert!(
        (cap.values[0] - 3.5 * 1000.0 / 60.0).abs() < 1e-6,
        "{cap:?}"
    );
    assert!((s.here_and_now["cap"][0] - 3.5 / 3600.0).abs() < 1e-12);
    let rule = |v: &str| {
        s.decision_rules
            .iter()
            .find(|r| r.variable == v)
            .expect("rule")
    };
    let y = &rule("y").declared;
    // y' = 8.33 L/min + 16.67 (L/min per m^3/h) d1'.
    assert_eq!(y.unit, "L/min");
    assert!((y.intercept - 0.5 * 1000.0 / 60.0).abs() < 1e-6, "{y:?}");
    assert!((y.slopes["d[1]"] - 1000.0 / 60.0).abs() < 1e-6, "{y:?}");
    // w' (degC) = 26.85 degC + 1 (degC per m^3/h) d1'.
    let w = &rule("w").declared;
    assert_eq!(w.unit, "degC");
    assert!(
        (w.intercept - 26.85).abs() < 1e-6 && (w.slopes["d[1]"] - 1.0).abs() < 1e-6,
        "{w:?}"
    );
    assert!((rule("w").slopes["d[1]"] - 3600.0).abs() < 1e-4);
    // A unit whose offset comes before its scale: 300 K is 80.33 degF.
    let m =
        model("problem q {\n  var th: degF\n  warm: th >= 300 K\n  minimize (th - 0 K) / 1 K\n}\n");
    let pq = aro::robust::problem::lower_problem(&m, &m.problems[0]).expect("lowers");
    let (_, sol) = pq.solve(Dualisation::Compact);
    let s = pq.solution(&sol.x, sol.objective);
    let th = &s.here_and_now_declared["th"];
    assert!(
        (th.values[0] - (300.0 * 1.8 - 459.67)).abs() < 1e-6,
        "{th:?}"
    );
}

/// An infeasibility proof carries over to longer horizons: every row of the shorter
/// counterpart is a row of the longer one. Case study 1 with alpha = 0.3 has no robust law
/// for its first block from M = 16 on.
#[test]
fn an_infeasibility_proof_settles_longer_horizons() {
    let proof_at = |m: usize| match cs1(m, "nominal", 10.0, 0.3).solve(Dualisation::Compact) {
        Err(aro::control::aro_mpc::AroError::Infeasible { proof: Some(p), .. }) => p,
        other => panic!(
            "M = {m}: expected an infeasibility proof, got {:?}",
            other.err()
        ),
    };
    assert!(cs1(15, "nominal", 10.0, 0.3)
        .solve(Dualisation::Compact)
        .is_ok());
    let p16 = proof_at(16);
    assert!(p16.residual() < 1e-7, "residual {}", p16.residual());
    for m in [17, 20, 30] {
        let longer = cs1(m, "nominal", 10.0, 0.3);
        let e = longer
            .proven_infeasible(Dualisation::Compact, &p16)
            .unwrap_or_else(|| panic!("M = {m}: the proof of M = 16 does not hold"));
        // The solver agrees, on its own.
        assert!(matches!(
            longer.solve(Dualisation::Compact),
            Err(aro::control::aro_mpc::AroError::Infeasible { .. })
        ));
        assert!(e.to_string().contains("infeasible"), "{e}");
    }
    // It proves nothing about a counterpart that has robust laws (a smaller set), nor about a
    // shorter horizon, which lacks some of its rows.
    assert!(cs1(20, "nominal", 10.0, 0.05)
        .proven_infeasible(Dualisation::Compact, &p16)
        .is_none());
    assert!(cs1(15, "nominal", 10.0, 0.3)
        .proven_infeasible(Dualisation::Compact, &p16)
        .is_none());
}

/// Sums over several binders: constant ones unrolled (an empty inner range adds nothing), the
/// limit on their terms counted once per term.
#[test]
fn constant_sums_over_several_binders() {
    let m = model(
        "const grid = sum(i in 1..10, j in 1..10, i * j)
const triangle = sum(i in 1..3, j in 1..i-1, 1 kg)
const wide = sum(i in 1..1000, j in 1..1000, 1)
const c = [1, 2; 30, 40]
const diagonal = sum(i in 1..2, c[i, i])
",
    );
    let value = |n: &str| {
        m.constants
            .iter()
            .find(|c| c.name == n)
            .expect(n)
            .value
            .data[0]
    };
    assert_eq!(value("grid"), 3025.0);
    assert_eq!(value("triangle"), 3.0);
    assert_eq!(value("wide"), 1e6);
    assert_eq!(value("diagonal"), 41.0);
}

/// Overlapping blocks of an information set give one slope per parameter element, and a
/// scalar parameter's slope is named as its element.
#[test]
fn overlapping_blocks_give_one_slope_per_parameter() {
    let m = model(
        "uncertainty dem = box(lower: [1; 10], upper: [2; 20])
uncertainty one = box(lower: 0, upper: 1, size: 1)
problem p {
  uncertain d[2, t in 1..3] in dem
  uncertain w in one
  adjustable z[i in 1..2, t in 1..3] depends on d[1..2, 1..t-1], d[i, 1..t-1], w
  f[i in 1..2]: z[i, 1] == 3 * w
  track[i in 1..2, t in 2..3]: z[i, t] == 4 * d[i, t-1] + 3 * w
  minimize worst_case sum(z)
}
",
    );
    let pp = aro::robust::problem::lower_problem(&m, &m.problems[0]).expect("lowers");
    let (_, sol) = pp.solve(Dualisation::Compact);
    assert_eq!(sol.status, SolveStatus::Optimal);
    let s = pp.solution(&sol.x, sol.objective);
    for r in &s.decision_rules {
        let (i, t) = (r.index[0], r.index[1]);
        // One slope per element of d seen before t, and one on w.
        assert_eq!(r.slopes.len(), 2 * (t - 1) + 1, "{r:?}");
        assert!((r.slopes["w[1]"] - 3.0).abs() < 1e-7, "{r:?}");
        for (name, v) in &r.slopes {
            let want = if t > 1 && *name == format!("d[{i},{}]", t - 1) {
                4.0
            } else if name == "w[1]" {
                3.0
            } else {
                0.0
            };
            assert!((v - want).abs() < 1e-6, "{name} = {v} in {r:?}");
        }
    }
}

#[test]
fn decision_rules_print_in_declared_units_in_index_order_without_solver_noise() {
    use aro::robust::problem::{DeclaredRule, RuleValue};
    let slopes: std::collections::BTreeMap<String, f64> = [
        ("d[1,10]", 0.5),
        ("d[1,2]", -0.25),
        ("d[2,1]", 3e-10),
        ("d[1,1]", 1.0 / 3.0),
    ]
    .into_iter()
    .map(|(n, v)| (n.to_string(), v))
    .collect();
    let rule = RuleValue {
        variable: "p".into(),
        element: 2,
        index: vec![1, 2],
        intercept: 0.0,
        slopes: slopes.clone(),
        declared: DeclaredRule {
            unit: "kg".into(),
            intercept: 65.13949,
            slopes,
        },
    };
    // d[1,10] after d[1,2]; d[2,1] is 3e-10 against an intercept of 65: noise, left out.
    assert_eq!(
        rule.declared_text(),
        "p[1,2] = 65.14 + 0.3333 d[1,1] - 0.25 d[1,2] + 0.5 d[1,10]"
    );
    let small = RuleValue {
        index: vec![],
        declared: DeclaredRule {
            unit: String::new(),
            intercept: -1.5e-5,
            slopes: [("z".to_string(), 2.5e7)].into_iter().collect(),
        },
        ..rule
    };
    assert_eq!(small.declared_text(), "p = -1.500e-5 + 2.500e7 z");
}

#[test]
fn decision_rules_keep_non_finite_and_small_slopes_and_print_zero_plainly() {
    use aro::robust::problem::{DeclaredRule, RuleValue};
    let rule = |intercept: f64, slopes: &[(&str, f64)]| RuleValue {
        variable: "y".into(),
        element: 1,
        index: vec![],
        intercept,
        slopes: Default::default(),
        declared: DeclaredRule {
            unit: String::new(),
            intercept,
            slopes: slopes.iter().map(|(n, v)| (n.to_string(), *v)).collect(),
        },
    };
    // A rule of small values keeps its slopes; only noise against the largest is dropped.
    assert_eq!(
        rule(0.0, &[("d", 5e-8)]).declared_text(),
        "y = 0 + 5.000e-8 d"
    );
    assert_eq!(rule(-0.0, &[]).declared_text(), "y = 0");
    // A failed value is shown, not hidden, and does not hide the others.
    assert_eq!(
        rule(1.0, &[("a", f64::NAN), ("b", 2.0), ("c", f64::INFINITY)]).declared_text(),
        "y = 1 + NaN a + 2 b + inf c"
    );
    assert_eq!(rule(12345.6, &[]).declared_text(), "y = 1.235e4");
}

/// A plan in microlitres per hour is 1e-13 m^3/s in SI, below the solver's tolerances: it is
/// solved and certified in its declared units, and gives the answer of the same plan in
/// kilograms (a second formulation with the same numbers), infeasibility included.
#[test]
fn problems_in_tiny_units_are_solved_and_certified_as_in_ordinary_ones() {
    let plan = |unit: &str, cap_limit: &str| {
        format!(
            "const T = 3\n\
             uncertainty demand = box(lower: 60 {unit}, upper: 140 {unit}, size: T)\n\
             problem plan {{\n  uncertain d[T]: {unit} in demand\n  var cap: {unit}\n  \
             for t in 1..T: d[t] <= cap\n  {cap_limit}\n  minimize cap\n}}\n"
        )
    };
    for unit in ["uL/h", "ug", "kg", "Gg"] {
        let m = model(&plan(unit, &format!("cap >= 0 {unit}")));
        let p = &m.problems[0];
        let pp = aro::robust::problem::lower_problem(&m, p).expect("lowers");
        let (_, sol) = pp.solve(Dualisation::Compact);
        assert_eq!(sol.status, SolveStatus::Optimal, "{unit}");
        let s = pp.solution(&sol.x, sol.objective);
        let cap = s.here_and_now_declared["cap"].values[0];
        assert!((cap - 140.0).abs() < 1e-6, "{unit}: cap = {cap}");
        // The certificate on the program the solver saw, as `aro certify` makes it.
        let (scaled, scaling) = pp.scaled();
        let z: Vec<f64> = sol.x[..pp.program.vars.len()]
            .iter()
            .zip(&scaling.col)
            .map(|(v, c)| v / c)
            .collect();
        let c = certify::certify(&scaled, &z).expect("certifies");
        assert!(c.violation() <= 1e-7, "{unit}: {}", c.violation());
        // A wrong plan is wrong in every unit: 140 above a cap of 100 is violated by 40.
        let mut bad = z.clone();
        bad[0] = 100.0 * (z[0] / cap);
        let c = certify::certify(&scaled, &bad).expect("certifies");
        assert!(c.violation() > 1e-3, "{unit}: {}", c.violation());
        // Demand up to 140 cannot be met below 100.
        let m = model(&plan(unit, &format!("cap <= 100 {unit}")));
        let pp = aro::robust::problem::lower_problem(&m, &m.problems[0]).expect("lowers");
        let (_, sol) = pp.solve(Dualisation::Compact);
        assert_eq!(sol.status, SolveStatus::Infeasible, "{unit}");
    }
}
