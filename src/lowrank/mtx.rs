//! Matrix Market files (`.mtx`): the coordinate format for sparse matrices and the array format
//! for dense factors (`B`, `C`, `Cq`, `E`).
//!
//! Supported: `%%MatrixMarket matrix coordinate|array real|integer|double
//! general|symmetric|skew-symmetric`. Rejected with a clear error: `pattern` and `complex`
//! fields, `hermitian` symmetry, other objects than `matrix`.
//!
//! Written by hand (about 300 lines) rather than taken from a crate: the one maintained reader,
//! `nalgebra-sparse`'s `io` module (pest grammar), reports syntax errors as multi-line messages
//! and semantic ones (an index out of range, a wrong entry count) without a line number, parses
//! the whole file into a token tree before checking anything, reads `integer` files only as an
//! integer type, and writes only the coordinate format. This reader checks, with the 1-based
//! line and column of the offending token: the banner, the size line, every index (in range, in
//! the lower triangle for symmetric storage), every value (a finite real number), duplicate
//! entries (with the line of the first one) and the entry count. Memory stays proportional to
//! the file, whatever the size line claims.

use super::LowRankError;
use super::sparse::SparseMat;
use crate::Mat;
use faer::sparse::Triplet;
use std::path::Path;

/// What a Matrix Market file holds.
#[derive(Debug, Clone)]
pub enum MtxMatrix {
    /// A coordinate-format matrix.
    Sparse(SparseMat),
    /// An array-format matrix.
    Dense(Mat),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Coordinate,
    Array,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Symmetry {
    General,
    Symmetric,
    Skew,
}

struct Parser<'a> {
    origin: &'a str,
}

impl Parser<'_> {
    /// The file ended after `read` `what` (entries or values) when `expected` says more:
    /// reported at the line after the last one.
    fn early_end(&self, last_line: usize, read: usize, what: &str, expected: &str) -> LowRankError {
        self.err(
            last_line + 1,
            1,
            format!("end of file after {read} {what}; {expected}"),
        )
    }

    /// The value of the banner word `word` (at its column) for the field `what` on line `lno`:
    /// `values` maps the supported words, `rejected` gives the message for known unsupported
    /// ones, any other word is "`what` '`word`' is not supported (`supported`)".
    fn banner_choice<T: Copy>(
        &self,
        lno: usize,
        (c, word): (usize, String),
        what: &str,
        values: &[(&str, T)],
        rejected: &[(&str, &str)],
        supported: &str,
    ) -> Result<T, LowRankError> {
        if let Some(&(_, v)) = values.iter().find(|(w, _)| *w == word) {
            return Ok(v);
        }
        Err(self.err(
            lno,
            c,
            match rejected.iter().find(|(w, _)| *w == word) {
                Some((_, why)) => why.to_string(),
                None => format!("{what} '{word}' is not supported ({supported})"),
            },
        ))
    }

    fn err(&self, line: usize, column: usize, message: impl Into<String>) -> LowRankError {
        LowRankError::Mtx {
            origin: self.origin.to_string(),
            line,
            column,
            message: message.into(),
        }
    }
}

/// Whitespace-separated tokens of a line with their 1-based columns.
fn tokens(line: &str) -> impl Iterator<Item = (usize, &str)> {
    let base = line.as_ptr() as usize;
    line.split_whitespace()
        .map(move |t| (t.as_ptr() as usize - base + 1, t))
}

/// Read a Matrix Market file.
pub fn read(path: &Path) -> Result<MtxMatrix, LowRankError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| LowRankError::Io {
        origin: origin.clone(),
        message: format!("cannot read Matrix Market file: {e}"),
    })?;
    parse(&text, &origin)
}

/// Read a Matrix Market file as a sparse matrix (an array file is converted, zeros dropped).
pub fn read_sparse(path: &Path) -> Result<SparseMat, LowRankError> {
    Ok(match read(path)? {
        MtxMatrix::Sparse(a) => a,
        MtxMatrix::Dense(m) => super::sparse::from_dense(&m),
    })
}

/// Read a Matrix Market file as a dense matrix (a coordinate file is filled in).
pub fn read_dense(path: &Path) -> Result<Mat, LowRankError> {
    Ok(match read(path)? {
        MtxMatrix::Sparse(a) => super::sparse::to_dense(&a),
        MtxMatrix::Dense(m) => m,
    })
}

