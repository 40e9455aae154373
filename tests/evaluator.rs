//! The IR evaluator against independent computations: every `Expr` variant and every function
//! is evaluated on generated points, its value compared with the same formula written in plain
//! Rust and its gradient with central differences. The exhaustive `match` in `variant` fails
//! to compile when a variant is added; add a case for it here, or `every_variant_and_function_is_covered`
//! fails.

use aro::ir::eval::{eval_dual, eval_value, Point};
use aro::ir::{EvalError, Expr, Func, IndexExpr, Loop, Matrix};
use std::collections::BTreeSet;

fn variant(e: &Expr) -> &'static str {
    match e {
        Expr::Const { .. } => "Const",
        Expr::Var { .. } => "Var",
        Expr::Elem { .. } => "Elem",
        Expr::ConstElem { .. } => "ConstElem",
        Expr::Binder { .. } => "Binder",
        Expr::Neg { .. } => "Neg",
        Expr::Add { .. } => "Add",
        Expr::Sub { .. } => "Sub",
        Expr::Mul { .. } => "Mul",
        Expr::Div { .. } => "Div",
        Expr::ElemMul { .. } => "ElemMul",
        Expr::ElemDiv { .. } => "ElemDiv",
        Expr::Pow { .. } => "Pow",
        Expr::Call { .. } => "Call",
        Expr::Sum { .. } => "Sum",
    }
}

const VARIANTS: [&str; 15] = [
    "Const",
    "Var",
    "Elem",
    "ConstElem",
    "Binder",
    "Neg",
    "Add",
    "Sub",
    "Mul",
    "Div",
    "ElemMul",
    "ElemDiv",
    "Pow",
    "Call",
    "Sum",
];

/// Walks an expression, recording its variants and functions.
fn visit(e: &Expr, seen: &mut BTreeSet<&'static str>, funcs: &mut BTreeSet<Func>) {
    seen.insert(variant(e));
    match e {
        Expr::Const { .. }
        | Expr::Var { .. }
        | Expr::Elem { .. }
        | Expr::ConstElem { .. }
        | Expr::Binder { .. } => {}
        Expr::Neg { arg } => visit(arg, seen, funcs),
        Expr::Pow { base, .. } => visit(base, seen, funcs),
        Expr::Add { lhs, rhs }
        | Expr::Sub { lhs, rhs }
        | Expr::Mul { lhs, rhs }
        | Expr::Div { lhs, rhs }
        | Expr::ElemMul { lhs, rhs }
        | Expr::ElemDiv { lhs, rhs } => {
            visit(lhs, seen, funcs);
            visit(rhs, seen, funcs);
        }
        Expr::Call { func, args } => {
            funcs.insert(*func);
            for a in args {
                visit(a, seen, funcs);
            }
        }
        Expr::Sum { body, .. } => visit(body, seen, funcs),
    }
}

// Variables of the test point: #0 = x, #1 = y (scalars), #2 = v (a vector of 3).
const SIZES: [usize; 3] = [1, 1, 3];

fn b(e: Expr) -> Box<Expr> {
    Box::new(e)
}
fn x() -> Expr {
    Expr::Var { var: 0 }
}
fn y() -> Expr {
    Expr::Var { var: 1 }
}
fn v() -> Expr {
    Expr::Var { var: 2 }
}
fn k(c: f64) -> Expr {
    Expr::Const {
        value: Matrix::scalar(c),
    }
}
fn call(func: Func, args: Vec<Expr>) -> Expr {
    Expr::Call { func, args }
}
fn add(l: Expr, r: Expr) -> Expr {
    Expr::Add {
        lhs: b(l),
        rhs: b(r),
    }
}
fn sub(l: Expr, r: Expr) -> Expr {
    Expr::Sub {
        lhs: b(l),
        rhs: b(r),
    }
}
fn mul(l: Expr, r: Expr) -> Expr {
    Expr::Mul {
        lhs: b(l),
        rhs: b(r),
    }
}
fn binder_ix(id: usize, c: i64, k: i64) -> IndexExpr {
    IndexExpr {
        constant: k,
        terms: vec![(id, c)],
    }
}
fn sum(id: usize, lo: i64, hi: i64, body: Expr) -> Expr {
    Expr::Sum {
        binder: Loop {
            binder: id,
            name: "i".into(),
            lo,
            hi,
        },
        body: b(body),
    }
}

type Reference = fn(&[f64]) -> Vec<f64>;

