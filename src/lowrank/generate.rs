//! Benchmark models for the low-rank solvers, generated (never downloaded).
//!
//! - [`heat2d`] and [`convection_diffusion2d`]: Penzl's finite-difference models (LYAPACK's
//!   `fdm_2d_matrix` and demo `demo_l1`): the operator `Lu = Δu - f1 u_x - f2 u_y` on the unit
//!   square with homogeneous Dirichlet conditions, central differences on an `N x N` interior
//!   grid (`h = 1/(N+1)`, `n = N^2`, the unknown at `(x_i, y_j)` has index `i + N j`); heat:
//!   `f1 = f2 = 0` (symmetric, real spectrum), convection–diffusion: `f1 = 10 x`, `f2 = 100 y`
//!   (non-symmetric, complex eigenvalues once the cell Péclet number `50 h` exceeds 1).
//!   Inputs act on `0.1 < x <= 0.3` (the `y`-range split into `m` bands, LYAPACK's `B` region),
//!   the adversary's sensors average the temperature over `0.7 < x <= 0.9` (split into `p`
//!   bands, LYAPACK's `C` region), the performance output `Cq` is the mean over the whole square
//!   and over the centre `0.4 < x, y <= 0.6`, `R = I`, and `V = EE'` with `E` the three
//!   smoothest Dirichlet modes `sin(a pi x) sin(b pi y)`, `(a, b) = (1,1), (2,1), (1,2)`,
//!   normalised.
//! - [`network`]: a random sparse network: a ring plus random chords with weights in
//!   `[0.5, 1.5]`, `A = -(L + D)` with the graph Laplacian `L` and a stable diagonal `D` with
//!   entries in `[0.05, 0.5]` (symmetric negative definite), inputs at `m` random nodes, the
//!   adversary's sensors at `p` other random nodes, `Cq` the states of two further nodes and the
//!   network mean, `R = I`, `E` the indicators of three random nodes.

use super::LowRankError;
use super::sparse::SparseMat;
use crate::Mat;
use faer::sparse::Triplet;
use rand::{Rng, SeedableRng};

/// A generated sparse plant with low-rank weights (the low-rank setting of [`super`]).
#[derive(Debug, Clone)]
pub struct SparseModel {
    /// A short description.
    pub name: String,
    /// Sparse `A` (`n x n`).
    pub a: SparseMat,
    /// Inputs `B` (`n x m`).
    pub b: Mat,
    /// The adversary's sensors `C` (`p x n`).
    pub c: Mat,
    /// Performance output `Cq` (`Q = Cq'Cq`).
    pub cq: Mat,
    /// Input weight `R` (`m x m`).
    pub r: Mat,
    /// Initial-state factor `E` (`V = EE'`).
    pub e: Mat,
}

/// Write `model` as a sparse problem file: `dir/problem.toml` referring to `A.mtx` (coordinate
/// format), `B.mtx`, `C.mtx`, `Cq.mtx` (`weights.Q_factor`) and `E.mtx` (`weights.V_factor`)
/// (array format), with `R` inline (the format of [`crate::model::sparse`]). Creates `dir`;
/// returns the path of `problem.toml`. No `lambda` is written: give it on the command line.
///
/// Every file is written atomically and `dir/manifest.json` last
/// ([`crate::report::output::OutputDir`]): a run killed halfway leaves no file that looks
/// complete and no manifest.
pub fn write_problem(
    model: &SparseModel,
    dir: &std::path::Path,
) -> Result<std::path::PathBuf, LowRankError> {
    let io = |e: crate::report::output::OutputError| LowRankError::Io {
        origin: dir.display().to_string(),
        message: e.to_string(),
    };
    let mut out = crate::report::output::OutputDir::open(dir, &[]).map_err(io)?;
    out.write("A.mtx", super::mtx::sparse_to_string(&model.a).as_bytes())
        .map_err(io)?;
    for (name, m) in [
        ("B.mtx", &model.b),
        ("C.mtx", &model.c),
        ("Cq.mtx", &model.cq),
        ("E.mtx", &model.e),
    ] {
        out.write(name, super::mtx::dense_to_string(m).as_bytes())
            .map_err(io)?;
    }
    let rows: Vec<String> = (0..model.r.nrows())
        .map(|i| {
            let row: Vec<String> = (0..model.r.ncols())
                .map(|j| format!("{:?}", model.r[(i, j)]))
                .collect();
            format!("[{}]", row.join(", "))
        })
        .collect();
    let (n, m, p) = (model.a.nrows(), model.b.ncols(), model.c.nrows());
    let text = format!(
        "# Sparse problem file written by advobs {} (generated, reproducible).\n\
         # n = {n} states, m = {m} inputs, p = {p} adversary sensors.\n\
         # A is a coordinate Matrix Market file, so `advobs design` solves Problem 1 in\n\
         # low-rank form; give lambda on the command line, e.g. --lambda 0.1 --relative.\n\
         name = {:?}\n\n\
         [plant]\n\
         A = {{ file = \"A.mtx\" }}\n\
         B = {{ file = \"B.mtx\" }}\n\n\
         [adversary]\n\
         C = {{ file = \"C.mtx\" }}\n\n\
         [weights]\n\
         # Q = Cq'Cq and V = EE' (the low-rank factors).\n\
         Q_factor = {{ file = \"Cq.mtx\" }}\n\
         R = [{}]\n\
         V_factor = {{ file = \"E.mtx\" }}\n",
        env!("CARGO_PKG_VERSION"),
        model.name,
        rows.join(", ")
    );
    out.write("problem.toml", text.as_bytes()).map_err(io)?;
    out.finish().map_err(io)?;
    Ok(dir.join("problem.toml"))
}