/// Parse Matrix Market text; `origin` names it in errors (a file name).
pub fn parse(text: &str, origin: &str) -> Result<MtxMatrix, LowRankError> {
    let p = Parser { origin };
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    // Banner.
    let (lno, banner) = lines
        .next()
        .ok_or_else(|| p.err(1, 1, "empty file: expected a %%MatrixMarket banner"))?;
    let mut toks = tokens(banner);
    match toks.next() {
        Some((_, t)) if t.eq_ignore_ascii_case("%%MatrixMarket") => {}
        _ => {
            return Err(p.err(
                lno,
                1,
                "expected the banner '%%MatrixMarket matrix <format> <field> <symmetry>'",
            ));
        }
    }
    let mut field = |what: &str, allowed: &str| -> Result<(usize, String), LowRankError> {
        toks.next()
            .map(|(c, t)| (c, t.to_ascii_lowercase()))
            .ok_or_else(|| {
                p.err(
                    lno,
                    banner.len() + 1,
                    format!("banner is missing the {what} ({allowed})"),
                )
            })
    };
    let object = field("object", "matrix")?;
    p.banner_choice(
        lno,
        object,
        "object",
        &[("matrix", ())],
        &[],
        "only 'matrix'",
    )?;
    let format = field("format", "coordinate or array")?;
    let formats = [("coordinate", Format::Coordinate), ("array", Format::Array)];
    let format = p.banner_choice(lno, format, "format", &formats, &[], "coordinate or array")?;
    let kind = field("field", "real or integer")?;
    let not_real = [
        (
            "pattern",
            "field 'pattern' is not supported: the matrix needs numeric values (real)",
        ),
        (
            "complex",
            "field 'complex' is not supported: the plant matrices are real",
        ),
    ];
    let reals = [("real", ()), ("double", ()), ("integer", ())];
    p.banner_choice(lno, kind, "field", &reals, &not_real, "real or integer")?;
    let (c, sym) = field("symmetry", "general, symmetric or skew-symmetric")?;
    let symmetries = [
        ("general", Symmetry::General),
        ("symmetric", Symmetry::Symmetric),
        ("skew-symmetric", Symmetry::Skew),
    ];
    let hermitian = [(
        "hermitian",
        "symmetry 'hermitian' needs complex values: not supported",
    )];
    let symmetry = p.banner_choice(
        lno,
        (c, sym.clone()),
        "symmetry",
        &symmetries,
        &hermitian,
        "general, symmetric, skew-symmetric",
    )?;
    if let Some((c, t)) = toks.next() {
        return Err(p.err(
            lno,
            c,
            format!("unexpected '{t}' after the banner's four fields"),
        ));
    }

    // Size line (after comments and blank lines).
    let mut data = lines.filter(|(_, l)| {
        let t = l.trim_start();
        !(t.is_empty() || t.starts_with('%'))
    });
    let (lno, size_line) = data.next().ok_or_else(|| {
        p.err(
            text.lines().count().max(1),
            1,
            "missing the size line (rows columns [entries])",
        )
    })?;
    let size: Vec<(usize, &str)> = tokens(size_line).collect();
    let want = if format == Format::Coordinate { 3 } else { 2 };
    if size.len() != want {
        return Err(p.err(
            lno,
            1,
            if format == Format::Coordinate {
                "the size line must be 'rows columns entries'"
            } else {
                "the size line must be 'rows columns'"
            },
        ));
    }
    let mut dims = [0usize; 3];
    for (k, &(c, t)) in size.iter().enumerate() {
        dims[k] = t
            .parse::<usize>()
            .map_err(|_| p.err(lno, c, format!("'{t}' is not a non-negative integer")))?;
    }
    let (nrows, ncols) = (dims[0], dims[1]);
    if symmetry != Symmetry::General && nrows != ncols {
        return Err(p.err(
            lno,
            1,
            format!("a {sym} matrix must be square, the size line says {nrows} x {ncols}"),
        ));
    }

    match format {
        Format::Coordinate => parse_coordinate(&p, data, (lno, nrows, ncols, dims[2]), symmetry),
        Format::Array => parse_array(&p, data, (lno, nrows, ncols), symmetry),
    }
}

fn parse_value(
    p: &Parser,
    line: usize,
    column: usize,
    t: &str,
    at: &str,
) -> Result<f64, LowRankError> {
    let v: f64 = t
        .parse()
        .map_err(|_| p.err(line, column, format!("'{t}' is not a real number ({at})")))?;
    if !v.is_finite() {
        return Err(p.err(line, column, format!("non-finite value '{t}' ({at})")));
    }
    Ok(v)
}