/// (name, expression, the same formula in plain Rust over `[x, y, v1, v2, v3]`)
fn cases() -> Vec<(&'static str, Expr, Reference)> {
    let m23 = Expr::Const {
        value: Matrix {
            rows: 2,
            cols: 3,
            data: vec![1.0, -2.0, 0.5, 3.0, 0.0, -1.0],
        },
    };
    vec![
        ("constant matrix", m23.clone(), |_| {
            vec![1.0, -2.0, 0.5, 3.0, 0.0, -1.0]
        }),
        ("vector variable", v(), |p| p[2..5].to_vec()),
        (
            "element",
            Expr::Elem {
                var: 2,
                index: IndexExpr {
                    constant: 2,
                    terms: vec![],
                },
            },
            |p| vec![p[3]],
        ),
        ("negation", Expr::Neg { arg: b(v()) }, |p| {
            p[2..5].iter().map(|a| -a).collect()
        }),
        ("scalar plus vector", add(x(), v()), |p| {
            p[2..5].iter().map(|a| p[0] + a).collect()
        }),
        ("vector minus scalar", sub(v(), y()), |p| {
            p[2..5].iter().map(|a| a - p[1]).collect()
        }),
        ("scalar times vector", mul(x(), v()), |p| {
            p[2..5].iter().map(|a| p[0] * a).collect()
        }),
        ("matrix times vector", mul(m23, v()), |p| {
            vec![p[2] - 2.0 * p[3] + 0.5 * p[4], 3.0 * p[2] - p[4]]
        }),
        (
            "inner product by transpose",
            mul(call(Func::Transpose, vec![v()]), v()),
            |p| vec![p[2] * p[2] + p[3] * p[3] + p[4] * p[4]],
        ),
        (
            "outer product",
            mul(v(), call(Func::Transpose, vec![v()])),
            |p| {
                let w = &p[2..5];
                (0..9).map(|k| w[k / 3] * w[k % 3]).collect()
            },
        ),
        (
            "vector over scalar",
            Expr::Div {
                lhs: b(v()),
                rhs: b(add(y(), k(1.0))),
            },
            |p| p[2..5].iter().map(|a| a / (p[1] + 1.0)).collect(),
        ),
        (
            "element-wise product",
            Expr::ElemMul {
                lhs: b(v()),
                rhs: b(v()),
            },
            |p| p[2..5].iter().map(|a| a * a).collect(),
        ),
        (
            "element-wise quotient",
            Expr::ElemDiv {
                lhs: b(v()),
                rhs: b(add(v(), x())),
            },
            |p| p[2..5].iter().map(|a| a / (a + p[0])).collect(),
        ),
        (
            "power",
            Expr::Pow {
                base: b(x()),
                exp: 2.5,
            },
            |p| vec![p[0].powf(2.5)],
        ),
        (
            "power zero",
            Expr::Pow {
                base: b(x()),
                exp: 0.0,
            },
            |_| vec![1.0],
        ),
        ("sqrt", call(Func::Sqrt, vec![mul(x(), y())]), |p| {
            vec![(p[0] * p[1]).sqrt()]
        }),
        ("exp", call(Func::Exp, vec![v()]), |p| {
            p[2..5].iter().map(|a| a.exp()).collect()
        }),
        ("log", call(Func::Log, vec![add(x(), y())]), |p| {
            vec![(p[0] + p[1]).ln()]
        }),
        ("abs", call(Func::Abs, vec![sub(x(), y())]), |p| {
            vec![(p[0] - p[1]).abs()]
        }),
        ("min", call(Func::Min, vec![x(), y()]), |p| {
            vec![p[0].min(p[1])]
        }),
        ("max", call(Func::Max, vec![v(), y()]), |p| {
            p[2..5].iter().map(|a| a.max(p[1])).collect()
        }),
        ("sum of a vector", call(Func::Sum, vec![v()]), |p| {
            vec![p[2] + p[3] + p[4]]
        }),
        ("transpose", call(Func::Transpose, vec![v()]), |p| {
            p[2..5].to_vec()
        }),
        (
            "loop over constant and variable elements",
            sum(
                7,
                1,
                3,
                mul(
                    Expr::ConstElem {
                        values: vec![2.0, -1.0, 4.0],
                        index: binder_ix(7, 1, 0),
                    },
                    Expr::Elem {
                        var: 2,
                        index: binder_ix(7, 1, 0),
                    },
                ),
            ),
            |p| vec![2.0 * p[2] - p[3] + 4.0 * p[4]],
        ),
        (
            "binder as a number, shifted index",
            sum(
                3,
                2,
                3,
                mul(
                    Expr::Binder { binder: 3 },
                    Expr::Elem {
                        var: 2,
                        index: binder_ix(3, 1, -1),
                    },
                ),
            ),
            |p| vec![2.0 * p[2] + 3.0 * p[3]],
        ),
        (
            "nested loops",
            sum(
                1,
                1,
                2,
                sum(
                    2,
                    1,
                    1,
                    mul(
                        Expr::Elem {
                            var: 2,
                            index: binder_ix(1, 1, 0),
                        },
                        Expr::Elem {
                            var: 2,
                            index: IndexExpr {
                                constant: 0,
                                terms: vec![(1, 1), (2, 1)],
                            },
                        },
                    ),
                ),
            ),
            |p| {
                let w = &p[2..5];
                vec![w[0] * w[1] + w[1] * w[2]]
            },
        ),
        ("empty loop", sum(4, 2, 1, x()), |_| vec![0.0]),
    ]
}

