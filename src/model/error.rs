//! [`ModelError`]: why a problem was rejected, one line naming the file, the key and the place.

/// Why a problem file or a programmatic problem was rejected.
///
/// Every variant names the file (`file`: the path, or [`MEMORY_ORIGIN`](super::MEMORY_ORIGIN));
/// rows and columns are 1-based. Messages are one line: `file: key: what is wrong`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// The file could not be read.
    #[error("{file}: cannot read problem file: {message}")]
    Io {
        /// File name.
        file: String,
        /// The I/O error text.
        message: String,
    },
    /// The text is not valid TOML.
    #[error("{}: TOML syntax error: {message}", location(file, *line, *column))]
    Syntax {
        /// File name.
        file: String,
        /// 1-based line of the error (0 when unknown).
        line: usize,
        /// 1-based column (in characters) of the error (0 when unknown).
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// A key that the format does not define.
    #[error("{file}: {key}: unknown key (allowed here: {allowed}){hint}")]
    UnknownKey {
        /// File name.
        file: String,
        /// Full dotted key, e.g. `weights.S`.
        key: String,
        /// The keys allowed in that table.
        allowed: String,
        /// Extra advice, e.g. the table where the key belongs (may be empty).
        hint: String,
    },
    /// A required key is absent.
    #[error("{file}: {key}: missing required key{hint}")]
    MissingKey {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// Extra advice (may be empty).
        hint: String,
    },
    /// Keys that exclude each other are both given.
    #[error("{file}: {key}: {message}")]
    Conflict {
        /// File name.
        file: String,
        /// The table or key concerned.
        key: String,
        /// What conflicts.
        message: String,
    },
    /// A value has the wrong TOML type (e.g. a string where a matrix is expected).
    #[error("{file}: {key}: expected {expected}, found {found}")]
    WrongType {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// What the format expects.
        expected: String,
        /// What the file has.
        found: String,
    },
    /// A matrix or list entry is not a number.
    #[error("{file}: {key}: entry ({row},{col}) is not a number (found {found})")]
    NonNumeric {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// 1-based row.
        row: usize,
        /// 1-based column.
        col: usize,
        /// The TOML type found.
        found: String,
    },
    /// The rows of a matrix have different lengths.
    #[error(
        "{file}: {key}: ragged matrix: row {row} has {len} {} but row 1 has {expected}",
        if *len == 1 { "entry" } else { "entries" }
    )]
    Ragged {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// 1-based index of the first row with the wrong length.
        row: usize,
        /// Its length.
        len: usize,
        /// The length of row 1.
        expected: usize,
    },
    /// A matrix (or list) has no entries.
    #[error("{file}: {key}: empty matrix (it needs at least one row and one column)")]
    Empty {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
    },
    /// A matrix does not have the dimensions the others imply.
    #[error("{file}: {key}: wrong dimensions: expected {expected}, got {got} ({reason})")]
    Dimension {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// Expected shape.
        expected: String,
        /// Actual shape.
        got: String,
        /// Why that shape is expected.
        reason: String,
    },
    /// An entry is NaN or infinite.
    #[error("{file}: {key}: entry ({row},{col}) = {value} is not finite")]
    NonFinite {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// 1-based row.
        row: usize,
        /// 1-based column.
        col: usize,
        /// The value (NaN or +-inf).
        value: f64,
    },
    /// A weight matrix is not symmetric (beyond [`SYMMETRY_TOL`](super::SYMMETRY_TOL)).
    #[error(
        "{file}: {key}: not symmetric: entry ({row},{col}) = {upper:?} but ({col},{row}) = {lower:?}"
    )]
    NotSymmetric {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// 1-based row of the upper-triangle entry.
        row: usize,
        /// 1-based column of the upper-triangle entry.
        col: usize,
        /// Entry `(row, col)`.
        upper: f64,
        /// Entry `(col, row)`.
        lower: f64,
    },
    /// `Q` has a negative eigenvalue beyond [`PSD_TOL`](super::PSD_TOL).
    #[error(
        "{file}: {key}: not positive semidefinite: smallest eigenvalue {} is below -{} (the tolerance)",
        fmt_g(*min_eig),
        fmt_g(*tol)
    )]
    NotPsd {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// Smallest eigenvalue.
        min_eig: f64,
        /// The absolute tolerance that was applied.
        tol: f64,
    },
    /// `R` or `V` is not positive definite (beyond [`PD_TOL`](super::PD_TOL)).
    #[error(
        "{file}: {key}: not positive definite: smallest eigenvalue {} (largest {})",
        fmt_g(*min_eig),
        fmt_g(*max_eig)
    )]
    NotPd {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// Smallest eigenvalue.
        min_eig: f64,
        /// Largest eigenvalue.
        max_eig: f64,
    },
    /// `(A, B)` has an uncontrollable eigenvalue with `Re >= 0`.
    #[error(
        "{file}: plant.A, plant.B: (A, B) is not stabilizable: eigenvalue {} of A (Re >= 0) is uncontrollable (PBH test: rank [A - lI, B] < n)",
        fmt_complex(*eigenvalue)
    )]
    NotStabilizable {
        /// File name.
        file: String,
        /// The offending eigenvalue `(re, im)` (the one with the largest real part).
        eigenvalue: (f64, f64),
    },
    /// A discrete-time `(A, B)` has an uncontrollable eigenvalue on or outside the unit circle.
    #[error(
        "{file}: plant.A, plant.B: the discrete-time (A, B) is not stabilizable: eigenvalue {} of A (|l| = {}, >= 1) is uncontrollable (PBH test: rank [A - lI, B] < n)",
        fmt_complex(*eigenvalue),
        fmt_g(eigenvalue.0.hypot(eigenvalue.1))
    )]
    NotSchurStabilizable {
        /// File name.
        file: String,
        /// The offending eigenvalue `(re, im)` (the one of largest modulus).
        eigenvalue: (f64, f64),
    },
    /// A parameter that must be positive and finite is not.
    #[error("{file}: {key}: must be positive and finite, got {value}")]
    NotPositive {
        /// File name.
        file: String,
        /// Full dotted key, e.g. `design.lambda`.
        key: String,
        /// The value given.
        value: f64,
    },
    /// A state index in `adversary.states` is out of range.
    #[error("{file}: {key}: state index {index} is out of range 1..={n} (indices are 1-based)")]
    StateIndex {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// The index given.
        index: i64,
        /// Number of states.
        n: usize,
    },
    /// A sensor row passed to [`Problem::with_sensors`](super::Problem::with_sensors) is out of range.
    #[error("{file}: adversary.C: sensor row {index} (0-based) is out of range: C has {p} rows")]
    SensorIndex {
        /// File name.
        file: String,
        /// The 0-based row index given.
        index: usize,
        /// Number of rows of `C`.
        p: usize,
    },
    /// Any other invalid value (zero iterations, an unstable observer pole, a repeated state...).
    #[error("{file}: {key}: {message}")]
    InvalidValue {
        /// File name.
        file: String,
        /// Full dotted key.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A matrix file (`{ file = "A.mtx" }`) is missing or malformed (`message` names the matrix
    /// file and, for a malformed one, its line and column).
    #[error("{file}: {key}: {message}")]
    MatrixFile {
        /// File name (the problem file).
        file: String,
        /// Full dotted key.
        key: String,
        /// The reader's message.
        message: String,
    },
    /// A numerical check could not be carried out (e.g. the eigenvalue iteration failed).
    #[error("{file}: {key}: numerical check failed: {message}")]
    Numerical {
        /// File name.
        file: String,
        /// The key concerned.
        key: String,
        /// The underlying error.
        message: String,
    },
}