fn parse_coordinate<'a>(
    p: &Parser,
    data: impl Iterator<Item = (usize, &'a str)>,
    (size_line, nrows, ncols, nnz): (usize, usize, usize, usize),
    symmetry: Symmetry,
) -> Result<MtxMatrix, LowRankError> {
    // (row, col, value, line)
    let mut entries: Vec<(usize, usize, f64, usize)> = Vec::new();
    let mut last_line = size_line;
    for (lno, line) in data {
        last_line = lno;
        if entries.len() == nnz {
            return Err(p.err(
                lno,
                1,
                format!("more entries than the {nnz} declared on the size line (line {size_line})"),
            ));
        }
        let t: Vec<(usize, &str)> = tokens(line).collect();
        if t.len() != 3 {
            return Err(p.err(
                lno,
                1,
                format!("expected 'row column value', found {} fields", t.len()),
            ));
        }
        let mut idx = [0usize; 2];
        for k in 0..2 {
            let (c, s) = t[k];
            let bound = if k == 0 { nrows } else { ncols };
            let what = if k == 0 { "row" } else { "column" };
            let i = s.parse::<usize>().map_err(|_| {
                p.err(
                    lno,
                    c,
                    format!("{what} index '{s}' is not a positive integer"),
                )
            })?;
            if i == 0 || i > bound {
                return Err(p.err(
                    lno,
                    c,
                    format!("{what} index {i} is out of range 1..={bound}"),
                ));
            }
            idx[k] = i;
        }
        let (i, j) = (idx[0], idx[1]);
        match symmetry {
            Symmetry::Symmetric if i < j => {
                return Err(p.err(
                    lno,
                    t[0].0,
                    format!(
                        "entry ({i}, {j}) is above the diagonal: a symmetric file stores the \
                         lower triangle (row >= column)"
                    ),
                ));
            }
            Symmetry::Skew if i <= j => {
                return Err(p.err(
                    lno,
                    t[0].0,
                    format!(
                        "entry ({i}, {j}) is not below the diagonal: a skew-symmetric file stores \
                         the strict lower triangle (row > column)"
                    ),
                ));
            }
            _ => {}
        }
        let v = parse_value(p, lno, t[2].0, t[2].1, &format!("entry ({i}, {j})"))?;
        entries.push((i - 1, j - 1, v, lno));
    }
    if entries.len() != nnz {
        let declared = format!("the size line (line {size_line}) declares {nnz}");
        return Err(p.early_end(last_line, entries.len(), "entries", &declared));
    }
    // Duplicates: sort by (col, row), keeping the file order among equal keys.
    let mut order: Vec<usize> = (0..entries.len()).collect();
    order.sort_by_key(|&k| (entries[k].1, entries[k].0, k));
    for w in order.windows(2) {
        let (a, b) = (&entries[w[0]], &entries[w[1]]);
        if a.0 == b.0 && a.1 == b.1 {
            return Err(p.err(
                b.3,
                1,
                format!(
                    "duplicate entry ({}, {}), first given on line {}",
                    b.0 + 1,
                    b.1 + 1,
                    a.3
                ),
            ));
        }
    }
    let mut triplets = Vec::with_capacity(entries.len() * 2);
    for &(i, j, v, _) in &entries {
        triplets.push(Triplet::new(i, j, v));
        match symmetry {
            Symmetry::Symmetric if i != j => triplets.push(Triplet::new(j, i, v)),
            Symmetry::Skew => triplets.push(Triplet::new(j, i, -v)),
            _ => {}
        }
    }
    let a = SparseMat::try_new_from_triplets(nrows, ncols, &triplets).map_err(|e| {
        p.err(
            size_line,
            1,
            format!("cannot build the sparse matrix: {e:?}"),
        )
    })?;
    Ok(MtxMatrix::Sparse(a))
}