/// Deterministic points with every coordinate in [0.5, 2.5].
fn points() -> Vec<Vec<f64>> {
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    (0..25)
        .map(|_| {
            (0..5)
                .map(|_| {
                    s = s
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    0.5 + 2.0 * ((s >> 11) as f64 / (1u64 << 53) as f64)
                })
                .collect()
        })
        .collect()
}

#[test]
fn values_match_plain_rust_and_gradients_match_central_differences() {
    for (name, e, reference) in cases() {
        for p in points() {
            let at = Point::with_sizes(&p, &SIZES).expect("sizes add up");
            let d = eval_dual(&e, &at).unwrap_or_else(|err| panic!("{name}: {err}"));
            let want = reference(&p);
            assert_eq!(d.value.len(), want.len(), "{name}: number of elements");
            for (got, w) in d.value.iter().zip(&want) {
                assert!(
                    (got - w).abs() <= 1e-12 * (1.0 + w.abs()),
                    "{name}: {got} against {w}"
                );
            }
            // Values without gradients are the same numbers.
            let plain = eval_value(&e, &at).expect("evaluates");
            assert_eq!(plain.value, d.value, "{name}: value-only evaluation");
            for j in 0..p.len() {
                let h = 1e-6;
                let (mut up, mut down) = (p.clone(), p.clone());
                up[j] += h;
                down[j] -= h;
                let (fu, fd) = (reference(&up), reference(&down));
                for el in 0..want.len() {
                    let fd_grad = (fu[el] - fd[el]) / (2.0 * h);
                    let g = d.gradient(el)[j];
                    assert!(
                        (g - fd_grad).abs() <= 1e-6 * (1.0 + fd_grad.abs()),
                        "{name}: d(element {el})/d(value {j}) = {g}, central difference {fd_grad} at {p:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn every_variant_and_function_is_covered() {
    let mut seen = BTreeSet::new();
    let mut funcs = BTreeSet::new();
    for (_, e, _) in cases() {
        visit(&e, &mut seen, &mut funcs);
    }
    let all: BTreeSet<&str> = VARIANTS.into_iter().collect();
    assert_eq!(seen, all, "every Expr variant has a case");
    let all_funcs: BTreeSet<Func> = Func::ALL.into_iter().collect();
    assert_eq!(funcs, all_funcs, "every function has a case");
    for f in Func::ALL {
        assert_eq!(Func::from_name(f.name()), Some(f), "names round-trip");
    }
}

#[test]
fn expressions_without_a_value_give_typed_errors() {
    let p = [1.0, 2.0, 3.0, 4.0, 5.0];
    let at = Point::with_sizes(&p, &SIZES).expect("sizes add up");
    let err = |e: Expr| eval_dual(&e, &at).expect_err("no value");
    assert_eq!(
        err(Expr::Elem {
            var: 2,
            index: IndexExpr {
                constant: 4,
                terms: vec![]
            }
        }),
        EvalError::IndexOutOfRange { index: 4, len: 3 }
    );
    assert_eq!(
        err(Expr::Elem {
            var: 2,
            index: IndexExpr {
                constant: 0,
                terms: vec![]
            }
        }),
        EvalError::IndexOutOfRange { index: 0, len: 3 }
    );
    assert_eq!(
        err(Expr::Var { var: 3 }),
        EvalError::UnknownVariable { var: 3 }
    );
    assert_eq!(
        err(Expr::Binder { binder: 5 }),
        EvalError::UnboundBinder { binder: 5 }
    );
    assert_eq!(
        err(add(v(), call(Func::Transpose, vec![v()]))),
        EvalError::Shape {
            op: "add",
            lhs: (3, 1),
            rhs: (1, 3)
        }
    );
    assert_eq!(
        err(mul(v(), v())),
        EvalError::Shape {
            op: "multiply",
            lhs: (3, 1),
            rhs: (3, 1)
        }
    );
    assert_eq!(
        err(Expr::Div {
            lhs: b(x()),
            rhs: b(v())
        }),
        EvalError::Shape {
            op: "divide",
            lhs: (1, 1),
            rhs: (3, 1)
        }
    );
    assert_eq!(
        err(call(Func::Min, vec![x()])),
        EvalError::Arity {
            func: Func::Min,
            found: 1
        }
    );
    // Over scalar slots, a vector result is not a scalar.
    assert!(
        Point::with_sizes(&p, &[1, 1]).is_none(),
        "sizes must add up"
    );
    let three = [1.0, 2.0, 3.0];
    let vec_expr = Expr::Const {
        value: Matrix::column(vec![1.0, 2.0]),
    };
    assert_eq!(
        aro::ir::eval::value(&vec_expr, &three),
        Err(EvalError::NotScalar { rows: 2, cols: 1 })
    );
}