impl ModelError {
    /// The file (or [`MEMORY_ORIGIN`](super::MEMORY_ORIGIN)) the error is about.
    pub fn file(&self) -> &str {
        match self {
            ModelError::Io { file, .. }
            | ModelError::Syntax { file, .. }
            | ModelError::UnknownKey { file, .. }
            | ModelError::MissingKey { file, .. }
            | ModelError::Conflict { file, .. }
            | ModelError::WrongType { file, .. }
            | ModelError::NonNumeric { file, .. }
            | ModelError::Ragged { file, .. }
            | ModelError::Empty { file, .. }
            | ModelError::Dimension { file, .. }
            | ModelError::NonFinite { file, .. }
            | ModelError::NotSymmetric { file, .. }
            | ModelError::NotPsd { file, .. }
            | ModelError::NotPd { file, .. }
            | ModelError::NotStabilizable { file, .. }
            | ModelError::NotSchurStabilizable { file, .. }
            | ModelError::NotPositive { file, .. }
            | ModelError::StateIndex { file, .. }
            | ModelError::SensorIndex { file, .. }
            | ModelError::InvalidValue { file, .. }
            | ModelError::MatrixFile { file, .. }
            | ModelError::Numerical { file, .. } => file,
        }
    }

    /// The dotted key the error is about, when there is one.
    pub fn key(&self) -> Option<&str> {
        match self {
            ModelError::Io { .. } | ModelError::Syntax { .. } => None,
            ModelError::NotStabilizable { .. } | ModelError::NotSchurStabilizable { .. } => {
                Some("plant")
            }
            ModelError::SensorIndex { .. } => Some("adversary.C"),
            ModelError::UnknownKey { key, .. }
            | ModelError::MissingKey { key, .. }
            | ModelError::Conflict { key, .. }
            | ModelError::WrongType { key, .. }
            | ModelError::NonNumeric { key, .. }
            | ModelError::Ragged { key, .. }
            | ModelError::Empty { key, .. }
            | ModelError::Dimension { key, .. }
            | ModelError::NonFinite { key, .. }
            | ModelError::NotSymmetric { key, .. }
            | ModelError::NotPsd { key, .. }
            | ModelError::NotPd { key, .. }
            | ModelError::NotPositive { key, .. }
            | ModelError::StateIndex { key, .. }
            | ModelError::InvalidValue { key, .. }
            | ModelError::MatrixFile { key, .. }
            | ModelError::Numerical { key, .. } => Some(key),
        }
    }
}

fn location(file: &str, line: usize, column: usize) -> String {
    if line == 0 {
        file.to_string()
    } else {
        format!("{file}:{line}:{column}")
    }
}

/// A number with about 6 significant digits (for computed quantities in messages).
fn fmt_g(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if (1e-4..1e6).contains(&a) {
        let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{x:.5e}");
        match s.split_once('e') {
            Some((mant, exp)) if mant.contains('.') => {
                format!("{}e{exp}", mant.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => s,
        }
    }
}

/// `re`, or `re + im i` / `re - im i`.
fn fmt_complex((re, im): (f64, f64)) -> String {
    if im == 0.0 {
        fmt_g(re)
    } else {
        let sign = if im < 0.0 { '-' } else { '+' };
        format!("{} {sign} {}i", fmt_g(re), fmt_g(im.abs()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_formatting() {
        assert_eq!(fmt_g(0.5), "0.5");
        assert_eq!(fmt_g(-0.5), "-0.5");
        assert_eq!(fmt_g(1.0), "1");
        assert_eq!(fmt_g(123456.7), "123457");
        assert_eq!(fmt_g(1e-12), "1e-12");
        assert_eq!(fmt_g(-2.5e7), "-2.5e7");
        assert_eq!(fmt_complex((0.0, -1.0)), "0 - 1i");
    }
}