fn parse_array<'a>(
    p: &Parser,
    data: impl Iterator<Item = (usize, &'a str)>,
    (size_line, nrows, ncols): (usize, usize, usize),
    symmetry: Symmetry,
) -> Result<MtxMatrix, LowRankError> {
    // Positions (i, j) in file order: column-major, lower triangle for symmetric storage.
    let expected: usize = match symmetry {
        Symmetry::General => nrows.checked_mul(ncols),
        Symmetry::Symmetric => nrows.checked_mul(nrows + 1).map(|x| x / 2),
        Symmetry::Skew => nrows.checked_mul(nrows.saturating_sub(1)).map(|x| x / 2),
    }
    .ok_or_else(|| p.err(size_line, 1, format!("size {nrows} x {ncols} overflows")))?;
    let (mut i, mut j) = match symmetry {
        Symmetry::Skew => (1usize, 0usize),
        _ => (0, 0),
    };
    let mut values: Vec<f64> = Vec::new();
    let mut last_line = size_line;
    for (lno, line) in data {
        last_line = lno;
        for (c, t) in tokens(line) {
            if values.len() == expected {
                return Err(p.err(
                    lno,
                    c,
                    format!("more values than the {expected} that a {nrows} x {ncols} array holds"),
                ));
            }
            let v = parse_value(p, lno, c, t, &format!("entry ({}, {})", i + 1, j + 1))?;
            values.push(v);
            i += 1;
            if i == nrows {
                j += 1;
                i = match symmetry {
                    Symmetry::General => 0,
                    Symmetry::Symmetric => j,
                    Symmetry::Skew => j + 1,
                };
            }
        }
    }
    if values.len() != expected {
        let needed = format!("a {nrows} x {ncols} array needs {expected}");
        return Err(p.early_end(last_line, values.len(), "values", &needed));
    }
    let mut m = Mat::zeros(nrows, ncols);
    let mut it = values.into_iter();
    for j in 0..ncols {
        let start = match symmetry {
            Symmetry::General => 0,
            Symmetry::Symmetric => j,
            Symmetry::Skew => j + 1,
        };
        for i in start..nrows {
            // unwrap: exactly `expected` values were read, one per position visited here.
            let v = it.next().unwrap();
            m[(i, j)] = v;
            match symmetry {
                Symmetry::Symmetric => m[(j, i)] = v,
                Symmetry::Skew => m[(j, i)] = -v,
                Symmetry::General => {}
            }
        }
    }
    Ok(MtxMatrix::Dense(m))
}

/// A number in Rust's shortest round-trip form (exponent notation for very large or small).
fn num(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-4..1e15).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Matrix Market text of a sparse matrix: `symmetric` storage (lower triangle) when the
/// matrix is exactly symmetric, `general` otherwise. Values round-trip bit for bit.
pub fn sparse_to_string(a: &SparseMat) -> String {
    let symmetric = super::sparse::is_symmetric(a);
    let mut out = String::new();
    let mut count = 0usize;
    let mut body = String::new();
    for j in 0..a.ncols() {
        let rows = a.row_idx_of_col_raw(j);
        let vals = a.val_of_col(j);
        for (&i, &v) in rows.iter().zip(vals) {
            if symmetric && i < j {
                continue;
            }
            body.push_str(&format!("{} {} {}\n", i + 1, j + 1, num(v)));
            count += 1;
        }
    }
    out.push_str(&format!(
        "%%MatrixMarket matrix coordinate real {}\n% written by advobs\n{} {} {}\n",
        if symmetric { "symmetric" } else { "general" },
        a.nrows(),
        a.ncols(),
        count
    ));
    out.push_str(&body);
    out
}

/// Matrix Market text of a dense matrix (array format, general, column-major).
pub fn dense_to_string(m: &Mat) -> String {
    let mut out = format!(
        "%%MatrixMarket matrix array real general\n% written by advobs\n{} {}\n",
        m.nrows(),
        m.ncols()
    );
    for v in m.iter() {
        out.push_str(&num(*v));
        out.push('\n');
    }
    out
}

fn write_file(path: &Path, text: &str) -> Result<(), LowRankError> {
    std::fs::write(path, text).map_err(|e| LowRankError::Io {
        origin: path.display().to_string(),
        message: format!("cannot write Matrix Market file: {e}"),
    })
}

/// Write a sparse matrix to a Matrix Market file ([`sparse_to_string`]).
pub fn write_sparse(path: &Path, a: &SparseMat) -> Result<(), LowRankError> {
    write_file(path, &sparse_to_string(a))
}

