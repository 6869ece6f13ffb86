//! The LMI layer (`advobs::sdp`) against known answers: eigenvalue SDPs, the max-cut SDP of odd
//! cycles, Clarabel's own `basic_sdp` test problem, Schur-complement least squares, full-matrix
//! products, infeasibility detection, and Theorem 3's SDP (eq. (14), Algorithm 1) on the paper's
//! intuitive example.

use advobs::Mat;
use advobs::linalg::{care, lyap, lyap_adjoint, sym_eigenvalues, sym_sqrt};
use advobs::sdp::{Block, MatExpr, Model, SdpError, SdpSettings, SdpStatus};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

fn random_symmetric(n: usize, seed: u64) -> Mat {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let g = Mat::from_fn(n, n, |_, _| StandardNormal.sample(&mut rng));
    (&g + g.transpose()) * 0.5
}

fn random_matrix(r: usize, c: usize, seed: u64) -> Mat {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    Mat::from_fn(r, c, |_, _| StandardNormal.sample(&mut rng))
}

fn rel_err(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs().max(1.0)
}

/// `min tr(M X)` s.t. `tr X = 1`, `X ⪰ 0` equals `lambda_min(M)`; the duals are
/// `lambda_min` (trace constraint) and `M - lambda_min I` (the LMI).
#[test]
fn min_trace_equals_smallest_eigenvalue() {
    for (n, seed) in [(3, 1), (10, 2), (30, 3)] {
        let m = random_symmetric(n, seed);
        let lmin = *sym_eigenvalues(&m).last().unwrap();
        let mut model = Model::new();
        let x = model.sym_var(n);
        let xe = x.expr();
        let tr = model.equal(xe.trace(), 1.0).unwrap();
        let lmi = model.psd(&xe).unwrap();
        model.minimise(xe.dot(&m)).unwrap();
        let sol = model
            .solve(&SdpSettings::default())
            .unwrap()
            .require_optimal()
            .unwrap();
        assert!(
            rel_err(sol.objective, lmin) < 1e-6,
            "n = {n}: {} vs {lmin}",
            sol.objective
        );
        assert!(rel_err(sol.dual_objective, lmin) < 1e-6);
        assert!(sol.primal_residual < 1e-6 && sol.dual_residual < 1e-6);
        assert!(sol.iterations > 0);
        // Read-back: X is symmetric with unit trace, eval agrees with matrix().
        let xv = sol.matrix(&x);
        assert_eq!(xv, xv.transpose());
        assert!((xv.trace() - 1.0).abs() < 1e-7);
        assert!((sol.eval(&xe).unwrap() - &xv).norm() < 1e-15);
        assert!(rel_err(sol.eval_affine(&xe.dot(&m)).unwrap(), lmin) < 1e-6);
        // Duals.
        let y0 = sol.dual(&tr).unwrap()[(0, 0)];
        assert!(rel_err(y0, lmin) < 1e-6, "trace dual {y0} vs {lmin}");
        let y = sol.dual(&lmi).unwrap();
        let want = &m - Mat::identity(n, n) * lmin;
        assert!((&y - &want).norm() < 1e-5 * want.norm(), "LMI dual off");
    }
}

/// Goemans–Williamson SDP of the cycle `C_n` (n odd): `max (1/4) tr(L X)`, `diag X = 1`,
/// `X ⪰ 0` equals `(n/2)(1 + cos(pi/n))`, which is `(n/4) lambda_max(L)` for this
/// vertex-transitive graph.
#[test]
fn max_cut_of_odd_cycles() {
    for n in [5usize, 11] {
        let mut lap = Mat::zeros(n, n);
        for i in 0..n {
            let j = (i + 1) % n;
            lap[(i, i)] += 1.0;
            lap[(j, j)] += 1.0;
            lap[(i, j)] -= 1.0;
            lap[(j, i)] -= 1.0;
        }
        let closed = 0.5 * n as f64 * (1.0 + (std::f64::consts::PI / n as f64).cos());
        let spectral = 0.25 * n as f64 * sym_eigenvalues(&lap)[0];
        assert!(rel_err(closed, spectral) < 1e-12);

        let mut model = Model::new();
        let x = model.sym_var(n);
        let xe = x.expr();
        for i in 0..n {
            model.equal(xe.entry(i, i), 1.0).unwrap();
        }
        model.psd(&xe).unwrap();
        model.maximise(xe.dot(&lap) * 0.25).unwrap();
        let sol = model
            .solve(&SdpSettings::default())
            .unwrap()
            .require_optimal()
            .unwrap();
        assert!(
            rel_err(sol.objective, closed) < 1e-6,
            "C_{n}: {} vs {closed}",
            sol.objective
        );
        assert!(rel_err(sol.dual_objective, closed) < 1e-6);
        let xv = sol.matrix(&x);
        for i in 0..n {
            assert!((xv[(i, i)] - 1.0).abs() < 1e-7);
        }
    }
}

