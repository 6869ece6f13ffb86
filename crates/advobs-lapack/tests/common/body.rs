// Shared test body, `include!`d by `routines.rs` with `F`, `EPS` and the
// routine names in scope. References are computed in f64.

/// SplitMix64: small, seeded, reproducible.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(seed)
    }
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// uniform in [-1, 1)
    fn f(&mut self) -> F {
        ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) as F
    }
    fn vec(&mut self, n: usize) -> Vec<F> {
        (0..n).map(|_| self.f()).collect()
    }
}

/// Sentinel for memory that must not be written.
const SENT: F = -7777.0;

/// A column-major `rows x cols` matrix with leading dimension `ld`; padding
/// rows hold `SENT`.
fn rand_mat(rng: &mut Rng, rows: usize, cols: usize, ld: usize) -> Vec<F> {
    let mut a = vec![SENT; ld * cols.max(1)];
    for j in 0..cols {
        for i in 0..rows {
            a[i + j * ld] = rng.f();
        }
    }
    a
}

fn bits(v: &[F]) -> Vec<u64> {
    v.iter().map(|x| (*x as f64).to_bits()).collect()
}

fn same(a: &[F], b: &[F]) -> bool {
    bits(a) == bits(b)
}

/// Checks the padding rows `rows..ld` of every column still hold `SENT`.
fn padding_ok(a: &[F], rows: usize, cols: usize, ld: usize) -> bool {
    (0..cols).all(|j| (rows..ld).all(|i| a[i + j * ld] == SENT))
}

/// `op(A)(i, j)` for a column-major array.
fn op_at(a: &[F], ld: usize, trans: bool, i: usize, j: usize) -> f64 {
    if trans { a[j + i * ld] as f64 } else { a[i + j * ld] as f64 }
}

/// Element `i` of a BLAS strided vector of length `n` (independent of the
/// crate's own indexing helper: start at KX, step INC).
fn vidx(i: usize, n: usize, inc: i32) -> usize {
    let kx: i64 = if inc > 0 { 0 } else { (n as i64 - 1) * (-inc as i64) };
    (kx + i as i64 * inc as i64) as usize
}

fn close(got: F, want: f64, scale: f64, what: &str) {
    let tol = 64.0 * EPS * (1.0 + scale);
    assert!(
        ((got as f64) - want).abs() <= tol,
        "{what}: got {got}, want {want} (tol {tol})"
    );
}

const TRANS: [u8; 3] = [b'N', b'T', b'C'];
const UPLO: [u8; 2] = [b'U', b'L'];

// ---------------------------------------------------------------------------
// BLAS
// ---------------------------------------------------------------------------