/// Write a dense matrix to a Matrix Market file ([`dense_to_string`]).
pub fn write_dense(path: &Path, m: &Mat) -> Result<(), LowRankError> {
    write_file(path, &dense_to_string(m))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> (usize, usize, String) {
        match parse(text, "t.mtx") {
            Err(LowRankError::Mtx {
                line,
                column,
                message,
                ..
            }) => (line, column, message),
            other => panic!("expected an Mtx error, got {other:?}"),
        }
    }

    #[test]
    fn coordinate_general_and_symmetric() {
        let g = "%%MatrixMarket matrix coordinate real general\n% c\n\n2 3 3\n1 1 1.5\n2 3 -2\n1 2 4e-1\n";
        let MtxMatrix::Sparse(a) = parse(g, "g").unwrap() else {
            panic!("sparse expected")
        };
        let d = crate::lowrank::sparse::to_dense(&a);
        assert_eq!(
            d,
            Mat::from_row_slice(2, 3, &[1.5, 0.4, 0.0, 0.0, 0.0, -2.0])
        );
        let s = "%%MatrixMarket matrix coordinate integer symmetric\n2 2 2\n1 1 3\n2 1 4\n";
        let MtxMatrix::Sparse(a) = parse(s, "s").unwrap() else {
            panic!("sparse expected")
        };
        let d = crate::lowrank::sparse::to_dense(&a);
        assert_eq!(d, Mat::from_row_slice(2, 2, &[3.0, 4.0, 4.0, 0.0]));
    }

    #[test]
    fn array_general_and_symmetric() {
        let g = "%%MatrixMarket matrix array real general\n2 2\n1\n2\n3 4\n";
        let MtxMatrix::Dense(m) = parse(g, "g").unwrap() else {
            panic!("dense expected")
        };
        assert_eq!(m, Mat::from_row_slice(2, 2, &[1.0, 3.0, 2.0, 4.0]));
        let s = "%%MatrixMarket matrix array real symmetric\n2 2\n1\n2\n4\n";
        let MtxMatrix::Dense(m) = parse(s, "s").unwrap() else {
            panic!("dense expected")
        };
        assert_eq!(m, Mat::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]));
    }

    #[test]
    fn round_trip_is_exact() {
        let m = Mat::from_row_slice(2, 3, &[0.1, -1e-300, 3.0, 1e20, 0.0, -7.25]);
        let MtxMatrix::Dense(back) = parse(&dense_to_string(&m), "w").unwrap() else {
            panic!()
        };
        assert_eq!(back, m);
        let a = crate::lowrank::sparse::from_dense(&Mat::from_row_slice(
            3,
            3,
            &[2.0, -1.0, 0.0, -1.0, 2.0, 1e-17, 0.0, 1e-17, 2.0],
        ));
        let text = sparse_to_string(&a);
        assert!(text.contains("symmetric"));
        let MtxMatrix::Sparse(b) = parse(&text, "w").unwrap() else {
            panic!()
        };
        assert_eq!(
            crate::lowrank::sparse::to_dense(&a),
            crate::lowrank::sparse::to_dense(&b)
        );
    }

    #[test]
    fn bad_input_names_line_and_column() {
        let h = "%%MatrixMarket matrix coordinate real general\n";
        assert_eq!(err("").0, 1);
        let (l, _, m) = err("%%MatrixMarket matrix coordinate pattern general\n1 1 1\n1 1\n");
        assert_eq!(l, 1);
        assert!(m.contains("pattern"), "{m}");
        let (l, c, m) = err(&format!("{h}2 2 1\n1 3 1.0\n"));
        assert_eq!((l, c), (3, 3));
        assert!(m.contains("column index 3 is out of range"), "{m}");
        let (l, c, m) = err(&format!("{h}2 2 1\n1 1 nan\n"));
        assert_eq!((l, c), (3, 5));
        assert!(m.contains("non-finite"), "{m}");
        let (l, _, m) = err(&format!("{h}2 2 2\n1 1 1\n1 1 2\n"));
        assert_eq!(l, 4);
        assert!(
            m.contains("duplicate entry (1, 1), first given on line 3"),
            "{m}"
        );
        let (l, _, m) = err(&format!("{h}2 2 3\n1 1 1\n2 2 2\n"));
        assert_eq!(l, 5);
        assert!(m.contains("declares 3"), "{m}");
        let (l, _, m) = err(&format!("{h}2 2 1\n1 1 1\n2 2 2\n"));
        assert_eq!(l, 4);
        assert!(m.contains("more entries"), "{m}");
        let (l, c, m) = err(&format!("{h}2 2 1\n1 1 x\n"));
        assert_eq!((l, c), (3, 5));
        assert!(m.contains("not a real number"), "{m}");
        let (l, _, m) = err("%%MatrixMarket matrix coordinate real symmetric\n2 2 1\n1 2 1\n");
        assert_eq!(l, 3);
        assert!(m.contains("above the diagonal"), "{m}");
        let (l, _, m) = err("%%MatrixMarket matrix array real general\n2 2\n1 2 3\n");
        assert_eq!(l, 4);
        assert!(m.contains("needs 4"), "{m}");
        let (l, c, _) = err("%%MatrixMarket matrix array real general\n1 1\n1 2\n");
        assert_eq!((l, c), (3, 3));
        let (l, c, m) = err(&format!("{h}2 -2 1\n"));
        assert_eq!((l, c), (2, 3));
        assert!(m.contains("non-negative integer"), "{m}");
        // One line.
        let e = parse(&format!("{h}2 2 1\n1 1 inf\n"), "dir/A.mtx").unwrap_err();
        assert_eq!(
            e.to_string(),
            "dir/A.mtx:3:5: non-finite value 'inf' (entry (1, 1))"
        );
    }
}