/// Clarabel's `tests/basic_sdp.rs`: `min 1/2 ||x||^2` s.t. `b - x` in the PSD triangle cone of
/// a 3x3 matrix (svec, off-diagonals scaled by sqrt 2), rebuilt with the layer.
#[test]
fn clarabel_basic_sdp_through_the_layer() {
    let b = [-3., 1., 4., 1., 2., 5.];
    let refsol = [
        -3.0729833267361095,
        0.3696004167288786,
        -0.022226685581313674,
        0.31441213129613066,
        -0.026739700851545107,
        -0.016084530571308823,
    ];
    let refobj = 4.840076866013861;

    let mut model = Model::new();
    let x: Vec<_> = (0..6).map(|_| model.scalar_var()).collect();
    // svec index of (i, j), i <= j: column-major upper triangle.
    let k = |i: usize, j: usize| j * (j + 1) / 2 + i;
    let f = std::f64::consts::FRAC_1_SQRT_2;
    let e = MatExpr::from_fn(3, 3, |i, j| {
        let (r, c) = if i <= j { (i, j) } else { (j, i) };
        let v = b[k(r, c)] - x[k(r, c)];
        if r == c { v } else { v * f }
    });
    model.psd(&e).unwrap();
    for xi in &x {
        model.add_square_penalty(&xi.expr(), 1.0).unwrap();
    }
    let sol = model
        .solve(&SdpSettings::default())
        .unwrap()
        .require_optimal()
        .unwrap();
    assert!((sol.objective - refobj).abs() <= 1e-6, "{}", sol.objective);
    for (xi, want) in x.iter().zip(refsol) {
        assert!((sol.value(xi) - want).abs() <= 1e-6);
    }
}

/// `X ⪰ 0` with `tr X = -1` is infeasible; the status says so and `require_optimal` refuses.
#[test]
fn infeasible_problem_reports_primal_infeasible() {
    let mut model = Model::new();
    let x = model.sym_var(3);
    let xe = x.expr();
    model.psd(&xe).unwrap();
    model.equal(xe.trace(), -1.0).unwrap();
    model.minimise(xe.entry(0, 1)).unwrap();
    let sol = model.solve(&SdpSettings::default()).unwrap();
    assert_eq!(sol.status, SdpStatus::PrimalInfeasible);
    assert!(sol.objective.is_nan());
    match sol.require_optimal() {
        Err(SdpError::NotOptimal { status, .. }) => assert_eq!(status, SdpStatus::PrimalInfeasible),
        other => panic!("expected NotOptimal, got {other:?}"),
    }
}

/// Schur complement: `[[t, (F x - g)'], [F x - g, I]] ⪰ 0` minimising `t` is least squares:
/// `t* = min ||F x - g||^2`, `x* = (F'F)^-1 F'g` (normal equations, solved densely).
#[test]
fn schur_complement_gives_least_squares() {
    let (m, n) = (6, 3);
    let fm = random_matrix(m, n, 7);
    let g = random_matrix(m, 1, 8);
    let ftf = fm.transpose() * &fm;
    let xls = ftf
        .clone()
        .cholesky()
        .unwrap()
        .solve(&(fm.transpose() * &g));
    let tls = (&fm * &xls - &g).norm_squared();

    let mut model = Model::new();
    let t = model.scalar_var();
    let x = model.mat_var(n, 1);
    let r = &fm * &x.expr() - &g;
    let rt = r.transpose();
    let tm = t.expr().to_mat();
    let lmi = MatExpr::block(&[
        &[Block::Expr(&tm), Block::Expr(&rt)],
        &[Block::Expr(&r), Block::Identity(1.0)],
    ]);
    assert_eq!(lmi.shape(), (m + 1, m + 1));
    model.psd(&lmi).unwrap();
    model.minimise(t).unwrap();
    let sol = model
        .solve(&SdpSettings::default())
        .unwrap()
        .require_optimal()
        .unwrap();
    assert!(
        rel_err(sol.value(&t), tls) < 1e-6,
        "{} vs {tls}",
        sol.value(&t)
    );
    assert!((sol.matrix(&x) - &xls).norm() < 1e-5 * xls.norm());
}

