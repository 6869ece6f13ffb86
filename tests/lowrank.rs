//! The low-rank solvers against the dense ones (issue #18): LR-ADI vs `linalg::lyap`, RADI vs
//! `linalg::care`, and the low-rank Problem 1 dual search vs `design::trace_dual::solve` on the
//! same problem. Bad Matrix Market files get typed errors naming file, line and column.
//!
//! The larger comparisons of the issue (heat n = 1600, network with 1000 nodes) take minutes
//! on the dense side and are `#[ignore]`d:
//! `cargo test --release --test lowrank -- --ignored --nocapture`.

use advobs::Mat;
use advobs::design::Status;
use advobs::design::trace_dual::{self, DualSettings};
use advobs::lowrank::adi::{AdiSettings, Operator, lyap_lr};
use advobs::lowrank::dual::{self, LowRankDualSettings, LowRankProblem};
use advobs::lowrank::generate::{self, SparseModel};
use advobs::lowrank::radi::{RadiSettings, care_lr};
use advobs::lowrank::sparse::{ShiftPool, ShiftPoolSettings, to_dense};
use advobs::lowrank::{LowRankError, mtx};
use advobs::model::Problem;

fn rel(a: &Mat, b: &Mat) -> f64 {
    (a - b).norm() / b.norm()
}

