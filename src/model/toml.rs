//! Problem files: TOML text -> [`Problem`] (the parser, with errors naming file and key) and
//! [`Problem::to_toml_string`] back. The format is documented on [`crate::model`].

use std::fmt::Write as _;
use std::path::Path;

use ::toml::{Table, Value};

pub(super) use super::validate::{check_a, check_b, check_entries, validate};
use super::{DesignDefaults, ModelError, Problem, SimulationDefaults, TimeDomain};
use crate::Mat;

/// The text of the problem file at `path` and its name for messages (the path as given); a
/// file that cannot be read is [`ModelError::Io`]. Shared by [`Problem::load`] and
/// [`super::LoadedProblem::load`].
pub(crate) fn read_problem_file(path: &Path) -> Result<(String, String), ModelError> {
    let origin = path.display().to_string();
    match std::fs::read_to_string(path) {
        Ok(text) => Ok((text, origin)),
        Err(e) => Err(ModelError::Io {
            file: origin,
            message: e.to_string(),
        }),
    }
}

impl Problem {
    /// Read and validate a problem file (the format: [`crate::model#problem-files`]).
    pub fn load(path: &Path) -> Result<Problem, ModelError> {
        let (text, origin) = read_problem_file(path)?;
        Problem::from_toml_str_in(&text, &origin, path.parent())
    }

