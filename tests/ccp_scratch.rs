use advobs::design::trace_inverse_ccp::{self as ccp, CcpSettings, Split};
use advobs::model::Problem;
use std::path::Path;

fn run(file: &str, lambda: f64, s: &CcpSettings) {
    let p = Problem::load(Path::new(file)).unwrap();
    let nom = advobs::lqr::lqr_for(&p).unwrap();
    let t0 = std::time::Instant::now();
    let r = ccp::solve_with_progress(&p, &nom, lambda, s, &mut |rec| {
        eprintln!("it {:4} trY {:.6} T {:.6} exc {:.9e} feas {} eigW {:?} t {:.2}", rec.iteration, rec.trace_y.unwrap(), rec.t, rec.lq_excess, rec.feasible, rec.gramian_eigenvalues, rec.seconds);
    }).unwrap();
    eprintln!("{file} lambda {lambda} status {:?} T {:?} slack {:e} cl {} ip {} sec {:.2}", r.status, r.metrics.trace_weps_inv_vinv, r.constraint_slack, r.metrics.closed_loop, r.solver.iterations, t0.elapsed().as_secs_f64());
    eprintln!("trW {} trWinv {:?} eig {:?}", r.metrics.trace_w, r.metrics.trace_winv, r.metrics.gramian_eigenvalues);
    for n in &r.notes { eprintln!("note: {n}"); }
}

#[test]
fn scratch() {
    let which = std::env::var("CASE").unwrap_or_default();
    let maxit: usize = std::env::var("MAXIT").ok().and_then(|s| s.parse().ok()).unwrap_or(200);
    let split = if std::env::var("SCALED").is_ok() { Split::Scaled } else { Split::Paper };
    let psplit = if std::env::var("PSCALED").is_ok() { Split::Scaled } else { Split::Paper };
    let exact = std::env::var("EXACT").is_ok();
    let mut s = CcpSettings { max_iterations: maxit, split, p_split: psplit, relinearize_at_exact: exact, ..Default::default() };
    match which.as_str() {
        "i01" => run("examples/intuitive.toml", 0.01, &s),
        "i1" => run("examples/intuitive.toml", 0.1, &s),
        "adm" => { s.epsilon = 1e-5; s.delta = 10.0; run("examples/admire.toml", 1.0, &s) }
        _ => {}
    }
}