fn rel_f(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn spec(m: &Mat) -> f64 {
    advobs::linalg::spectral_norm(m)
}

#[test]
fn lr_adi_matches_dense_on_penzl_models() {
    for model in [
        generate::heat2d(20, 3, 2).unwrap(),
        generate::convection_diffusion2d(20, 2, 3).unwrap(),
    ] {
        let a = to_dense(&model.a);
        let mut pool = ShiftPool::new(&model.a, ShiftPoolSettings::default()).unwrap();
        // Controllability Gramian (F = A, G = B) and a closed loop's observability Gramian.
        let k = -Mat::from_fn(model.b.ncols(), a.nrows(), |i, j| {
            model.b[(j, i)] * 10.0 * (1.0 + i as f64)
        });
        let f_cl = &a + &model.b * &k;
        for (name, op, f, g) in [
            ("A", Operator::a(a.nrows()), a.clone(), model.b.clone()),
            (
                "(A+BK)'",
                Operator::closed_loop_adjoint(&model.b, &k),
                f_cl.transpose(),
                model.c.transpose(),
            ),
        ] {
            let lr = lyap_lr(&mut pool, &op, &g, &AdiSettings::default()).unwrap();
            let x = &lr.z * lr.z.transpose();
            let q = &g * g.transpose();
            let dense = advobs::linalg::lyap(&f, &q).unwrap();
            let r = rel(&x, &dense.x);
            assert!(r < 1e-8, "{}: {name}: X relative error {r:e}", model.name);
            // The residual of the low-rank solution, recomputed densely.
            let res = spec(&(&f * &x + &x * f.transpose() + &q)) / spec(&q);
            assert!(res < 1e-8, "{}: {name}: residual {res:e}", model.name);
            assert!(lr.residual < 1e-8 && (lr.residual - res).abs() < 1e-10);
        }
    }
}

#[test]
fn radi_matches_dense_care_on_penzl_models() {
    for model in [
        generate::heat2d(20, 2, 2).unwrap(),
        generate::convection_diffusion2d(20, 3, 2).unwrap(),
    ] {
        let a = to_dense(&model.a);
        let mut pool = ShiftPool::new(&model.a, ShiftPoolSettings::default()).unwrap();
        let lr = care_lr(
            &mut pool,
            &model.b,
            &model.cq,
            &model.r,
            &RadiSettings::default(),
        )
        .unwrap();
        let q = model.cq.transpose() * &model.cq;
        let dense = advobs::linalg::care(&a, &model.b, &q, &model.r).unwrap();
        let x = &lr.z * lr.z.transpose();
        let r = rel(&x, &dense.x);
        assert!(r < 1e-8, "{}: X relative error {r:e}", model.name);
        let rk = rel(&lr.k, &(-&dense.gain));
        assert!(rk < 1e-8, "{}: K relative error {rk:e}", model.name);
        let g = &model.b * &model.b.transpose(); // R = I
        let res = spec(&(a.transpose() * &x + &x * &a - &x * &g * &x + &q)) / spec(&q);
        assert!(res < 1e-8, "{}: residual {res:e}", model.name);
        assert!(lr.residual < 1e-8 && (lr.residual - res).abs() < 1e-10);
    }
}

/// The dense problem with `V = E E'` for a square invertible `E` (the dense path needs `V > 0`).
fn dense_problem(model: &SparseModel) -> Problem {
    let a = to_dense(&model.a);
    let q = model.cq.transpose() * &model.cq;
    let v = &model.e * model.e.transpose();
    Problem::new(
        None,
        a,
        model.b.clone(),
        model.c.clone(),
        q,
        model.r.clone(),
        v,
        Default::default(),
    )
    .unwrap()
}

/// Compare the low-rank and dense dual searches on the same problem (issue #18's criteria).
fn compare_dual(mut model: SparseModel, lambda_rel: f64) {
    let n = model.a.nrows();
    model.e = Mat::identity(n, n);
    let dp = dense_problem(&model);
    let dn = advobs::lqr::lqr_for(&dp).unwrap();
    let lambda = lambda_rel * dn.cost;
    let dense = trace_dual::solve(&dp, &dn, lambda, &DualSettings::default()).unwrap();
    assert_eq!(dense.status, Status::Converged);

    let lp = LowRankProblem::from_model(&model, ShiftPoolSettings::default()).unwrap();
    let ln = dual::lqr(&lp, &RadiSettings::default()).unwrap();
    assert!(
        rel_f(ln.cost, dn.cost) < 1e-8,
        "J*: {} vs {}",
        ln.cost,
        dn.cost
    );
    let lr = dual::solve(&lp, &ln, lambda, &LowRankDualSettings::default()).unwrap();
    assert_eq!(lr.status, Status::Converged, "{:?}", lr.notes);
    let name = &model.name;
    let (nu_d, nu_l) = (dense.dual_multiplier.unwrap(), lr.dual_multiplier.unwrap());
    assert!(rel_f(nu_l, nu_d) < 1e-6, "{name}: nu* {nu_l:e} vs {nu_d:e}");
    let rk = rel(&lr.k, &dense.metrics.k);
    assert!(rk < 1e-6, "{name}: K relative error {rk:e}");
    let rj = rel_f(lr.lq_cost, dense.metrics.lq_cost);
    assert!(
        rj < 1e-8,
        "{name}: J_s {} vs {} ({rj:e})",
        lr.lq_cost,
        dense.metrics.lq_cost
    );
    let rw = rel_f(lr.trace_wv, dense.metrics.trace_wv);
    assert!(
        rw < 1e-8,
        "{name}: tr(WV) {} vs {} ({rw:e})",
        lr.trace_wv,
        dense.metrics.trace_wv
    );
    assert!(lr.evidence.max_residual < 1e-8, "{:?}", lr.evidence);
    println!(
        "{name}: nu* {nu_l:.6e} (dense {nu_d:.6e}), K rel {rk:.1e}, J_s rel {rj:.1e}, tr(WV) rel \
         {rw:.1e}; low-rank {:.2} s ({} CARE solves, {} factorisations), dense {:.2} s",
        lr.solve_seconds,
        lr.riccati_solves,
        lr.evidence.pool.factorizations,
        dense.solver.solve_seconds
    );
}

#[test]
fn dual_search_matches_dense_heat_169() {
    compare_dual(generate::heat2d(13, 2, 3).unwrap(), 0.1);
}

#[test]
fn dual_search_matches_dense_network_150() {
    compare_dual(generate::network(150, 2, 3, 1).unwrap(), 0.05);
}

/// `Problem::new` runs the PBH controllability test, which costs minutes at n = 400 for these
/// weakly controllable models (and hours at n = 1600): the larger sizes use [`compare_direct`].
#[test]
#[ignore = "the dense Problem's PBH test takes minutes: cargo test --release --test lowrank -- --ignored"]
fn dual_search_matches_dense_heat_400() {
    compare_dual(generate::heat2d(20, 2, 3).unwrap(), 0.1);
}

/// The low-rank result against dense recomputations at its own multiplier and gain (the dense
/// path cannot build these problems in reasonable time, or at all when `V = EE'` is singular):
/// - `K` against the dense LQR gain for `Q + C'C/nu*` (`linalg::care`);
/// - `nu*` to `1e-6`: the dense excess (Lemma 1, `linalg::lyap_adjoint`) at `nu* (1 - 1e-6)`
///   exceeds `lambda` and at `nu* (1 + 1e-6)` falls below it (the excess decreases in `nu`);
/// - the excess, `J_s = tr(E'PE)`, `tr(WV)`, `tr(W)` against the dense equations at `K`.
fn compare_direct(model: &SparseModel, lambda_rel: f64) {
    let lp = LowRankProblem::from_model(model, ShiftPoolSettings::default()).unwrap();
    let ln = dual::lqr(&lp, &RadiSettings::default()).unwrap();
    let lambda = lambda_rel * ln.cost;
    let lr = dual::solve(&lp, &ln, lambda, &LowRankDualSettings::default()).unwrap();
    assert_eq!(lr.status, Status::Converged, "{:?}", lr.notes);
    assert!(lr.evidence.max_residual < 1e-8, "{:?}", lr.evidence);
    let a = to_dense(&model.a);
    let (b, c, e, r) = (&model.b, &model.c, &model.e, &model.r);
    let q = model.cq.transpose() * &model.cq;
    let dense_star = advobs::linalg::care(&a, b, &q, r).unwrap();
    let kstar = -&dense_star.gain;
    let tr = |m: &Mat| (e.transpose() * m * e).trace();
    assert!(rel_f(ln.cost, tr(&dense_star.x)) < 1e-8, "J*");
    let gain = |nu: f64| {
        -advobs::linalg::care(&a, b, &(&q + c.transpose() * c / nu), r)
            .unwrap()
            .gain
    };
    let excess = |k: &Mat| {
        let kt = k - &kstar;
        let f = &a + b * k;
        tr(
            &advobs::linalg::lyap_adjoint(&f, &(kt.transpose() * r * &kt))
                .unwrap()
                .x,
        )
    };
    let nu = lr.dual_multiplier.unwrap();
    let kd = gain(nu);
    let rk = rel(&lr.k, &kd);
    assert!(rk < 1e-6, "{}: K vs dense LQR at nu*: {rk:e}", model.name);
    assert!(
        excess(&gain(nu * (1.0 - 1e-6))) > lambda,
        "{}: nu* too small",
        model.name
    );
    assert!(
        excess(&gain(nu * (1.0 + 1e-6))) < lambda,
        "{}: nu* too large",
        model.name
    );
    let f = &a + b * &lr.k;
    let p = advobs::linalg::lyap_adjoint(&f, &(&q + lr.k.transpose() * r * &lr.k)).unwrap();
    let w = advobs::linalg::lyap_adjoint(&f, &(c.transpose() * c)).unwrap();
    let name = &model.name;
    let checks = [
        ("excess", lr.lq_excess, excess(&lr.k)),
        ("J_s", lr.lq_cost, tr(&p.x)),
        ("tr(WV)", lr.trace_wv, tr(&w.x)),
        ("tr(W)", lr.trace_w, w.x.trace()),
    ];
    for (what, low, dense) in checks {
        assert!(
            rel_f(low, dense) < 1e-8,
            "{name}: {what} {low:e} vs dense {dense:e}"
        );
    }
    assert!(
        rel_f(lr.lq_excess, lambda) < 1e-8,
        "the constraint is active at nu*"
    );
    println!(
        "{name}: nu* {nu:.6e}, K rel {rk:.1e}; low-rank {:.2} s ({} CARE solves, {} factorisations, max residual {:.1e})",
        lr.solve_seconds,
        lr.riccati_solves,
        lr.evidence.pool.factorizations,
        lr.evidence.max_residual
    );
}

/// Low-rank `V = EE'` (3 columns, `V` singular), non-symmetric `A` (complex shifts).
#[test]
fn low_rank_v_quantities_match_dense_recomputation() {
    compare_direct(&generate::convection_diffusion2d(16, 2, 2).unwrap(), 0.2);
}

#[test]
#[ignore = "dense recomputation at n = 1600 takes minutes: cargo test --release --test lowrank -- --ignored"]
fn dual_search_matches_dense_heat_1600() {
    compare_direct(&generate::heat2d(40, 3, 3).unwrap(), 0.1);
}

#[test]
#[ignore = "dense recomputation at n = 1000 takes minutes: cargo test --release --test lowrank -- --ignored"]
fn dual_search_matches_dense_network_1000() {
    compare_direct(&generate::network(1000, 3, 4, 2).unwrap(), 0.1);
}

#[test]
fn constraint_inactive_and_blind_adversary() {
    let mut model = generate::heat2d(12, 2, 2).unwrap();
    let lp = LowRankProblem::from_model(&model, ShiftPoolSettings::default()).unwrap();
    let ln = dual::lqr(&lp, &RadiSettings::default()).unwrap();
    // A huge lambda cannot be reached: the excess stays below it over the whole range.
    let settings = LowRankDualSettings {
        range: 1e3,
        ..Default::default()
    };
    let lr = dual::solve(&lp, &ln, 1e6 * ln.cost, &settings).unwrap();
    assert_eq!(lr.status, Status::ConstraintInactive);
    assert!(lr.constraint_slack > 0.0);
    // C = 0: K* is optimal.
    model.c = Mat::zeros(2, model.a.nrows());
    let lp = LowRankProblem::from_model(&model, ShiftPoolSettings::default()).unwrap();
    let lr = dual::solve(&lp, &ln, 0.1 * ln.cost, &LowRankDualSettings::default()).unwrap();
    assert_eq!(lr.status, Status::Converged);
    assert_eq!(lr.k, *ln.k());
    assert_eq!(lr.trace_wv, 0.0);
}

#[test]
fn bad_problems_get_typed_errors() {
    let model = generate::heat2d(10, 2, 2).unwrap();
    let n = model.a.nrows();
    let build = |f: &dyn Fn(&mut SparseModel)| {
        let mut m = model.clone();
        f(&mut m);
        LowRankProblem::from_model(&m, ShiftPoolSettings::default()).unwrap_err()
    };
    let e = build(&|m| m.b = Mat::zeros(n + 1, 2));
    assert!(matches!(e, LowRankError::Dimension { .. }), "{e}");
    let e = build(&|m| m.e[(3, 1)] = f64::NAN);
    assert_eq!(
        e.to_string(),
        "V_factor (E) has a non-finite entry at row 4, column 2 (1-based)"
    );
    let e = build(&|m| m.r = Mat::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]));
    assert!(matches!(e, LowRankError::RNotPositive { .. }), "{e}");
    let e = build(&|m| m.cq = Mat::zeros(2, n - 1));
    assert!(e.to_string().contains("Q_factor (Cq)"), "{e}");
    // An unstable A: RADI (from X = 0) diverges and says so.
    let mut unstable = model.clone();
    let mut dense_a = to_dense(&unstable.a);
    for i in 0..n {
        dense_a[(i, i)] += 2000.0;
    }
    unstable.a = advobs::lowrank::sparse::from_dense(&dense_a);
    let lp = LowRankProblem::from_model(&unstable, ShiftPoolSettings::default()).unwrap();
    let settings = RadiSettings {
        max_iterations: 300,
        ..Default::default()
    };
    match dual::lqr(&lp, &settings) {
        Err(LowRankError::NotConverged { .. }) | Err(LowRankError::Check { .. }) => {}
        other => panic!("expected a convergence error, got {other:?}"),
    }
}