    /// Parse and validate problem-file text; `origin` (usually the file name) prefixes messages.
    /// Matrices given as `{ file = "..." }` are read relative to the current directory.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Problem, ModelError> {
        Problem::from_toml_str_in(text, origin, None)
    }

    /// [`Problem::from_toml_str`] with the matrix files (`{ file = "A.mtx" }`) read relative to
    /// `base` (the problem file's directory).
    pub fn from_toml_str_in(
        text: &str,
        origin: &str,
        base: Option<&Path>,
    ) -> Result<Problem, ModelError> {
        let table = parse_table(text, origin)?;
        Problem::from_table(&table, origin, base)
    }

    /// A problem from a parsed problem-file table (matrix files relative to `base`).
    pub(super) fn from_table(
        table: &Table,
        origin: &str,
        base: Option<&Path>,
    ) -> Result<Problem, ModelError> {
        let p = Parser { file: origin, base };
        p.check_keys(table, "")?;
        let name = p.name(table)?;

        let plant = p.required_table(table, "plant")?;
        p.check_keys(plant, "plant")?;
        let a = p.matrix(p.required(plant, "plant", "A", "")?, "plant.A")?;
        let b = p.matrix(p.required(plant, "plant", "B", "")?, "plant.B")?;
        // A's and B's shape fix n and m, which the weights and `states` need.
        check_entries(origin, &a, "plant.A")?;
        check_a(origin, &a)?;
        let n = a.nrows();
        check_entries(origin, &b, "plant.B")?;
        check_b(origin, &b, n)?;
        let m = b.ncols();
        let time_domain = match p.float(plant, "plant", "dt")? {
            None => TimeDomain::Continuous,
            Some(dt) => TimeDomain::Discrete { dt },
        };

        let adversary = p.required_table(table, "adversary")?;
        p.check_keys(adversary, "adversary")?;
        let c = p.sensing(adversary, n)?;

        let weights = p.required_table(table, "weights")?;
        p.check_keys(weights, "weights")?;
        let q = match p.factor(weights, "Q", n)? {
            Some(cq) => crate::linalg::symmetrize(&(cq.transpose() * &cq)),
            None => p.weight(weights, "Q", n, "n", "states")?,
        };
        let r = p.weight(weights, "R", m, "m", "inputs")?;
        let (v, v_semidefinite) = match p.factor(weights, "V", n)? {
            Some(e) => (crate::linalg::symmetrize(&(&e * e.transpose())), true),
            None => (p.weight(weights, "V", n, "n", "states")?, false),
        };
        let cross = weights
            .get("N")
            .map(|nv| p.matrix(nv, "weights.N"))
            .transpose()?;

        let design = p.design_table(table)?;
        let simulation = match p.optional_table(table, "simulation")? {
            None => SimulationDefaults::default(),
            Some(t) => p.simulation(t)?,
        };
        let mut raw = Problem::unvalidated(origin, name, [a, b, c, q, r, v], design);
        raw.simulation = simulation;
        raw.time_domain = time_domain;
        raw.cross = cross;
        raw.v_semidefinite = v_semidefinite;
        validate(raw)
    }

    /// A problem file that [`Problem::from_toml_str`] reads back to this problem (numbers are
    /// written in Rust's shortest round-trip form, so the matrices come back bit for bit).
    pub fn to_toml_string(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "# Problem file written by advobs {}.",
            env!("CARGO_PKG_VERSION")
        );
        let _ = writeln!(
            s,
            "# n = {} states, m = {} inputs, p = {} adversary sensors.",
            self.n(),
            self.m(),
            self.p()
        );
        if let Some(name) = &self.name {
            let _ = writeln!(s, "name = {}", Value::String(name.clone()));
        }
        s.push_str("\n[plant]\n# State matrix A (n x n), one list per row.\n");
        write_matrix(&mut s, "A", &self.a);
        s.push_str("# Input matrix B (n x m).\n");
        write_matrix(&mut s, "B", &self.b);
        if let TimeDomain::Discrete { dt } = self.time_domain {
            s.push_str("# Sample time: x_{k+1} = A x_k + B u_k.\n");
            let _ = writeln!(s, "dt = {}", toml_float(dt));
        }
        s.push_str("\n[adversary]\n# Adversary's sensing matrix C (p x n), one row per sensor.\n");
        write_matrix(&mut s, "C", &self.c);
        s.push_str("\n[weights]\n# State weight Q (n x n, PSD).\n");
        write_matrix(&mut s, "Q", &self.q);
        s.push_str("# Input weight R (m x m, PD).\n");
        write_matrix(&mut s, "R", &self.r);
        if self.v_semidefinite {
            s.push_str("# Factor E of the covariance V = EE' of x(0) (n x r, V only PSD).\n");
            write_matrix(&mut s, "V_factor", &super::sparse::psd_factor(&self.v));
        } else {
            s.push_str("# Covariance V of x(0) (n x n, PD).\n");
            write_matrix(&mut s, "V", &self.v);
        }
        if let Some(nw) = &self.cross {
            s.push_str("# Cross weight N (n x m) of the stage cost x'Qx + 2x'Nu + u'Ru.\n");
            write_matrix(&mut s, "N", nw);
        }
        let d = &self.design;
        if d != &DesignDefaults::default() {
            s.push_str("\n[design]\n");
            for (k, v) in [
                ("lambda", d.lambda),
                ("epsilon", d.epsilon),
                ("delta", d.delta),
            ] {
                if let Some(v) = v {
                    let _ = writeln!(s, "{k} = {}", toml_float(v));
                }
            }
            if let Some(it) = d.max_iterations {
                let _ = writeln!(s, "max_iterations = {it}");
            }
        }
        let sim = &self.simulation;
        if sim != &SimulationDefaults::default() {
            s.push_str("\n[simulation]\n");
            if let Some(x0) = &sim.x0 {
                let _ = writeln!(s, "x0 = {}", toml_list(x0));
            }
            if let Some(poles) = &sim.observer_poles {
                let _ = writeln!(s, "observer_poles = {}", toml_list(poles));
            }
            if let Some(t) = sim.t_end {
                let _ = writeln!(s, "t_end = {}", toml_float(t));
            }
            if let Some(seed) = sim.seed {
                let _ = writeln!(s, "seed = {seed}");
            }
        }
        s
    }
}

// ---------------------------------------------------------------------------------------------
// Parsing (TOML values -> matrices), with errors naming file and key.

/// A weight as written: a multiple of the identity, a diagonal, or a full matrix.
pub(super) enum WeightSpec {
    Scalar(f64),
    Diagonal(Vec<f64>),
    Full(Mat),
}

pub(super) struct Parser<'a> {
    pub(super) file: &'a str,
    /// Directory of the problem file: matrix files are relative to it.
    pub(super) base: Option<&'a Path>,
}

