//! End-to-end check: clarabel's own `basic_sdp` problem (PSD cone) solved
//! with this crate providing BLAS/LAPACK.
#![allow(non_snake_case)]

use advobs_lapack as _;
use clarabel::algebra::*;
use clarabel::solver::*;

#[test]
fn basic_sdp_feasible() {
    // clarabel-0.11.1/tests/basic_sdp.rs
    let P = CscMatrix::<f64>::identity(6);
    let A = CscMatrix::identity(6);
    let c = vec![0.0; 6];
    let b = vec![-3., 1., 4., 1., 2., 5.];
    let cones = vec![PSDTriangleConeT(3)];
    let refsol: [f64; 6] = [
        -3.0729833267361095,
        0.3696004167288786,
        -0.022226685581313674,
        0.31441213129613066,
        -0.026739700851545107,
        -0.016084530571308823,
    ];
    let refobj: f64 = 4.840076866013861;

    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&P, &c, &A, &b, &cones, settings).unwrap();
    solver.solve();

    assert_eq!(solver.solution.status, SolverStatus::Solved);
    let obj = solver.info.cost_primal;
    assert!(
        ((obj - refobj) / refobj).abs() <= 1e-6,
        "objective {obj} != {refobj}"
    );
    let dist: f64 = solver
        .solution
        .x
        .iter()
        .zip(refsol)
        .map(|(x, r): (&f64, f64)| (x - r).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(dist <= 1e-6, "solution off by {dist}");
}

#[test]
fn example_sdp() {
    // clarabel-0.11.1/examples/rust/example_sdp.rs
    let n = 3;
    let nvec = (n * (n + 1)) >> 1;
    let P = CscMatrix::zeros((nvec, nvec));
    let c = vec![1., 0., 1., 0., 0., 1.];
    let sqrt2 = 2f64.sqrt();
    let A = CscMatrix::from(&[
        [-1., 0., 0., 0., 0., 0.],
        [0., -sqrt2, 0., 0., 0., 0.],
        [0., 0., -1., 0., 0., 0.],
        [0., 0., 0., -sqrt2, 0., 0.],
        [0., 0., 0., 0., -sqrt2, 0.],
        [0., 0., 0., 0., 0., -1.],
        [1., 4., 3., 8., 10., 6.],
    ]);
    let mut b = vec![0.0; 6];
    b.push(1.);
    let cones = vec![PSDTriangleConeT(n), ZeroConeT(1)];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&P, &c, &A, &b, &cones, settings).unwrap();
    solver.solve();
    assert_eq!(solver.solution.status, SolverStatus::Solved);
    // min trace(X) s.t. <C, X> = 1, X PSD: the objective is positive and
    // the constraint holds at the solution.
    let x = &solver.solution.x;
    let lhs = x[0] + 4.0 * x[1] + 3.0 * x[2] + 8.0 * x[3] + 10.0 * x[4] + 6.0 * x[5];
    assert!(
        (lhs - 1.0).abs() < 1e-7,
        "constraint residual {}",
        lhs - 1.0
    );
    assert!(solver.info.cost_primal > 0.0);
}

/// The f32 instantiation of clarabel's dense engines links and runs too.
#[test]
fn basic_sdp_f32() {
    let P = CscMatrix::<f32>::identity(6);
    let A = CscMatrix::<f32>::identity(6);
    let c = vec![0.0f32; 6];
    let b = vec![-3f32, 1., 4., 1., 2., 5.];
    let cones = vec![PSDTriangleConeT(3)];
    let settings = DefaultSettingsBuilder::<f32>::default()
        .verbose(false)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&P, &c, &A, &b, &cones, settings).unwrap();
    solver.solve();
    assert!(matches!(
        solver.solution.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    ));
    assert!((solver.info.cost_primal - 4.840077).abs() < 1e-2);
}

/// A larger PSD cone: min t s.t. t I - M is PSD has optimum lambda_max(M).
/// Exercises the faer-backed paths (n = 40 > every small-size threshold).
#[test]
fn lambda_max_lmi() {
    let n = 40usize;
    let mut seed = 0x1234_5678_9abc_def0u64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut m = vec![0.0f64; n * n];
    for j in 0..n {
        for i in 0..=j {
            let v = rnd();
            m[i + j * n] = v;
            m[j + i * n] = v;
        }
    }
    // svec: upper triangle by columns, off-diagonals scaled by sqrt(2)
    let sqrt2 = 2f64.sqrt();
    let nvec = n * (n + 1) / 2;
    let mut b = Vec::with_capacity(nvec);
    let mut a_rows = Vec::new();
    for j in 0..n {
        for i in 0..=j {
            if i == j {
                b.push(-m[i + j * n]);
                a_rows.push(b.len() - 1);
            } else {
                b.push(-sqrt2 * m[i + j * n]);
            }
        }
    }
    // s = b - A t = svec(t I - M)  =>  A = -svec(I)
    let A = CscMatrix::new(nvec, 1, vec![0, n], a_rows, vec![-1.0; n]);
    let P = CscMatrix::<f64>::zeros((1, 1));
    let c = vec![1.0];
    let cones = vec![PSDTriangleConeT(n)];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&P, &c, &A, &b, &cones, settings).unwrap();
    solver.solve();
    assert_eq!(solver.solution.status, SolverStatus::Solved);

    // reference: largest eigenvalue by faer directly
    let mf = faer::Mat::<f64>::from_fn(n, n, |i, j| m[i + j * n]);
    let ev = mf.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
    let lmax = ev.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let t = solver.solution.x[0];
    assert!(
        (t - lmax).abs() <= 1e-6 * (1.0 + lmax.abs()),
        "t = {t}, lambda_max = {lmax}"
    );
}