#[test]
fn matrix_market_files_round_trip_and_bad_files_are_reported() {
    let dir = tempfile::tempdir().unwrap();
    let model = generate::network(40, 2, 2, 3).unwrap();
    let pa = dir.path().join("A.mtx");
    let pb = dir.path().join("B.mtx");
    mtx::write_sparse(&pa, &model.a).unwrap();
    mtx::write_dense(&pb, &model.b).unwrap();
    assert_eq!(
        to_dense(&mtx::read_sparse(&pa).unwrap()),
        to_dense(&model.a)
    );
    assert_eq!(mtx::read_dense(&pb).unwrap(), model.b);
    // The committed bad files.
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/lowrank");
    for (file, line, needle) in [
        ("bad_index.mtx", 4, "row index 5 is out of range 1..=3"),
        ("bad_nan.mtx", 5, "non-finite value 'NaN'"),
        ("bad_count.mtx", 6, "declares 4"),
        ("bad_banner.mtx", 1, "banner"),
    ] {
        let e = mtx::read_sparse(&data.join(file)).unwrap_err();
        match &e {
            LowRankError::Mtx {
                line: l,
                message,
                origin,
                ..
            } => {
                assert_eq!(*l, line, "{file}: {e}");
                assert!(message.contains(needle), "{file}: {e}");
                assert!(origin.ends_with(file));
            }
            other => panic!("{file}: expected an Mtx error, got {other:?}"),
        }
        assert_eq!(e.to_string().lines().count(), 1);
    }
    let e = mtx::read_sparse(&data.join("missing.mtx")).unwrap_err();
    assert!(matches!(e, LowRankError::Io { .. }), "{e}");
    assert!(e.to_string().contains("missing.mtx"));
}