/// The grid size `N` whose `N^2` is nearest to `n` (at least 1).
pub fn grid_for(n: usize) -> usize {
    let mut g = (n as f64).sqrt().round() as usize;
    // Integer correction of the floating-point square root.
    while g > 1 && (g - 1) * (g - 1) >= n {
        g -= 1;
    }
    while (g + 1) * (g + 1) <= n {
        g += 1;
    }
    if g * g < n && (g + 1) * (g + 1) - n < n - g * g {
        g += 1;
    }
    g.max(1)
}

fn check_count(name: &'static str, v: usize, max: usize) -> Result<(), LowRankError> {
    if v == 0 || v > max {
        return Err(LowRankError::BadParameter {
            name,
            requirement: "between 1 and 8",
            value: v as f64,
        });
    }
    Ok(())
}

fn fdm_2d(grid: usize, f1: impl Fn(f64, f64) -> f64, f2: impl Fn(f64, f64) -> f64) -> SparseMat {
    let n = grid * grid;
    let h = 1.0 / (grid + 1) as f64;
    let (h2, h2inv) = (2.0 * h, 1.0 / (h * h));
    let mut t = Vec::with_capacity(5 * n);
    for j in 0..grid {
        for i in 0..grid {
            let (x, y) = ((i + 1) as f64 * h, (j + 1) as f64 * h);
            let k = i + grid * j;
            let (cx, cy) = (f1(x, y) / h2, f2(x, y) / h2);
            t.push(Triplet::new(k, k, -4.0 * h2inv));
            if i + 1 < grid {
                t.push(Triplet::new(k, k + 1, h2inv - cx));
            }
            if i > 0 {
                t.push(Triplet::new(k, k - 1, h2inv + cx));
            }
            if j + 1 < grid {
                t.push(Triplet::new(k, k + grid, h2inv - cy));
            }
            if j > 0 {
                t.push(Triplet::new(k, k - grid, h2inv + cy));
            }
        }
    }
    // unwrap: all indices are below n by construction.
    SparseMat::try_new_from_triplets(n, n, &t).unwrap()
}

/// Columns: indicator (`average = false`) or mean (`true`) over each region.
fn regions(
    grid: usize,
    regions: &[(f64, f64, f64, f64)],
    average: bool,
) -> Result<Mat, LowRankError> {
    let n = grid * grid;
    let h = 1.0 / (grid + 1) as f64;
    let mut m = Mat::zeros(n, regions.len());
    for (c, &(x0, x1, y0, y1)) in regions.iter().enumerate() {
        let mut count = 0usize;
        for j in 0..grid {
            for i in 0..grid {
                let (x, y) = ((i + 1) as f64 * h, (j + 1) as f64 * h);
                if x > x0 && x <= x1 && y > y0 && y <= y1 {
                    m[(i + grid * j, c)] = 1.0;
                    count += 1;
                }
            }
        }
        if count == 0 {
            return Err(LowRankError::Failed(format!(
                "grid {grid} x {grid} is too coarse: the region {x0} < x <= {x1}, {y0} < y <= {y1} \
                 holds no grid point"
            )));
        }
        if average {
            m.column_mut(c).scale_mut(1.0 / count as f64);
        }
    }
    Ok(m)
}

fn bands(x0: f64, x1: f64, k: usize) -> Vec<(f64, f64, f64, f64)> {
    (0..k)
        .map(|i| (x0, x1, i as f64 / k as f64, (i + 1) as f64 / k as f64))
        .collect()
}