#[test]
fn gemm_all_combinations() {
    let mut rng = Rng::new(1);
    let shapes = [(1, 1, 1), (3, 4, 0), (3, 4, 2), (7, 5, 9), (40, 37, 33), (1, 50, 60), (64, 3, 70)];
    for &(m, n, k) in &shapes {
        for &ta in &TRANS {
            for &tb in &TRANS {
                for &(alpha, beta) in &[(1.3 as F, 0.0 as F), (-0.7, 1.0), (0.9, -0.4), (0.0, 0.5), (0.0, 0.0)] {
                    let nota = ta == b'N';
                    let notb = tb == b'N';
                    let (ar, ac) = if nota { (m, k) } else { (k, m) };
                    let (br, bc) = if notb { (k, n) } else { (n, k) };
                    let (lda, ldb, ldc) = (ar + 2, br + 1, m + 3);
                    let a = rand_mat(&mut rng, ar, ac, lda);
                    let b = rand_mat(&mut rng, br, bc, ldb);
                    let mut c = rand_mat(&mut rng, m, n, ldc);
                    if beta == 0.0 {
                        for j in 0..n {
                            for i in 0..m {
                                c[i + j * ldc] = F::NAN;
                            }
                        }
                    }
                    let c0 = c.clone();
                    let (a0, b0) = (a.clone(), b.clone());
                    unsafe {
                        gemm(ta, tb, m as i32, n as i32, k as i32, alpha, &a, lda as i32, &b, ldb as i32, beta, &mut c, ldc as i32)
                    };
                    assert!(same(&a, &a0) && same(&b, &b0));
                    assert!(padding_ok(&c, m, n, ldc), "gemm wrote padding");
                    for j in 0..n {
                        for i in 0..m {
                            let mut s = 0.0;
                            let mut sc = 0.0;
                            for l in 0..k {
                                let t = op_at(&a, lda, !nota, i, l) * op_at(&b, ldb, !notb, l, j);
                                s += t;
                                sc += t.abs();
                            }
                            let cij = if beta == 0.0 { 0.0 } else { beta as f64 * c0[i + j * ldc] as f64 };
                            let want = if alpha == 0.0 { cij } else { alpha as f64 * s + cij };
                            close(c[i + j * ldc], want, sc + 1.0, &format!("gemm {} {} {m}x{n}x{k}", ta as char, tb as char));
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn gemm_quick_returns_and_k0() {
    let mut rng = Rng::new(2);
    // k = 0: C := beta C, A and B not referenced (empty slices).
    let (m, n) = (3, 4);
    let mut c = rng.vec(m * n);
    let c0 = c.clone();
    unsafe { gemm(b'N', b'N', m as i32, n as i32, 0, 1.0, &[], m as i32, &[], 1, 2.0, &mut c, m as i32) };
    for i in 0..m * n {
        close(c[i], 2.0 * c0[i] as f64, 1.0, "gemm k=0");
    }
    // beta = 1, alpha = 0: nothing touched, even NaN.
    let mut c = vec![F::NAN; m * n];
    let c1 = c.clone();
    let a = rng.vec(m * 2);
    let b = rng.vec(2 * n);
    unsafe { gemm(b'N', b'N', m as i32, n as i32, 2, 0.0, &a, m as i32, &b, 2, 1.0, &mut c, m as i32) };
    assert!(same(&c, &c1));
    // m = 0 / n = 0
    unsafe { gemm(b'N', b'N', 0, n as i32, 2, 1.0, &[], 1, &b, 2, 0.0, &mut [], 1) };
}

#[test]
fn gemv_increments() {
    let mut rng = Rng::new(3);
    for &(m, n) in &[(1, 1), (4, 3), (3, 7), (80, 70), (70, 90)] {
        for &t in &TRANS {
            for &(incx, incy) in &[(1, 1), (2, 1), (1, -2), (-1, 3), (-3, -1)] {
                for &(alpha, beta) in &[(1.1 as F, 0.0 as F), (-0.5, 1.0), (0.8, 0.3), (0.0, -2.0)] {
                    let lda = m + 1;
                    let a = rand_mat(&mut rng, m, n, lda);
                    let notr = t == b'N';
                    let (lx, ly) = if notr { (n, m) } else { (m, n) };
                    let x = rng.vec(1 + (lx - 1) * (incx as i32).unsigned_abs() as usize);
                    let sy = 1 + (ly - 1) * (incy as i32).unsigned_abs() as usize;
                    let mut y = vec![SENT; sy];
                    for i in 0..ly {
                        y[vidx(i, ly, incy)] = if beta == 0.0 { F::NAN } else { rng.f() };
                    }
                    let y0 = y.clone();
                    unsafe { gemv(t, m as i32, n as i32, alpha, &a, lda as i32, &x, incx, beta, &mut y, incy) };
                    // gaps untouched
                    let touched: Vec<usize> = (0..ly).map(|i| vidx(i, ly, incy)).collect();
                    for (p, v) in y.iter().enumerate() {
                        if !touched.contains(&p) {
                            assert_eq!(*v, SENT);
                        }
                    }
                    for i in 0..ly {
                        let mut s = 0.0;
                        let mut sc = 0.0;
                        for j in 0..lx {
                            let aij = if notr { a[i + j * lda] } else { a[j + i * lda] } as f64;
                            let t = aij * x[vidx(j, lx, incx)] as f64;
                            s += t;
                            sc += t.abs();
                        }
                        let yi = if beta == 0.0 { 0.0 } else { beta as f64 * y0[vidx(i, ly, incy)] as f64 };
                        let want = if alpha == 0.0 { yi } else { alpha as f64 * s + yi };
                        close(y[vidx(i, ly, incy)], want, sc + 2.0, &format!("gemv {} {m}x{n} inc {incx} {incy}", t as char));
                    }
                }
            }
        }
    }
}

#[test]
fn symv_increments_and_triangles() {
    let mut rng = Rng::new(4);
    for &n in &[1usize, 2, 5, 33, 130] {
        for &u in &UPLO {
            for &(incx, incy) in &[(1, 1), (2, -1), (-2, 3)] {
                for &(alpha, beta) in &[(0.7 as F, 0.0 as F), (1.0, 1.0), (-1.2, 0.5)] {
                    let lda = n + 2;
                    let full = rand_mat(&mut rng, n, n, lda);
                    // symmetric values; the unreferenced strict triangle is NaN
                    let mut a = full.clone();
                    for j in 0..n {
                        for i in 0..n {
                            let upper = i < j;
                            let lower = i > j;
                            if (u == b'U' && lower) || (u == b'L' && upper) {
                                a[i + j * lda] = F::NAN;
                            }
                        }
                    }
                    let sym = |i: usize, j: usize| -> f64 {
                        let (r, c) = if (u == b'U') == (i <= j) { (i, j) } else { (j, i) };
                        a[r + c * lda] as f64
                    };
                    let x = rng.vec(1 + (n - 1) * (incx as i32).unsigned_abs() as usize);
                    let mut y = vec![SENT; 1 + (n - 1) * (incy as i32).unsigned_abs() as usize];
                    for i in 0..n {
                        y[vidx(i, n, incy)] = if beta == 0.0 { F::NAN } else { rng.f() };
                    }
                    let y0 = y.clone();
                    unsafe { symv(u, n as i32, alpha, &a, lda as i32, &x, incx, beta, &mut y, incy) };
                    for i in 0..n {
                        let mut s = 0.0;
                        let mut sc = 0.0;
                        for j in 0..n {
                            let t = sym(i, j) * x[vidx(j, n, incx)] as f64;
                            s += t;
                            sc += t.abs();
                        }
                        let yi = if beta == 0.0 { 0.0 } else { beta as f64 * y0[vidx(i, n, incy)] as f64 };
                        close(y[vidx(i, n, incy)], alpha as f64 * s + yi, sc + 2.0, &format!("symv {} n={n}", u as char));
                    }
                    let touched: Vec<usize> = (0..n).map(|i| vidx(i, n, incy)).collect();
                    for (p, v) in y.iter().enumerate() {
                        if !touched.contains(&p) {
                            assert_eq!(*v, SENT);
                        }
                    }
                }
            }
        }
    }
}

/// Shared checker for syrk / syr2k: the `u` triangle of `c` must equal
/// `want(i, j)` and everything else must be unchanged.
fn check_tri(u: u8, n: usize, c: &[F], c0: &[F], ldc: usize, want: impl Fn(usize, usize) -> (f64, f64), what: &str) {
    for j in 0..n {
        for i in 0..ldc {
            let inside = i < n && if u == b'U' { i <= j } else { i >= j };
            if inside {
                let (w, sc) = want(i, j);
                close(c[i + j * ldc], w, sc, what);
            } else {
                assert_eq!((c[i + j * ldc] as f64).to_bits(), (c0[i + j * ldc] as f64).to_bits(), "{what}: ({i},{j}) outside the triangle changed");
            }
        }
    }
}

#[test]
fn syrk_all_combinations() {
    let mut rng = Rng::new(5);
    for &(n, k) in &[(1, 1), (4, 0), (4, 3), (6, 1), (40, 30), (50, 60)] {
        for &u in &UPLO {
            for &t in &TRANS {
                for &(alpha, beta) in &[(1.0 as F, 0.0 as F), (-0.3, 1.0), (0.6, 0.8), (0.0, 0.0), (0.0, 2.0)] {
                    let notr = t == b'N';
                    let (ar, ac) = if notr { (n, k) } else { (k, n) };
                    let lda = ar + 1;
                    let ldc = n + 2;
                    let a = rand_mat(&mut rng, ar, ac, lda);
                    let mut c = rand_mat(&mut rng, n, n, ldc);
                    if beta == 0.0 {
                        for j in 0..n {
                            for i in 0..n {
                                if (u == b'U') == (i <= j) {
                                    c[i + j * ldc] = F::NAN;
                                }
                            }
                        }
                    }
                    let c0 = c.clone();
                    unsafe { syrk(u, t, n as i32, k as i32, alpha, &a, lda as i32, beta, &mut c, ldc as i32) };
                    let want = |i: usize, j: usize| {
                        let mut s = 0.0;
                        let mut sc = 0.0;
                        for l in 0..k {
                            let v = op_at(&a, lda, !notr, i, l) * op_at(&a, lda, !notr, j, l);
                            s += v;
                            sc += v.abs();
                        }
                        let cij = if beta == 0.0 { 0.0 } else { beta as f64 * c0[i + j * ldc] as f64 };
                        (alpha as f64 * s + cij, sc + 1.0)
                    };
                    check_tri(u, n, &c, &c0, ldc, want, &format!("syrk {} {} {n}x{k}", u as char, t as char));
                }
            }
        }
    }
}

#[test]
fn syr2k_all_combinations() {
    let mut rng = Rng::new(6);
    for &(n, k) in &[(1, 1), (4, 0), (5, 2), (3, 8), (40, 30), (45, 60)] {
        for &u in &UPLO {
            for &t in &TRANS {
                for &(alpha, beta) in &[(1.0 as F, 0.0 as F), (-0.3, 1.0), (0.6, 0.8), (0.0, 0.0)] {
                    let notr = t == b'N';
                    let (ar, ac) = if notr { (n, k) } else { (k, n) };
                    let (lda, ldb, ldc) = (ar + 1, ar + 3, n + 1);
                    let a = rand_mat(&mut rng, ar, ac, lda);
                    let b = rand_mat(&mut rng, ar, ac, ldb);
                    let mut c = rand_mat(&mut rng, n, n, ldc);
                    if beta == 0.0 {
                        for j in 0..n {
                            for i in 0..n {
                                if (u == b'U') == (i <= j) {
                                    c[i + j * ldc] = F::NAN;
                                }
                            }
                        }
                    }
                    let c0 = c.clone();
                    unsafe { syr2k(u, t, n as i32, k as i32, alpha, &a, lda as i32, &b, ldb as i32, beta, &mut c, ldc as i32) };
                    let want = |i: usize, j: usize| {
                        let mut s = 0.0;
                        let mut sc = 0.0;
                        for l in 0..k {
                            let v = op_at(&a, lda, !notr, i, l) * op_at(&b, ldb, !notr, j, l)
                                + op_at(&b, ldb, !notr, i, l) * op_at(&a, lda, !notr, j, l);
                            s += v;
                            sc += v.abs();
                        }
                        let cij = if beta == 0.0 { 0.0 } else { beta as f64 * c0[i + j * ldc] as f64 };
                        (alpha as f64 * s + cij, sc + 1.0)
                    };
                    check_tri(u, n, &c, &c0, ldc, want, &format!("syr2k {} {} {n}x{k}", u as char, t as char));
                }
            }
        }
    }
}

#[test]
fn blas_bad_arguments_touch_nothing() {
    let mut rng = Rng::new(7);
    let a = rng.vec(16);
    let b = rng.vec(16);
    let x = rng.vec(8);
    let c = rng.vec(16);
    let run = |f: &dyn Fn(&mut [F])| {
        let mut cc = c.clone();
        f(&mut cc);
        assert!(same(&cc, &c), "bad arguments modified the output");
    };
    unsafe {
        // gemm: bad trans, negative dims, lda / ldb / ldc too small
        run(&|c| gemm(b'X', b'N', 2, 2, 2, 1.0, &a, 2, &b, 2, 0.0, c, 2));
        run(&|c| gemm(b'N', b'Q', 2, 2, 2, 1.0, &a, 2, &b, 2, 0.0, c, 2));
        run(&|c| gemm(b'N', b'N', -1, 2, 2, 1.0, &a, 2, &b, 2, 0.0, c, 2));
        run(&|c| gemm(b'N', b'N', 2, -2, 2, 1.0, &a, 2, &b, 2, 0.0, c, 2));
        run(&|c| gemm(b'N', b'N', 2, 2, -3, 1.0, &a, 2, &b, 2, 0.0, c, 2));
        run(&|c| gemm(b'N', b'N', 3, 2, 2, 1.0, &a, 2, &b, 2, 0.0, c, 3));
        run(&|c| gemm(b'T', b'N', 3, 2, 4, 1.0, &a, 3, &b, 4, 0.0, c, 3));
        run(&|c| gemm(b'N', b'N', 2, 2, 3, 1.0, &a, 2, &b, 2, 0.0, c, 2));
        run(&|c| gemm(b'N', b'N', 3, 2, 2, 1.0, &a, 3, &b, 2, 0.0, c, 2));
        // gemv: bad trans, negative m / n, lda < m, zero increments
        run(&|y| gemv(b'Z', 2, 2, 1.0, &a, 2, &x, 1, 0.0, y, 1));
        run(&|y| gemv(b'N', -2, 2, 1.0, &a, 2, &x, 1, 0.0, y, 1));
        run(&|y| gemv(b'N', 2, -1, 1.0, &a, 2, &x, 1, 0.0, y, 1));
        run(&|y| gemv(b'N', 3, 2, 1.0, &a, 2, &x, 1, 0.0, y, 1));
        run(&|y| gemv(b'N', 2, 2, 1.0, &a, 2, &x, 0, 0.0, y, 1));
        run(&|y| gemv(b'N', 2, 2, 1.0, &a, 2, &x, 1, 0.0, y, 0));
        // symv
        run(&|y| symv(b'X', 2, 1.0, &a, 2, &x, 1, 0.0, y, 1));
        run(&|y| symv(b'U', -1, 1.0, &a, 2, &x, 1, 0.0, y, 1));
        run(&|y| symv(b'U', 3, 1.0, &a, 2, &x, 1, 0.0, y, 1));
        run(&|y| symv(b'L', 2, 1.0, &a, 2, &x, 0, 0.0, y, 1));
        run(&|y| symv(b'L', 2, 1.0, &a, 2, &x, 1, 0.0, y, 0));
        // syrk
        run(&|c| syrk(b'X', b'N', 2, 2, 1.0, &a, 2, 0.0, c, 2));
        run(&|c| syrk(b'U', b'X', 2, 2, 1.0, &a, 2, 0.0, c, 2));
        run(&|c| syrk(b'U', b'N', -2, 2, 1.0, &a, 2, 0.0, c, 2));
        run(&|c| syrk(b'U', b'N', 2, -2, 1.0, &a, 2, 0.0, c, 2));
        run(&|c| syrk(b'U', b'N', 3, 2, 1.0, &a, 2, 0.0, c, 3));
        run(&|c| syrk(b'U', b'T', 2, 3, 1.0, &a, 2, 0.0, c, 2));
        run(&|c| syrk(b'L', b'N', 3, 2, 1.0, &a, 3, 0.0, c, 2));
        // syr2k
        run(&|c| syr2k(b'X', b'N', 2, 2, 1.0, &a, 2, &b, 2, 0.0, c, 2));
        run(&|c| syr2k(b'U', b'Y', 2, 2, 1.0, &a, 2, &b, 2, 0.0, c, 2));
        run(&|c| syr2k(b'U', b'N', -1, 2, 1.0, &a, 2, &b, 2, 0.0, c, 2));
        run(&|c| syr2k(b'U', b'N', 2, -1, 1.0, &a, 2, &b, 2, 0.0, c, 2));
        run(&|c| syr2k(b'U', b'N', 3, 2, 1.0, &a, 2, &b, 3, 0.0, c, 3));
        run(&|c| syr2k(b'U', b'N', 3, 2, 1.0, &a, 3, &b, 2, 0.0, c, 3));
        run(&|c| syr2k(b'L', b'N', 3, 2, 1.0, &a, 3, &b, 3, 0.0, c, 2));
    }
}

// ---------------------------------------------------------------------------
// LAPACK helpers
// ---------------------------------------------------------------------------

/// Random symmetric matrix, both triangles filled (padding rows = SENT).
fn rand_sym(rng: &mut Rng, n: usize, ld: usize) -> Vec<F> {
    let mut a = rand_mat(rng, n, n, ld);
    for j in 0..n {
        for i in 0..j {
            a[j + i * ld] = a[i + j * ld];
        }
    }
    a
}

/// Random SPD matrix B B' + n I (both triangles filled).
fn rand_spd(rng: &mut Rng, n: usize, ld: usize) -> Vec<F> {
    let b = rand_mat(rng, n, n, n);
    let mut a = vec![SENT; ld * n.max(1)];
    for j in 0..n {
        for i in 0..n {
            let mut s = 0.0f64;
            for l in 0..n {
                s += b[i + l * n] as f64 * b[j + l * n] as f64;
            }
            a[i + j * ld] = (s + if i == j { n as f64 } else { 0.0 }) as F;
        }
    }
    a
}

/// Overwrites the strict triangle *not* named by `u` with `v`.
fn fill_other(a: &mut [F], n: usize, ld: usize, u: u8, v: F) {
    for j in 0..n {
        for i in 0..n {
            if (u == b'U' && i > j) || (u == b'L' && i < j) {
                a[i + j * ld] = v;
            }
        }
    }
}

fn max_abs(a: &[F], rows: usize, cols: usize, ld: usize) -> f64 {
    let mut m = 0.0f64;
    for j in 0..cols {
        for i in 0..rows {
            m = m.max((a[i + j * ld] as f64).abs());
        }
    }
    m
}

/// `max |Q'Q - I|` for the `rows x cols` matrix `q` (columns orthonormal)
/// or, with `rows_orth`, `max |Q Q' - I|`.
fn orth_err(q: &[F], rows: usize, cols: usize, ld: usize, rows_orth: bool) -> f64 {
    let mut e = 0.0f64;
    if !rows_orth {
        for a in 0..cols {
            for b in 0..cols {
                let mut s = 0.0;
                for i in 0..rows {
                    s += q[i + a * ld] as f64 * q[i + b * ld] as f64;
                }
                e = e.max((s - if a == b { 1.0 } else { 0.0 }).abs());
            }
        }
    } else {
        for a in 0..rows {
            for b in 0..rows {
                let mut s = 0.0;
                for j in 0..cols {
                    s += q[a + j * ld] as f64 * q[b + j * ld] as f64;
                }
                e = e.max((s - if a == b { 1.0 } else { 0.0 }).abs());
            }
        }
    }
    e
}

/// Tolerance for a decomposition of size `n` with entries of size `scale`.
fn dtol(n: usize, scale: f64) -> f64 {
    200.0 * EPS * (n as f64 + 1.0) * (1.0 + scale)
}

// ---------------------------------------------------------------------------
// ?syevr
// ---------------------------------------------------------------------------

/// Calls ?syevr with a workspace query first, as clarabel does.
#[allow(clippy::type_complexity)]
fn run_syevr(
    jobz: u8,
    range: u8,
    u: u8,
    n: usize,
    a: &mut [F],
    lda: usize,
    vl: F,
    vu: F,
    il: i32,
    iu: i32,
    z: &mut [F],
    ldz: usize,
) -> (i32, Vec<F>, Vec<i32>) {
    let mut w = vec![SENT; n.max(1)];
    let mut isuppz = vec![0i32; 2 * n.max(1)];
    let mut work = vec![0.0 as F; 1];
    let mut iwork = vec![0i32; 1];
    let mut m = -5;
    let mut info = 99;
    unsafe {
        syevr(jobz, range, u, n as i32, a, lda as i32, vl, vu, il, iu, -1.0, &mut m, &mut w, z, ldz as i32, &mut isuppz, &mut work, -1, &mut iwork, -1, &mut info)
    };
    assert_eq!(info, 0, "syevr query");
    let lwork = work[0] as i32;
    let liwork = iwork[0];
    assert!(lwork >= (26 * n as i32).max(1), "lwork {lwork}");
    assert!(liwork >= (10 * n as i32).max(1), "liwork {liwork}");
    work.resize(lwork as usize, 0.0);
    iwork.resize(liwork as usize, 0);
    unsafe {
        syevr(jobz, range, u, n as i32, a, lda as i32, vl, vu, il, iu, -1.0, &mut m, &mut w, z, ldz as i32, &mut isuppz, &mut work, lwork, &mut iwork, liwork, &mut info)
    };
    assert_eq!(info, 0, "syevr");
    w.truncate(m.max(0) as usize);
    isuppz.truncate(2 * m.max(0) as usize);
    (m, w, isuppz)
}

#[test]
fn syevr_query_then_compute() {
    let mut rng = Rng::new(8);
    for &n in &[1usize, 2, 4, 10, 60, 150] {
        for &u in &UPLO {
            let lda = n + 1;
            let full = rand_sym(&mut rng, n, lda);
            let mut a = full.clone();
            fill_other(&mut a, n, lda, u, F::NAN);
            // JOBZ = 'N' with a one-element Z (clarabel's call): Z untouched.
            let mut z1 = [SENT];
            let a0 = a.clone();
            let (mn, wn, _) = run_syevr(b'N', b'A', u, n, &mut a, lda, 0.0, 0.0, 0, 0, &mut z1, n.max(1));
            assert_eq!(mn as usize, n);
            assert_eq!(z1[0], SENT, "JOBZ='N' touched Z");
            assert!(padding_ok(&a, n, n, lda));
            assert!(wn.windows(2).all(|p| p[0] <= p[1]), "eigenvalues not ascending");
            // JOBZ = 'V'
            let mut a = a0.clone();
            let ldz = n + 2;
            let mut z = vec![SENT; ldz * n.max(1)];
            let (mv, wv, sup) = run_syevr(b'V', b'A', u, n, &mut a, lda, 0.0, 0.0, 0, 0, &mut z, ldz);
            assert_eq!(mv as usize, n);
            assert!(padding_ok(&z, n, n, ldz), "Z padding written");
            let scale = max_abs(&full, n, n, lda);
            for i in 0..n {
                close(wn[i], wv[i] as f64, dtol(n, scale) / (64.0 * EPS), "eigenvalues N vs V");
            }
            // A Z = Z W
            let mut res = 0.0f64;
            for j in 0..n {
                for i in 0..n {
                    let mut s = 0.0;
                    for l in 0..n {
                        s += full[i + l * lda] as f64 * z[l + j * ldz] as f64;
                    }
                    res = res.max((s - wv[j] as f64 * z[i + j * ldz] as f64).abs());
                }
            }
            assert!(res <= dtol(n, scale), "syevr residual {res} n={n}");
            assert!(orth_err(&z, n, n, ldz, false) <= dtol(n, 0.0), "Z not orthonormal");
            for j in 0..n {
                let (lo, hi) = (sup[2 * j], sup[2 * j + 1]);
                assert!(1 <= lo && lo <= hi && hi as usize <= n);
            }
            // trace check
            let tr: f64 = (0..n).map(|i| full[i + i * lda] as f64).sum();
            let sw: f64 = wv.iter().map(|&x| x as f64).sum();
            assert!((tr - sw).abs() <= dtol(n, scale));

            if n >= 4 {
                // RANGE = 'I': eigenvalues il..iu
                let (il, iu) = (2, n as i32 - 1);
                let mut a = a0.clone();
                let mut z = vec![SENT; ldz * n];
                let (m, w, _) = run_syevr(b'V', b'I', u, n, &mut a, lda, 0.0, 0.0, il, iu, &mut z, ldz);
                assert_eq!(m, iu - il + 1);
                for (c, &wi) in w.iter().enumerate() {
                    close(wi, wv[il as usize - 1 + c] as f64, dtol(n, scale) / (64.0 * EPS), "range I");
                }
                assert!(z[(m as usize) * ldz..].iter().all(|&v| v == SENT), "range I wrote past M columns");
                // RANGE = 'V': (vl, vu] between two separated eigenvalues
                let vl = ((wv[0] + wv[1]) / 2.0) as F;
                let vu = ((wv[n - 2] + wv[n - 1]) / 2.0) as F;
                let expect: Vec<F> = wv.iter().copied().filter(|&x| x > vl && x <= vu).collect();
                let mut a = a0.clone();
                let mut z1 = [SENT];
                let (m, w, _) = run_syevr(b'N', b'V', u, n, &mut a, lda, vl, vu, 0, 0, &mut z1, 1);
                assert_eq!(m as usize, expect.len());
                for (g, e) in w.iter().zip(&expect) {
                    close(*g, *e as f64, dtol(n, scale) / (64.0 * EPS), "range V");
                }
            }
        }
    }
}

#[test]
fn syevr_bad_arguments() {
    let mut rng = Rng::new(9);
    let n = 4usize;
    let a0 = rand_sym(&mut rng, n, n);
    let call = |jobz: u8, range: u8, uplo: u8, n: i32, lda: i32, vl: F, vu: F, il: i32, iu: i32, ldz: i32, lwork: i32, liwork: i32| -> i32 {
        let mut a = a0.clone();
        let mut w = vec![SENT; 4];
        let mut z = vec![SENT; 16];
        let mut isuppz = vec![-3i32; 8];
        let mut work = vec![SENT; 200];
        let mut iwork = vec![-3i32; 50];
        let mut m = -3;
        let mut info = 0;
        unsafe {
            syevr(jobz, range, uplo, n, &mut a, lda, vl, vu, il, iu, 0.0, &mut m, &mut w, &mut z, ldz, &mut isuppz, &mut work, lwork, &mut iwork, liwork, &mut info)
        };
        assert!(same(&a, &a0) && w.iter().all(|&v| v == SENT) && z.iter().all(|&v| v == SENT));
        assert!(isuppz.iter().all(|&v| v == -3) && iwork.iter().all(|&v| v == -3) && m == -3);
        assert!(work.iter().all(|&v| v == SENT));
        info
    };
    assert_eq!(call(b'X', b'A', b'U', 4, 4, 0.0, 0.0, 0, 0, 4, 200, 50), -1);
    assert_eq!(call(b'N', b'X', b'U', 4, 4, 0.0, 0.0, 0, 0, 4, 200, 50), -2);
    assert_eq!(call(b'N', b'A', b'X', 4, 4, 0.0, 0.0, 0, 0, 4, 200, 50), -3);
    assert_eq!(call(b'N', b'A', b'U', -1, 4, 0.0, 0.0, 0, 0, 4, 200, 50), -4);
    assert_eq!(call(b'N', b'A', b'U', 4, 3, 0.0, 0.0, 0, 0, 4, 200, 50), -6);
    assert_eq!(call(b'N', b'V', b'U', 4, 4, 1.0, 1.0, 0, 0, 4, 200, 50), -8);
    assert_eq!(call(b'N', b'I', b'U', 4, 4, 0.0, 0.0, 0, 2, 4, 200, 50), -9);
    assert_eq!(call(b'N', b'I', b'U', 4, 4, 0.0, 0.0, 2, 5, 4, 200, 50), -10);
    assert_eq!(call(b'N', b'I', b'U', 4, 4, 0.0, 0.0, 3, 2, 4, 200, 50), -10);
    assert_eq!(call(b'V', b'A', b'U', 4, 4, 0.0, 0.0, 0, 0, 3, 200, 50), -15);
    assert_eq!(call(b'N', b'A', b'U', 4, 4, 0.0, 0.0, 0, 0, 0, 200, 50), -15);
    assert_eq!(call(b'N', b'A', b'U', 4, 4, 0.0, 0.0, 0, 0, 4, 26 * 4 - 1, 50), -18);
    assert_eq!(call(b'N', b'A', b'U', 4, 4, 0.0, 0.0, 0, 0, 4, 200, 39), -20);
}

// ---------------------------------------------------------------------------
// ?potrf / ?potrs
// ---------------------------------------------------------------------------

#[test]
fn potrf_potrs_keep_other_triangle() {
    let mut rng = Rng::new(10);
    for &n in &[1usize, 3, 8, 47, 49, 100] {
        for &u in &UPLO {
            let lda = n + 3;
            let full = rand_spd(&mut rng, n, lda);
            let mut a = full.clone();
            fill_other(&mut a, n, lda, u, SENT);
            let mut info = 99;
            unsafe { potrf(u, n as i32, &mut a, lda as i32, &mut info) };
            assert_eq!(info, 0);
            // other strict triangle and padding untouched
            for j in 0..n {
                for i in 0..lda {
                    let other = i >= n || (u == b'U' && i > j) || (u == b'L' && i < j);
                    if other {
                        assert_eq!(a[i + j * lda], SENT, "potrf touched ({i},{j})");
                    }
                }
            }
            // reconstruct: L L' (lower) or U' U (upper)
            let f = |i: usize, j: usize| -> f64 {
                // factor entry of the lower factor L (= U' for 'U')
                if i < j { 0.0 } else if u == b'L' { a[i + j * lda] as f64 } else { a[j + i * lda] as f64 }
            };
            let scale = max_abs(&full, n, n, lda);
            for j in 0..n {
                for i in 0..n {
                    let s: f64 = (0..n).map(|l| f(i, l) * f(j, l)).sum();
                    assert!((s - full[i + j * lda] as f64).abs() <= dtol(n, scale), "potrf reconstruction n={n}");
                }
            }
            // potrs, nrhs 1 and 3, ldb > n
            fill_other(&mut a, n, lda, u, F::NAN); // potrs must not read it
            for &nrhs in &[1usize, 5] {
                let ldb = n + 2;
                let b0 = rand_mat(&mut rng, n, nrhs, ldb);
                let mut b = b0.clone();
                let a_fact = a.clone();
                unsafe { potrs(u, n as i32, nrhs as i32, &a, lda as i32, &mut b, ldb as i32, &mut info) };
                assert_eq!(info, 0);
                assert!(same(&a, &a_fact));
                assert!(padding_ok(&b, n, nrhs, ldb));
                for r in 0..nrhs {
                    for i in 0..n {
                        let s: f64 = (0..n).map(|l| full[i + l * lda] as f64 * b[l + r * ldb] as f64).sum();
                        assert!((s - b0[i + r * ldb] as f64).abs() <= dtol(n, scale), "potrs residual n={n}");
                    }
                }
            }
        }
    }
}

#[test]
fn potrf_reports_failing_minor() {
    let mut rng = Rng::new(11);
    for &n in &[5usize, 30, 80] {
        for &u in &UPLO {
            for &k in &[1usize, 3, n] {
                let mut a = rand_spd(&mut rng, n, n);
                a[(k - 1) + (k - 1) * n] = -1.0e3; // leading minor of order k not PD
                let mut info = 0;
                unsafe { potrf(u, n as i32, &mut a, n as i32, &mut info) };
                assert_eq!(info, k as i32, "n={n} uplo={} k={k}", u as char);
            }
        }
    }
}

#[test]
fn potrf_potrs_bad_arguments() {
    let mut rng = Rng::new(12);
    let a0 = rand_spd(&mut rng, 3, 3);
    let b0 = rng.vec(6);
    let mut info = 0;
    let mut a = a0.clone();
    unsafe { potrf(b'X', 3, &mut a, 3, &mut info) };
    assert_eq!(info, -1);
    unsafe { potrf(b'U', -1, &mut a, 3, &mut info) };
    assert_eq!(info, -2);
    unsafe { potrf(b'L', 3, &mut a, 2, &mut info) };
    assert_eq!(info, -4);
    assert!(same(&a, &a0));
    let mut b = b0.clone();
    unsafe { potrs(b'X', 3, 2, &a, 3, &mut b, 3, &mut info) };
    assert_eq!(info, -1);
    unsafe { potrs(b'U', -3, 2, &a, 3, &mut b, 3, &mut info) };
    assert_eq!(info, -2);
    unsafe { potrs(b'U', 3, -2, &a, 3, &mut b, 3, &mut info) };
    assert_eq!(info, -3);
    unsafe { potrs(b'U', 3, 2, &a, 2, &mut b, 3, &mut info) };
    assert_eq!(info, -5);
    unsafe { potrs(b'U', 3, 2, &a, 3, &mut b, 2, &mut info) };
    assert_eq!(info, -7);
    assert!(same(&b, &b0) && same(&a, &a0));
}

// ---------------------------------------------------------------------------
// ?gesv
// ---------------------------------------------------------------------------

#[test]
fn gesv_residual_and_pivots() {
    let mut rng = Rng::new(13);
    for &n in &[1usize, 2, 6, 47, 49, 90] {
        for &nrhs in &[1usize, 5] {
            let (lda, ldb) = (n + 1, n + 2);
            let a0 = rand_mat(&mut rng, n, n, lda);
            let b0 = rand_mat(&mut rng, n, nrhs, ldb);
            let (mut a, mut b) = (a0.clone(), b0.clone());
            let mut ipiv = vec![0i32; n];
            let mut info = 99;
            unsafe { gesv(n as i32, nrhs as i32, &mut a, lda as i32, &mut ipiv, &mut b, ldb as i32, &mut info) };
            assert_eq!(info, 0);
            assert!(padding_ok(&a, n, n, lda) && padding_ok(&b, n, nrhs, ldb));
            for (k, &p) in ipiv.iter().enumerate() {
                assert!(p as usize > k && p as usize <= n, "ipiv[{k}] = {p}");
            }
            // residual relative to |A| |x| + |b|
            for r in 0..nrhs {
                for i in 0..n {
                    let mut s = 0.0;
                    let mut sc = (b0[i + r * ldb] as f64).abs();
                    for l in 0..n {
                        let t = a0[i + l * lda] as f64 * b[l + r * ldb] as f64;
                        s += t;
                        sc += t.abs();
                    }
                    assert!((s - b0[i + r * ldb] as f64).abs() <= dtol(n, sc), "gesv residual n={n}");
                }
            }
            // P A = L U with the interchanges applied in order
            let mut pa = a0.clone();
            for (k, &p) in ipiv.iter().enumerate() {
                for c in 0..n {
                    pa.swap(k + c * lda, (p as usize - 1) + c * lda);
                }
            }
            for j in 0..n {
                for i in 0..n {
                    let mut s = 0.0;
                    for l in 0..=i.min(j) {
                        let lil = if l == i { 1.0 } else { a[i + l * lda] as f64 };
                        s += lil * a[l + j * lda] as f64;
                    }
                    assert!((s - pa[i + j * lda] as f64).abs() <= dtol(n, 1.0), "P A != L U n={n}");
                }
            }
        }
    }
}

#[test]
fn gesv_singular() {
    let mut rng = Rng::new(14);
    for &n in &[4usize, 60] {
        let mut a = rand_mat(&mut rng, n, n, n);
        for i in 0..n {
            a[i + 2 * n] = 0.0; // third column zero: U(3,3) = 0
        }
        let b0 = rng.vec(n);
        let mut b = b0.clone();
        let mut ipiv = vec![0i32; n];
        let mut info = 0;
        unsafe { gesv(n as i32, 1, &mut a, n as i32, &mut ipiv, &mut b, n as i32, &mut info) };
        assert_eq!(info, 3, "n={n}");
        assert!(same(&b, &b0), "B overwritten for a singular matrix");
        assert!(a.iter().all(|v| v.is_finite()), "non-finite factor");
    }
}

#[test]
fn gesv_bad_arguments() {
    let mut rng = Rng::new(15);
    let a0 = rng.vec(9);
    let b0 = rng.vec(6);
    let (mut a, mut b) = (a0.clone(), b0.clone());
    let mut ipiv = vec![-9i32; 3];
    let mut info = 0;
    unsafe { gesv(-1, 2, &mut a, 3, &mut ipiv, &mut b, 3, &mut info) };
    assert_eq!(info, -1);
    unsafe { gesv(3, -1, &mut a, 3, &mut ipiv, &mut b, 3, &mut info) };
    assert_eq!(info, -2);
    unsafe { gesv(3, 2, &mut a, 2, &mut ipiv, &mut b, 3, &mut info) };
    assert_eq!(info, -4);
    unsafe { gesv(3, 2, &mut a, 3, &mut ipiv, &mut b, 2, &mut info) };
    assert_eq!(info, -7);
    assert!(same(&a, &a0) && same(&b, &b0) && ipiv.iter().all(|&p| p == -9));
}

// ---------------------------------------------------------------------------
// ?gesdd / ?gesvd
// ---------------------------------------------------------------------------

/// Checks A = U S V' for the `mn` leading singular triplets, orthogonality,
/// and ordering.
fn check_svd(a0: &[F], lda: usize, m: usize, n: usize, s: &[F], u: &[F], ldu: usize, ucols: usize, vt: &[F], ldvt: usize, vtrows: usize, what: &str) {
    let mn = m.min(n);
    assert!(s.windows(2).all(|p| p[0] >= p[1]) && s.iter().all(|&x| x >= 0.0), "{what}: singular values not descending");
    let scale = max_abs(a0, m, n, lda);
    for j in 0..n {
        for i in 0..m {
            let r: f64 = (0..mn).map(|l| u[i + l * ldu] as f64 * s[l] as f64 * vt[l + j * ldvt] as f64).sum();
            assert!((r - a0[i + j * lda] as f64).abs() <= dtol(m.max(n), scale), "{what}: U S V' != A");
        }
    }
    assert!(orth_err(u, m, ucols, ldu, false) <= dtol(m.max(n), 0.0), "{what}: U not orthonormal");
    assert!(orth_err(vt, vtrows, n, ldvt, true) <= dtol(m.max(n), 0.0), "{what}: V' not orthonormal");
}

#[test]
fn gesdd_all_jobs() {
    let mut rng = Rng::new(16);
    for &(m, n) in &[(1usize, 1usize), (5, 3), (3, 5), (6, 6), (40, 25), (25, 40), (80, 10)] {
        let mn = m.min(n);
        let lda = m + 1;
        let a0 = rand_mat(&mut rng, m, n, lda);
        let mut s_ref: Option<Vec<F>> = None;
        for &jobz in b"SAON" {
            let (ucols, vtrows) = match jobz {
                b'A' => (m, n),
                b'S' => (mn, mn),
                b'O' => if m >= n { (0, n) } else { (m, 0) },
                _ => (0, 0),
            };
            let ldu = m + 2;
            let ldvt = vtrows.max(1) + 1;
            let mut a = a0.clone();
            let mut s = vec![SENT; mn];
            let mut u = vec![SENT; ldu * ucols.max(1)];
            let mut vt = vec![SENT; ldvt * n];
            let mut work = vec![0.0 as F; 1];
            let mut iwork = vec![0i32; 8 * mn];
            let mut info = 99;
            unsafe {
                gesdd(jobz, m as i32, n as i32, &mut a, lda as i32, &mut s, &mut u, ldu as i32, &mut vt, ldvt as i32, &mut work, -1, &mut iwork, &mut info)
            };
            assert_eq!(info, 0);
            let lwork = work[0] as usize;
            assert!(lwork >= 1);
            work.resize(lwork, 0.0);
            unsafe {
                gesdd(jobz, m as i32, n as i32, &mut a, lda as i32, &mut s, &mut u, ldu as i32, &mut vt, ldvt as i32, &mut work, lwork as i32, &mut iwork, &mut info)
            };
            assert_eq!(info, 0);
            let what = format!("gesdd {} {m}x{n}", jobz as char);
            assert!(padding_ok(&a, m, n, lda));
            match jobz {
                b'S' | b'A' => {
                    check_svd(&a0, lda, m, n, &s, &u, ldu, ucols, &vt, ldvt, vtrows, &what);
                    assert!(same(&a, &a0), "{what}: A modified");
                }
                b'O' if m >= n => check_svd(&a0, lda, m, n, &s, &a, lda, n, &vt, ldvt, n, &what),
                b'O' => check_svd(&a0, lda, m, n, &s, &u, ldu, m, &a, lda, m, &what),
                _ => assert!(u.iter().all(|&v| v == SENT) && vt.iter().all(|&v| v == SENT)),
            }
            if jobz == b'O' {
                if m >= n {
                    assert!(u.iter().all(|&v| v == SENT));
                } else {
                    assert!(vt.iter().all(|&v| v == SENT));
                }
            }
            match &s_ref {
                None => s_ref = Some(s.clone()),
                Some(r) => {
                    for (x, y) in s.iter().zip(r) {
                        close(*x, *y as f64, dtol(m.max(n), 1.0) / (64.0 * EPS), &what);
                    }
                }
            }
        }
    }
}

#[test]
fn gesvd_all_jobs() {
    let mut rng = Rng::new(17);
    let jobs = [b'A', b'S', b'O', b'N'];
    for &(m, n) in &[(1usize, 1usize), (5, 3), (3, 5), (30, 20), (20, 30)] {
        let mn = m.min(n);
        let lda = m + 1;
        let a0 = rand_mat(&mut rng, m, n, lda);
        let mut s_ref: Option<Vec<F>> = None;
        for &ju in &jobs {
            for &jv in &jobs {
                if ju == b'O' && jv == b'O' {
                    continue;
                }
                let ucols = match ju { b'A' => m, b'S' => mn, _ => 0 };
                let vtrows = match jv { b'A' => n, b'S' => mn, _ => 0 };
                let ldu = m + 1;
                let ldvt = vtrows.max(1) + 2;
                let mut a = a0.clone();
                let mut s = vec![SENT; mn];
                let mut u = vec![SENT; ldu * ucols.max(1)];
                let mut vt = vec![SENT; ldvt * n];
                let mut work = vec![0.0 as F; 1];
                let mut info = 99;
                unsafe {
                    gesvd(ju, jv, m as i32, n as i32, &mut a, lda as i32, &mut s, &mut u, ldu as i32, &mut vt, ldvt as i32, &mut work, -1, &mut info)
                };
                assert_eq!(info, 0);
                let lwork = work[0] as usize;
                work.resize(lwork, 0.0);
                unsafe {
                    gesvd(ju, jv, m as i32, n as i32, &mut a, lda as i32, &mut s, &mut u, ldu as i32, &mut vt, ldvt as i32, &mut work, lwork as i32, &mut info)
                };
                assert_eq!(info, 0);
                let what = format!("gesvd {} {} {m}x{n}", ju as char, jv as char);
                // Pick where U / V' ended up.
                let (uu, ldu_, uc): (&[F], usize, usize) = match ju {
                    b'O' => (&a, lda, mn),
                    b'N' => (&[], 0, 0),
                    _ => (&u, ldu, ucols),
                };
                let (vv, ldv_, vr): (&[F], usize, usize) = match jv {
                    b'O' => (&a, lda, mn),
                    b'N' => (&[], 0, 0),
                    _ => (&vt, ldvt, vtrows),
                };
                if ju != b'N' && jv != b'N' {
                    check_svd(&a0, lda, m, n, &s, uu, ldu_, uc, vv, ldv_, vr, &what);
                } else if ju != b'N' {
                    assert!(orth_err(uu, m, uc, ldu_, false) <= dtol(m.max(n), 0.0), "{what}");
                } else if jv != b'N' {
                    assert!(orth_err(vv, vr, n, ldv_, true) <= dtol(m.max(n), 0.0), "{what}");
                }
                if ju != b'O' && jv != b'O' {
                    assert!(same(&a, &a0), "{what}: A modified");
                }
                if ju == b'N' || ju == b'O' {
                    assert!(u.iter().all(|&v| v == SENT), "{what}: U touched");
                }
                if jv == b'N' || jv == b'O' {
                    assert!(vt.iter().all(|&v| v == SENT), "{what}: VT touched");
                }
                match &s_ref {
                    None => s_ref = Some(s.clone()),
                    Some(r) => {
                        for (x, y) in s.iter().zip(r) {
                            close(*x, *y as f64, dtol(m.max(n), 1.0) / (64.0 * EPS), &what);
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn svd_bad_arguments() {
    let mut rng = Rng::new(18);
    let (m, n) = (4usize, 3usize);
    let a0 = rand_mat(&mut rng, m, n, m);
    let check = |info: i32, want: i32, a: &[F], s: &[F], u: &[F], vt: &[F], work: &[F]| {
        assert_eq!(info, want);
        assert!(same(a, &a0));
        assert!(s.iter().chain(u).chain(vt).chain(work).all(|&v| v == SENT));
    };
    type Args = (u8, i32, i32, i32, i32, i32, i32);
    let dd: [(Args, i32); 8] = [
        ((b'X', 4, 3, 4, 4, 3, 1000), -1),
        ((b'S', -1, 3, 4, 4, 3, 1000), -2),
        ((b'S', 4, -1, 4, 4, 3, 1000), -3),
        ((b'S', 4, 3, 3, 4, 3, 1000), -5),
        ((b'S', 4, 3, 4, 3, 3, 1000), -8),
        ((b'S', 4, 3, 4, 4, 2, 1000), -10),
        ((b'A', 4, 3, 4, 4, 2, 1000), -10),
        ((b'N', 4, 3, 4, 1, 1, 2), -12),
    ];
    for ((jobz, m, n, lda, ldu, ldvt, lwork), want) in dd {
        let mut a = a0.clone();
        let (mut s, mut u, mut vt, mut work) = (vec![SENT; 3], vec![SENT; 16], vec![SENT; 16], vec![SENT; 1000]);
        let mut iwork = vec![0i32; 24];
        let mut info = 0;
        unsafe { gesdd(jobz, m, n, &mut a, lda, &mut s, &mut u, ldu, &mut vt, ldvt, &mut work, lwork, &mut iwork, &mut info) };
        check(info, want, &a, &s, &u, &vt, &work);
    }
    type Args2 = (u8, u8, i32, i32, i32, i32, i32, i32);
    let sv: [(Args2, i32); 9] = [
        ((b'X', b'S', 4, 3, 4, 4, 3, 1000), -1),
        ((b'S', b'X', 4, 3, 4, 4, 3, 1000), -2),
        ((b'O', b'O', 4, 3, 4, 4, 3, 1000), -2),
        ((b'S', b'S', -4, 3, 4, 4, 3, 1000), -3),
        ((b'S', b'S', 4, -3, 4, 4, 3, 1000), -4),
        ((b'S', b'S', 4, 3, 2, 4, 3, 1000), -6),
        ((b'A', b'S', 4, 3, 4, 3, 3, 1000), -9),
        ((b'S', b'A', 4, 3, 4, 4, 2, 1000), -11),
        ((b'S', b'S', 4, 3, 4, 4, 3, 14), -13),
    ];
    for ((ju, jv, m, n, lda, ldu, ldvt, lwork), want) in sv {
        let mut a = a0.clone();
        let (mut s, mut u, mut vt, mut work) = (vec![SENT; 3], vec![SENT; 16], vec![SENT; 16], vec![SENT; 1000]);
        let mut info = 0;
        unsafe { gesvd(ju, jv, m, n, &mut a, lda, &mut s, &mut u, ldu, &mut vt, ldvt, &mut work, lwork, &mut info) };
        check(info, want, &a, &s, &u, &vt, &work);
    }
    // NaN input to ?gesdd: INFO = -4 as in LAPACK 3.7+.
    let mut a = a0.clone();
    a[5] = F::NAN;
    let (mut s, mut u, mut vt, mut work) = (vec![0.0; 3], vec![0.0; 16], vec![0.0; 9], vec![0.0; 1000]);
    let mut iwork = vec![0i32; 24];
    let mut info = 0;
    unsafe { gesdd(b'S', 4, 3, &mut a, 4, &mut s, &mut u, 4, &mut vt, 3, &mut work, 1000, &mut iwork, &mut info) };
    assert_eq!(info, -4);
}

#[test]
fn non_finite_inputs_report_failure() {
    let mut rng = Rng::new(19);
    for &n in &[3usize, 40] {
        // ?syevr: NaN in the referenced triangle
        let mut a = rand_sym(&mut rng, n, n);
        a[1] = F::NAN; // (1, 0): lower triangle
        let mut w = vec![0.0 as F; n];
        let mut z = vec![0.0 as F; n * n];
        let mut isuppz = vec![0i32; 2 * n];
        let mut work = vec![0.0 as F; 26 * n];
        let mut iwork = vec![0i32; 10 * n];
        let (mut m, mut info) = (0, 0);
        unsafe {
            syevr(b'V', b'A', b'L', n as i32, &mut a, n as i32, 0.0, 0.0, 0, 0, -1.0, &mut m, &mut w, &mut z, n as i32, &mut isuppz, &mut work, 26 * n as i32, &mut iwork, 10 * n as i32, &mut info)
        };
        assert!(info > 0, "syevr NaN: info {info}");
        // ?potrf: NaN on the diagonal
        let mut a = rand_spd(&mut rng, n, n);
        a[n + 1] = F::NAN; // (1, 1)
        unsafe { potrf(b'L', n as i32, &mut a, n as i32, &mut info) };
        assert_eq!(info, 2, "potrf NaN");
        // ?gesvd: infinity
        let mut a = rand_mat(&mut rng, n, n, n);
        a[0] = F::INFINITY;
        let mut s = vec![0.0 as F; n];
        let mut work = vec![0.0 as F; 10 * n];
        unsafe { gesvd(b'N', b'N', n as i32, n as i32, &mut a, n as i32, &mut s, &mut [], 1, &mut [], 1, &mut work, 10 * n as i32, &mut info) };
        assert!(info > 0, "gesvd inf: info {info}");
    }
}