/// Full matrix variable through `C X D`: `min tr T` s.t. `C X D = E`, `[[I, X], [X', T]] ⪰ 0`
/// gives `X = C^-1 E D^-1` and `tr T = ||X||_F^2`.
#[test]
fn full_matrix_variable_with_two_sided_products() {
    let (r, c) = (2, 3);
    let cm = random_matrix(r, r, 11) + Mat::identity(r, r) * 3.0;
    let dm = random_matrix(c, c, 12) + Mat::identity(c, c) * 3.0;
    let em = random_matrix(r, c, 13);
    let want = cm.clone().try_inverse().unwrap() * &em * dm.clone().try_inverse().unwrap();

    let mut model = Model::new();
    let x = model.mat_var(r, c);
    let t = model.sym_var(c);
    let xe = x.expr();
    model
        .mat_eq(&(&cm * &xe * &dm), &MatExpr::from_const(&em))
        .unwrap();
    let xt = xe.transpose();
    let te = t.expr();
    model
        .psd(&MatExpr::block(&[
            &[Block::Identity(1.0), Block::Expr(&xe)],
            &[Block::Expr(&xt), Block::Expr(&te)],
        ]))
        .unwrap();
    model.minimise(te.trace()).unwrap();
    let sol = model
        .solve(&SdpSettings::default())
        .unwrap()
        .require_optimal()
        .unwrap();
    let xv = sol.matrix(&x);
    assert!((&xv - &want).norm() < 1e-6 * want.norm());
    assert!(rel_err(sol.objective, want.norm_squared()) < 1e-6);
    let tv = sol.matrix(&t);
    let xtx = want.transpose() * &want;
    assert!((&tv - &xtx).norm() < 1e-5 * xtx.norm());
}

/// Theorem 3, eq. (14) (Algorithm 1) on the paper's intuitive example:
/// `A = [[0, 1], [0, 0]]`, `B = [1; 1]`, `C = [1, 0]`, `Q = 0.2 I`, `R = 1`, `V = I`,
/// `lambda = 0.01`; the optimal `tr(C S C') = 0.805505716`. Cross-checks: with
/// `K = X S^-1`, the Lyapunov solutions give `tr(W V) = tr(C S C')` and the cost budget
/// `tr((P - P*) V) <= lambda`.
#[test]
fn algorithm1_sdp_on_the_intuitive_example() {
    let a = Mat::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
    let b = Mat::from_row_slice(2, 1, &[1.0, 1.0]);
    let c = Mat::from_row_slice(1, 2, &[1.0, 0.0]);
    let q = Mat::identity(2, 2) * 0.2;
    let r = Mat::identity(1, 1);
    let v = Mat::identity(2, 2);
    let lambda = 0.01;
    let pstar = care(&a, &b, &q, &r).unwrap().x;
    let budget = (&pstar * &v).trace() + lambda;
    let rh = sym_sqrt(&r);
    let (n, m) = (2, 1);

    let mut model = Model::new();
    let x = model.mat_var(m, n);
    let s = model.sym_var(n);
    let z = model.sym_var(m);
    let (xe, se, ze) = (x.expr(), s.expr(), z.expr());
    let lyap_eq =
        &a * &se + &b * &xe + &se * &a.transpose() + &xe.transpose() * &b.transpose() + &v;
    model.mat_eq_zero(&lyap_eq).unwrap();
    model.less_eq(se.dot(&q) + ze.trace(), budget).unwrap();
    let rx = &rh * &xe;
    let rxt = rx.transpose();
    model
        .psd(&MatExpr::block(&[
            &[Block::Expr(&ze), Block::Expr(&rx)],
            &[Block::Expr(&rxt), Block::Expr(&se)],
        ]))
        .unwrap();
    model.psd(&ze).unwrap();
    model.psd(&se).unwrap();
    let objective = (&c * &se * &c.transpose()).trace();
    model.minimise(objective.clone()).unwrap();
    let sol = model
        .solve(&SdpSettings::default())
        .unwrap()
        .require_optimal()
        .unwrap();
    let want = 0.805505716;
    assert!(
        rel_err(sol.objective, want) < 1e-6,
        "tr(CSC') = {} vs {want}",
        sol.objective
    );
    assert!(rel_err(sol.eval_affine(&objective).unwrap(), want) < 1e-6);

    // Second method: recover K = X S^-1 and recompute the Gramians by Lyapunov solves.
    let sv = sol.matrix(&s);
    let k = sol.matrix(&x) * sv.clone().try_inverse().unwrap();
    let acl = &a + &b * &k;
    let s2 = lyap(&acl, &v).unwrap().x;
    assert!((&s2 - &sv).norm() < 1e-5 * sv.norm());
    let w = lyap_adjoint(&acl, &(c.transpose() * &c)).unwrap().x;
    assert!(rel_err((&w * &v).trace(), want) < 1e-5);
    let p = lyap_adjoint(&acl, &(&q + k.transpose() * &r * &k))
        .unwrap()
        .x;
    assert!(((&p - &pstar) * &v).trace() <= lambda * (1.0 + 1e-4));
}