fn square_model(
    name: String,
    a: SparseMat,
    grid: usize,
    inputs: usize,
    outputs: usize,
) -> Result<SparseModel, LowRankError> {
    let b = regions(grid, &bands(0.1, 0.3, inputs), false)?;
    let c = regions(grid, &bands(0.7, 0.9, outputs), true)?.transpose();
    let cq = regions(grid, &[(0.0, 1.0, 0.0, 1.0), (0.4, 0.6, 0.4, 0.6)], true)?.transpose();
    let h = 1.0 / (grid + 1) as f64;
    let n = grid * grid;
    let modes = [(1.0, 1.0), (2.0, 1.0), (1.0, 2.0)];
    let mut e = Mat::from_fn(n, modes.len(), |k, c| {
        let (i, j) = (k % grid, k / grid);
        let (x, y) = ((i + 1) as f64 * h, (j + 1) as f64 * h);
        let (a, b) = modes[c];
        (a * std::f64::consts::PI * x).sin() * (b * std::f64::consts::PI * y).sin()
    });
    for mut col in e.column_iter_mut() {
        let nrm = col.norm();
        col.scale_mut(1.0 / nrm);
    }
    Ok(SparseModel {
        name,
        a,
        b,
        c,
        cq,
        r: Mat::identity(inputs, inputs),
        e,
    })
}

/// Penzl's heat model on an `N x N` grid (`n = N^2`, module docs) with `inputs` actuators and
/// `outputs` sensors (each 1..=8); `grid >= 10` so that every region holds grid points.
pub fn heat2d(grid: usize, inputs: usize, outputs: usize) -> Result<SparseModel, LowRankError> {
    penzl_2d("heat2d", grid, (inputs, outputs), |_, _| 0.0, |_, _| 0.0)
}

/// Penzl's convection–diffusion model (`f1 = 10x`, `f2 = 100y`, module docs).
pub fn convection_diffusion2d(
    grid: usize,
    inputs: usize,
    outputs: usize,
) -> Result<SparseModel, LowRankError> {
    let (f1, f2) = (|x: f64, _: f64| 10.0 * x, |_: f64, y: f64| 100.0 * y);
    penzl_2d("convection-diffusion2d", grid, (inputs, outputs), f1, f2)
}

/// The model of Penzl's 2-D family named `label`: the finite-difference operator of the
/// convection field `(f1, f2)` on a `grid x grid` grid, with the regions of the module docs for
/// the inputs and outputs (each 1..=8).
fn penzl_2d(
    label: &str,
    grid: usize,
    (inputs, outputs): (usize, usize),
    f1: impl Fn(f64, f64) -> f64,
    f2: impl Fn(f64, f64) -> f64,
) -> Result<SparseModel, LowRankError> {
    check_count("inputs", inputs, 8)?;
    check_count("outputs", outputs, 8)?;
    let a = fdm_2d(grid, f1, f2);
    let name = format!(
        "{label} N={grid} (n={}), m={inputs}, p={outputs}",
        grid * grid
    );
    square_model(name, a, grid, inputs, outputs)
}