/// Parse problem-file text as a TOML table (syntax errors with line and column).
pub(super) fn parse_table(text: &str, origin: &str) -> Result<Table, ModelError> {
    text.parse::<Table>().map_err(|e| {
        let (line, column) = e.span().map_or((0, 0), |s| line_column(text, s.start));
        ModelError::Syntax {
            file: origin.to_string(),
            line,
            column,
            message: one_line(e.message()),
        }
    })
}

impl Parser<'_> {
    /// The optional top-level `name` (a string).
    pub(super) fn name(&self, table: &Table) -> Result<Option<String>, ModelError> {
        match table.get("name") {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.clone())),
            Some(other) => Err(self.wrong_type("name", "a string", other)),
        }
    }

    /// The adversary's sensing matrix: `[adversary] C`, or `states` (exactly one of them).
    pub(super) fn sensing(&self, adversary: &Table, n: usize) -> Result<Mat, ModelError> {
        match (adversary.get("C"), adversary.get("states")) {
            (Some(_), Some(_)) => Err(ModelError::Conflict {
                file: self.file.to_string(),
                key: "adversary".into(),
                message: "give exactly one of `C` and `states`, not both".into(),
            }),
            (Some(cv), None) => self.matrix(cv, "adversary.C"),
            (None, Some(sv)) => self.states(sv, n),
            (None, None) => Err(ModelError::MissingKey {
                file: self.file.to_string(),
                key: "adversary.C".into(),
                hint: " (give the sensing matrix `C`, or `states = [...]`, the 1-based \
                       indices of the states the adversary measures)"
                    .into(),
            }),
        }
    }

    /// The optional `[design]` table's defaults.
    pub(super) fn design_table(&self, table: &Table) -> Result<DesignDefaults, ModelError> {
        match self.optional_table(table, "design")? {
            None => Ok(DesignDefaults::default()),
            Some(t) => self.design(t),
        }
    }

    pub(super) fn wrong_type(&self, key: &str, expected: &str, found: &Value) -> ModelError {
        ModelError::WrongType {
            file: self.file.to_string(),
            key: key.to_string(),
            expected: expected.to_string(),
            found: describe(found),
        }
    }

    /// Reject keys of `t` (the table `prefix`) that [`TABLE_KEYS`] does not list.
    pub(super) fn check_keys(&self, t: &Table, prefix: &str) -> Result<(), ModelError> {
        let allowed: &[&str] = TABLE_KEYS
            .iter()
            .find(|(name, _)| *name == prefix)
            .map_or(&[], |(_, keys)| keys);
        for k in t.keys() {
            if !allowed.contains(&k.as_str()) {
                return Err(ModelError::UnknownKey {
                    file: self.file.to_string(),
                    // Quoted TOML keys may hold newlines or control characters: escape them,
                    // so that the message stays one line.
                    key: join(prefix, &k.escape_debug().to_string()),
                    allowed: allowed.join(", "),
                    hint: unknown_key_hint(prefix, k, allowed),
                });
            }
        }
        Ok(())
    }

    pub(super) fn required<'t>(
        &self,
        t: &'t Table,
        prefix: &str,
        key: &str,
        hint: &str,
    ) -> Result<&'t Value, ModelError> {
        t.get(key).ok_or_else(|| ModelError::MissingKey {
            file: self.file.to_string(),
            key: join(prefix, key),
            hint: hint.to_string(),
        })
    }

    pub(super) fn required_table<'t>(
        &self,
        t: &'t Table,
        key: &str,
    ) -> Result<&'t Table, ModelError> {
        let hint = format!(" (add a [{key}] table)");
        match self.required(t, "", key, &hint)? {
            Value::Table(inner) => Ok(inner),
            other => Err(self.wrong_type(key, "a table", other)),
        }
    }

    pub(super) fn optional_table<'t>(
        &self,
        t: &'t Table,
        key: &str,
    ) -> Result<Option<&'t Table>, ModelError> {
        match t.get(key) {
            None => Ok(None),
            Some(Value::Table(inner)) => Ok(Some(inner)),
            Some(other) => Err(self.wrong_type(key, "a table", other)),
        }
    }

    /// The path of a matrix given as `{ file = "..." }` (relative to the problem file's
    /// directory), or `None` when `v` is not a table.
    pub(super) fn matrix_path(
        &self,
        v: &Value,
        key: &str,
    ) -> Result<Option<std::path::PathBuf>, ModelError> {
        let Value::Table(t) = v else { return Ok(None) };
        for k in t.keys() {
            if k != "file" {
                return Err(ModelError::UnknownKey {
                    file: self.file.to_string(),
                    key: format!("{key}.{}", k.escape_debug()),
                    allowed: "file".into(),
                    hint: " (a matrix file is written `{ file = \"A.mtx\" }`)".into(),
                });
            }
        }
        let f = match t.get("file") {
            Some(Value::String(f)) => f,
            Some(other) => return Err(self.wrong_type(&format!("{key}.file"), "a string", other)),
            None => {
                return Err(ModelError::MissingKey {
                    file: self.file.to_string(),
                    key: format!("{key}.file"),
                    hint: " (a matrix file is written `{ file = \"A.mtx\" }`)".into(),
                });
            }
        };
        let rel = Path::new(f);
        Ok(Some(match self.base {
            Some(b) if rel.is_relative() => b.join(rel),
            _ => rel.to_path_buf(),
        }))
    }

    /// A Matrix Market file (either format), read as the lowrank reader does.
    pub(super) fn read_mtx(
        &self,
        path: &Path,
        key: &str,
    ) -> Result<crate::lowrank::mtx::MtxMatrix, ModelError> {
        crate::lowrank::mtx::read(path).map_err(|e| ModelError::MatrixFile {
            file: self.file.to_string(),
            key: key.to_string(),
            message: e.to_string(),
        })
    }

    /// A matrix written as a list of rows, or `{ file = "M.mtx" }` (Matrix Market, either
    /// format; a coordinate file is filled in, up to [`super::DENSE_MAX_N`] rows or columns).
    pub(super) fn matrix(&self, v: &Value, key: &str) -> Result<Mat, ModelError> {
        const EXPECTED: &str = "a matrix written as a list of rows, e.g. [[1.0, 0.0], [0.0, 1.0]], \
                                or a Matrix Market file, { file = \"M.mtx\" }";
        if let Some(path) = self.matrix_path(v, key)? {
            return match self.read_mtx(&path, key)? {
                crate::lowrank::mtx::MtxMatrix::Dense(m) => Ok(m),
                crate::lowrank::mtx::MtxMatrix::Sparse(a) => {
                    let big = a.nrows().max(a.ncols());
                    if big > super::DENSE_MAX_N {
                        return Err(ModelError::InvalidValue {
                            file: self.file.to_string(),
                            key: key.to_string(),
                            message: format!(
                                "{}: a {} x {} matrix is too large for the dense solvers \
                                 (at most {} rows and columns); only `advobs design` and \
                                 `advobs lqr` handle sparse problems at this size",
                                path.display(),
                                a.nrows(),
                                a.ncols(),
                                super::DENSE_MAX_N
                            ),
                        });
                    }
                    Ok(crate::lowrank::sparse::to_dense(&a))
                }
            };
        }
        let Value::Array(rows) = v else {
            return Err(self.wrong_type(key, EXPECTED, v));
        };
        if rows.is_empty() {
            return Err(self.empty(key));
        }
        if rows.iter().all(|x| number(x).is_some()) {
            return Err(ModelError::WrongType {
                file: self.file.to_string(),
                key: key.to_string(),
                expected: "a list of rows (write [[...]] for a single row)".into(),
                found: "a flat list of numbers".into(),
            });
        }
        let mut data: Vec<Vec<f64>> = Vec::with_capacity(rows.len());
        for (i, row) in rows.iter().enumerate() {
            let Value::Array(entries) = row else {
                return Err(ModelError::WrongType {
                    file: self.file.to_string(),
                    key: key.to_string(),
                    expected: format!("row {} to be a list of numbers", i + 1),
                    found: describe(row),
                });
            };
            if i > 0 && entries.len() != data[0].len() {
                return Err(ModelError::Ragged {
                    file: self.file.to_string(),
                    key: key.to_string(),
                    row: i + 1,
                    len: entries.len(),
                    expected: data[0].len(),
                });
            }
            let mut r = Vec::with_capacity(entries.len());
            for (j, e) in entries.iter().enumerate() {
                r.push(number(e).ok_or_else(|| ModelError::NonNumeric {
                    file: self.file.to_string(),
                    key: key.to_string(),
                    row: i + 1,
                    col: j + 1,
                    found: describe(e),
                })?);
            }
            data.push(r);
        }
        if data[0].is_empty() {
            return Err(self.empty(key));
        }
        Ok(Mat::from_fn(data.len(), data[0].len(), |i, j| data[i][j]))
    }

    /// A flat list of numbers (`x0`, `observer_poles`, a diagonal).
    pub(super) fn list(&self, v: &Value, key: &str) -> Result<Vec<f64>, ModelError> {
        let Value::Array(items) = v else {
            return Err(self.wrong_type(key, "a list of numbers", v));
        };
        if items.is_empty() {
            return Err(self.empty(key));
        }
        items
            .iter()
            .enumerate()
            .map(|(i, x)| {
                number(x).ok_or_else(|| ModelError::NonNumeric {
                    file: self.file.to_string(),
                    key: key.to_string(),
                    row: 1,
                    col: i + 1,
                    found: describe(x),
                })
            })
            .collect()
    }

    pub(super) fn empty(&self, key: &str) -> ModelError {
        ModelError::Empty {
            file: self.file.to_string(),
            key: key.to_string(),
        }
    }

    /// `states = [i, j, ...]` (1-based) -> the selector matrix with rows `e_i'`.
    pub(super) fn states(&self, v: &Value, n: usize) -> Result<Mat, ModelError> {
        let key = "adversary.states";
        let Value::Array(items) = v else {
            return Err(self.wrong_type(key, "a list of 1-based state indices", v));
        };
        if items.is_empty() {
            return Err(self.empty(key));
        }
        let mut idx: Vec<usize> = Vec::with_capacity(items.len());
        for x in items {
            let Value::Integer(i) = x else {
                return Err(self.wrong_type(key, "integer state indices (1-based)", x));
            };
            if *i < 1 || *i as u64 > n as u64 {
                return Err(ModelError::StateIndex {
                    file: self.file.to_string(),
                    key: key.to_string(),
                    index: *i,
                    n,
                });
            }
            let i = *i as usize;
            if idx.contains(&i) {
                return Err(ModelError::InvalidValue {
                    file: self.file.to_string(),
                    key: key.to_string(),
                    message: format!("state {i} is listed twice"),
                });
            }
            idx.push(i);
        }
        Ok(Mat::from_fn(idx.len(), n, |r, j| {
            if idx[r] == j + 1 { 1.0 } else { 0.0 }
        }))
    }

    /// `weights.<name>_factor` (`Cq` with `n` columns for `Q = Cq'Cq`, `E` with `n` rows for
    /// `V = EE'`), inline or a file; `None` when absent. Giving both `<name>` and
    /// `<name>_factor` is an error.
    pub(super) fn factor(
        &self,
        t: &Table,
        name: &str,
        n: usize,
    ) -> Result<Option<Mat>, ModelError> {
        let key = format!("{name}_factor");
        let Some(v) = t.get(&key) else {
            return Ok(None);
        };
        if t.contains_key(name) {
            return Err(ModelError::Conflict {
                file: self.file.to_string(),
                key: "weights".into(),
                message: format!("give exactly one of `{name}` and `{key}`, not both"),
            });
        }
        let full = format!("weights.{key}");
        let m = self.matrix(v, &full)?;
        check_entries(self.file, &m, &full)?;
        let (ok, expected, reason) = if name == "Q" {
            (
                m.ncols() == n,
                format!("{n} columns"),
                format!("Cq with Q = Cq'Cq has one column per state; A is {n} x {n}"),
            )
        } else {
            (
                m.nrows() == n,
                format!("{n} rows"),
                format!("E with V = EE' has one row per state; A is {n} x {n}"),
            )
        };
        if !ok {
            return Err(ModelError::Dimension {
                file: self.file.to_string(),
                key: full,
                expected,
                got: format!("{} x {}", m.nrows(), m.ncols()),
                reason,
            });
        }
        Ok(Some(m))
    }

    pub(super) fn weight_spec(&self, v: &Value, key: &str) -> Result<WeightSpec, ModelError> {
        if let Some(x) = number(v) {
            return Ok(WeightSpec::Scalar(x));
        }
        if matches!(v, Value::Table(_)) {
            return Ok(WeightSpec::Full(self.matrix(v, key)?));
        }
        match v {
            Value::Array(items) if items.is_empty() => Err(self.empty(key)),
            Value::Array(items) if items.iter().all(|x| number(x).is_some()) => {
                Ok(WeightSpec::Diagonal(self.list(v, key)?))
            }
            Value::Array(items) if items.iter().any(|x| matches!(x, Value::Array(_))) => {
                Ok(WeightSpec::Full(self.matrix(v, key)?))
            }
            Value::Array(_) => {
                // A flat list with a non-number in it: report the entry.
                self.list(v, key).map(WeightSpec::Diagonal)
            }
            other => Err(self.wrong_type(
                key,
                "a number (that multiple of I), a list (a diagonal) or a matrix (a list of rows)",
                other,
            )),
        }
    }

    /// `weights.<name>`, expanded to `dim x dim` (`what` is "n" or "m", `unit` "states"/"inputs").
    pub(super) fn weight(
        &self,
        t: &Table,
        name: &str,
        dim: usize,
        what: &str,
        unit: &str,
    ) -> Result<Mat, ModelError> {
        let key = format!("weights.{name}");
        let hint = if name == "R" {
            String::new()
        } else {
            format!(" (or `{name}_factor`)")
        };
        let v = self.required(t, "weights", name, &hint)?;
        Ok(match self.weight_spec(v, &key)? {
            WeightSpec::Scalar(x) => Mat::identity(dim, dim) * x,
            WeightSpec::Diagonal(d) => {
                if d.len() != dim {
                    return Err(ModelError::Dimension {
                        file: self.file.to_string(),
                        key,
                        expected: format!("{dim} diagonal entries"),
                        got: format!("{}", d.len()),
                        reason: format!("one per {}: {what} = {dim}", &unit[..unit.len() - 1]),
                    });
                }
                Mat::from_diagonal(&nalgebra::DVector::from_vec(d))
            }
            WeightSpec::Full(m) => m,
        })
    }

    fn float(&self, t: &Table, prefix: &str, k: &str) -> Result<Option<f64>, ModelError> {
        match t.get(k) {
            None => Ok(None),
            Some(v) => number(v)
                .map(Some)
                .ok_or_else(|| self.wrong_type(&join(prefix, k), "a number", v)),
        }
    }

    fn integer(&self, t: &Table, prefix: &str, k: &str) -> Result<Option<i64>, ModelError> {
        match t.get(k) {
            None => Ok(None),
            Some(Value::Integer(i)) => Ok(Some(*i)),
            Some(v) => Err(self.wrong_type(&join(prefix, k), "an integer", v)),
        }
    }

    pub(super) fn design(&self, t: &Table) -> Result<DesignDefaults, ModelError> {
        self.check_keys(t, "design")?;
        let max_iterations = match self.integer(t, "design", "max_iterations")? {
            None => None,
            Some(i) if i >= 1 => Some(usize::try_from(i).unwrap_or(usize::MAX)),
            Some(i) => {
                return Err(ModelError::InvalidValue {
                    file: self.file.to_string(),
                    key: "design.max_iterations".into(),
                    message: format!("must be at least 1, got {i}"),
                });
            }
        };
        Ok(DesignDefaults {
            lambda: self.float(t, "design", "lambda")?,
            epsilon: self.float(t, "design", "epsilon")?,
            delta: self.float(t, "design", "delta")?,
            max_iterations,
        })
    }

    pub(super) fn simulation(&self, t: &Table) -> Result<SimulationDefaults, ModelError> {
        self.check_keys(t, "simulation")?;
        let seed = match self.integer(t, "simulation", "seed")? {
            None => None,
            Some(i) => Some(u64::try_from(i).map_err(|_| ModelError::InvalidValue {
                file: self.file.to_string(),
                key: "simulation.seed".into(),
                message: format!("must be a non-negative integer, got {i}"),
            })?),
        };
        Ok(SimulationDefaults {
            x0: t
                .get("x0")
                .map(|v| self.list(v, "simulation.x0"))
                .transpose()?,
            observer_poles: t
                .get("observer_poles")
                .map(|v| self.list(v, "simulation.observer_poles"))
                .transpose()?,
            t_end: self.float(t, "simulation", "t_end")?,
            seed,
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Small helpers.

fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Integer(i) => Some(*i as f64),
        Value::Float(f) => Some(*f),
        _ => None,
    }
}

fn describe(v: &Value) -> String {
    match v {
        Value::String(s) => format!("the string {:?}", s),
        Value::Integer(i) => format!("the integer {i}"),
        Value::Float(f) => format!("the number {f:?}"),
        Value::Boolean(b) => format!("the boolean {b}"),
        Value::Datetime(d) => format!("the date-time {d}"),
        Value::Array(a) if a.is_empty() => "an empty list".into(),
        Value::Array(_) => "a list".into(),
        Value::Table(_) => "a table".into(),
    }
}

/// The keys of every table of the format (`""` is the top level).
const TABLE_KEYS: [(&str, &[&str]); 6] = [
    (
        "",
        &[
            "name",
            "plant",
            "adversary",
            "weights",
            "design",
            "simulation",
        ],
    ),
    ("plant", &["A", "B", "dt"]),
    ("adversary", &["C", "states"]),
    ("weights", &["Q", "R", "V", "N", "Q_factor", "V_factor"]),
    ("design", &["lambda", "epsilon", "delta", "max_iterations"]),
    ("simulation", &["x0", "observer_poles", "t_end", "seed"]),
];

/// Advice for an unknown key: a case slip, or the table where the key belongs.
fn unknown_key_hint(prefix: &str, key: &str, allowed: &[&str]) -> String {
    if let Some(k) = allowed.iter().find(|a| a.eq_ignore_ascii_case(key)) {
        return format!("; did you mean `{k}`? (keys are case-sensitive)");
    }
    for (table, keys) in TABLE_KEYS {
        if table != prefix && keys.contains(&key) {
            return if table.is_empty() {
                format!("; `{key}` belongs at the top level, before any [table]")
            } else {
                format!("; `{key}` belongs in the [{table}] table")
            };
        }
    }
    String::new()
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

/// 1-based line and column (in characters) of byte offset `pos` in `text`.
fn line_column(text: &str, pos: usize) -> (usize, usize) {
    let mut pos = pos.min(text.len());
    while !text.is_char_boundary(pos) {
        pos -= 1;
    }
    let before = &text[..pos];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, text[line_start..pos].chars().count() + 1)
}

fn one_line(msg: &str) -> String {
    msg.split('\n')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

/// A finite float in TOML syntax, exactly (Rust's shortest round-trip form: `1.0`, `1e-5`).
fn toml_float(x: f64) -> String {
    format!("{x:?}")
}

fn toml_list(xs: &[f64]) -> String {
    let items: Vec<String> = xs.iter().map(|&x| toml_float(x)).collect();
    format!("[{}]", items.join(", "))
}

fn write_matrix(s: &mut String, key: &str, m: &Mat) {
    let _ = writeln!(s, "{key} = [");
    for i in 0..m.nrows() {
        let row: Vec<f64> = (0..m.ncols()).map(|j| m[(i, j)]).collect();
        let _ = writeln!(s, "  {},", toml_list(&row));
    }
    s.push_str("]\n");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_column_counts_characters() {
        let t = "ab\ncdé f\n";
        assert_eq!(line_column(t, 0), (1, 1));
        assert_eq!(line_column(t, 3), (2, 1));
        // 'é' is two bytes: byte 7 is the space after it, the 4th character of line 2.
        assert_eq!(line_column(t, 7), (2, 4));
        assert_eq!(line_column(t, 999), (3, 1));
    }

    #[test]
    fn toml_float_round_trip_form() {
        assert_eq!(toml_float(1e-5), "1e-5");
        assert_eq!(toml_float(2.0), "2.0");
    }
}
