use advobs::design::trace_inverse_ccp::{self as ccp, CcpSettings, Split};
use advobs::model::Problem;
use std::path::Path;

#[test]
fn scratch() {
    let file = std::env::var("FILE").unwrap();
    let rel: f64 = std::env::var("LREL")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.1);
    let maxit: usize = std::env::var("MAXIT")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(200);
    let split = if std::env::var("SCALED").is_ok() {
        Split::Scaled
    } else {
        Split::Paper
    };
    let psplit = if std::env::var("PSCALED").is_ok() {
        Split::Scaled
    } else {
        Split::Paper
    };
    let exact = std::env::var("EXACT").is_ok();
    let s = CcpSettings {
        max_iterations: maxit,
        split,
        p_split: psplit,
        relinearize_at_exact: exact,
        relative_delta: Some(1e-6),
        ..Default::default()
    };
    let p = Problem::load(Path::new(&file)).unwrap();
    let nom = advobs::lqr::lqr_for(&p).unwrap();
    let lambda = rel * nom.cost;
    let t0 = std::time::Instant::now();
    let mut last = 0.0;
    let r = ccp::solve_with_progress(&p, &nom, lambda, &s, &mut |rec| {
        eprintln!(
            "it {:4} trY {:.6} T {:.6} exc/l {:.9} feas {} mineigW {:.3e} dt {:.3}",
            rec.iteration,
            rec.trace_y.unwrap(),
            rec.t,
            rec.lq_excess / lambda,
            rec.feasible,
            rec.gramian_eigenvalues.last().unwrap_or(&f64::NAN),
            rec.seconds - last
        );
        last = rec.seconds;
    })
    .unwrap();
    eprintln!(
        "{file} lambda {lambda} status {:?} T {:?} slack {:e} ip {} sec {:.2}",
        r.status,
        r.metrics.trace_weps_inv_vinv,
        r.constraint_slack,
        r.solver.iterations,
        t0.elapsed().as_secs_f64()
    );
    for n in &r.notes {
        eprintln!("note: {}", &n[..n.len().min(300)]);
    }
}