/// A random sparse network of `nodes` nodes (module docs), reproducible from `seed`.
/// `nodes >= inputs + sensors + 5`.
pub fn network(
    nodes: usize,
    inputs: usize,
    sensors: usize,
    seed: u64,
) -> Result<SparseModel, LowRankError> {
    check_count("inputs", inputs, 8)?;
    check_count("sensors", sensors, 8)?;
    if nodes < inputs + sensors + 5 {
        return Err(LowRankError::BadParameter {
            name: "nodes",
            requirement: "at least inputs + sensors + 5",
            value: nodes as f64,
        });
    }
    let n = nodes;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut deg = vec![0.0f64; n];
    let mut t: Vec<Triplet<usize, usize, f64>> = Vec::new();
    let mut edge = |i: usize, j: usize, w: f64, deg: &mut Vec<f64>| {
        t.push(Triplet::new(i, j, w));
        t.push(Triplet::new(j, i, w));
        deg[i] += w;
        deg[j] += w;
    };
    let mut seen = std::collections::HashSet::new();
    for i in 0..n {
        let j = (i + 1) % n;
        seen.insert((i.min(j), i.max(j)));
        let w = rng.random_range(0.5..1.5);
        edge(i, j, w, &mut deg);
    }
    // About one random chord per node.
    for _ in 0..n {
        let (i, j) = (rng.random_range(0..n), rng.random_range(0..n));
        if i == j || !seen.insert((i.min(j), i.max(j))) {
            continue;
        }
        let w = rng.random_range(0.5..1.5);
        edge(i, j, w, &mut deg);
    }
    let mut trip: Vec<Triplet<usize, usize, f64>> = t
        .into_iter()
        .map(|x| Triplet::new(x.row, x.col, x.val))
        .collect();
    for (i, d) in deg.iter().enumerate() {
        let stable = rng.random_range(0.05..0.5);
        trip.push(Triplet::new(i, i, -(d + stable)));
    }
    // A = -(L + D): off-diagonal +w, diagonal -(degree + d).
    let a = SparseMat::try_new_from_triplets(n, n, &trip)
        .map_err(|e| LowRankError::Failed(format!("network assembly failed: {e:?}")))?;
    // Distinct random nodes for inputs, sensors, performance outputs and E.
    let mut picked = std::collections::HashSet::new();
    let mut pick = |k: usize, rng: &mut rand_chacha::ChaCha8Rng| -> Vec<usize> {
        let mut out = Vec::with_capacity(k);
        while out.len() < k {
            let v = rng.random_range(0..n);
            if picked.insert(v) {
                out.push(v);
            }
        }
        out
    };
    let bn = pick(inputs, &mut rng);
    let cn = pick(sensors, &mut rng);
    let qn = pick(2, &mut rng);
    let en = pick(3, &mut rng);
    let b = Mat::from_fn(n, inputs, |i, j| if bn[j] == i { 1.0 } else { 0.0 });
    let c = Mat::from_fn(sensors, n, |i, j| if cn[i] == j { 1.0 } else { 0.0 });
    let cq = Mat::from_fn(3, n, |i, j| {
        if i < 2 {
            if qn[i] == j { 1.0 } else { 0.0 }
        } else {
            1.0 / n as f64
        }
    });
    let e = Mat::from_fn(n, 3, |i, j| if en[j] == i { 1.0 } else { 0.0 });
    Ok(SparseModel {
        name: format!("network nodes={n}, m={inputs}, p={sensors}, seed={seed}"),
        a,
        b,
        c,
        cq,
        r: Mat::identity(inputs, inputs),
        e,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lowrank::sparse::to_dense;

    #[test]
    fn grid_rounding() {
        assert_eq!(grid_for(100_000), 316);
        assert_eq!(grid_for(1600), 40);
        assert_eq!(grid_for(10_000), 100);
        assert_eq!(grid_for(1), 1);
        assert_eq!(grid_for(12), 3); // 9 is nearer than 16
        assert_eq!(grid_for(13), 4);
    }

    #[test]
    fn heat_matrix_is_the_five_point_laplacian() {
        let m = heat2d(10, 2, 3).unwrap();
        let a = to_dense(&m.a);
        let h2 = 11.0f64 * 11.0;
        assert_eq!(a[(0, 0)], -4.0 * h2);
        assert_eq!(a[(0, 1)], h2);
        assert_eq!(a[(0, 10)], h2);
        assert_eq!(a[(9, 10)], 0.0); // no wrap-around between grid rows
        assert!(crate::lowrank::sparse::is_symmetric(&m.a));
        // Eigenvalues: -(4/h^2) (sin^2(i pi h / 2) + sin^2(j pi h / 2)).
        let ev = crate::linalg::sym_eigenvalues(&a);
        let h = 1.0 / 11.0;
        let s = |i: f64| (i * std::f64::consts::PI * h / 2.0).sin().powi(2);
        let top = -4.0 / (h * h) * (s(1.0) + s(1.0));
        assert!((ev[0] - top).abs() < 1e-9 * top.abs());
        assert_eq!(
            (m.b.ncols(), m.c.nrows(), m.cq.nrows(), m.e.ncols()),
            (2, 3, 2, 3)
        );
        assert!((m.c.row(0).sum() - 1.0).abs() < 1e-14);
    }

    #[test]
    fn convection_diffusion_has_complex_spectrum() {
        let m = convection_diffusion2d(12, 2, 2).unwrap();
        let a = to_dense(&m.a);
        assert!(!crate::lowrank::sparse::is_symmetric(&m.a));
        let ev = a.complex_eigenvalues();
        assert!(ev.iter().all(|z| z.re < 0.0));
        assert!(ev.iter().any(|z| z.im.abs() > 1e-6));
    }

    #[test]
    fn network_is_stable_and_reproducible() {
        let m = network(60, 2, 3, 5).unwrap();
        let a = to_dense(&m.a);
        assert!(crate::lowrank::sparse::is_symmetric(&m.a));
        let ev = crate::linalg::sym_eigenvalues(&a);
        assert!(ev[0] < 0.0);
        let again = network(60, 2, 3, 5).unwrap();
        assert_eq!(to_dense(&again.a), a);
        assert_eq!(again.b, m.b);
    }
}
