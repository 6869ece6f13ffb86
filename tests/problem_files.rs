//! Problem files (TOML): the shipped examples, the accepted shorthands, the round trip through
//! `Problem::to_toml_string`, and one test per validation rule (each triggers its own
//! `ModelError` variant with a message naming the file and the key).

use advobs::model::{
    Controllability, DesignDefaults, MEMORY_ORIGIN, ModelError, Problem, SimulationDefaults,
};
use advobs::{Mat, paper};
use std::path::Path;

/// The paper's intuitive example (Section V-A) with every table given.
const BASE: &str = r#"
name = "t"
[plant]
A = [[0.0, 1.0], [0.0, 0.0]]
B = [[1.0], [1.0]]
[adversary]
C = [[1.0, 0.0]]
[weights]
Q = 0.2
R = 1.0
V = 1.0
[design]
lambda = 0.01
epsilon = 1e-4
delta = 1e-3
"#;

fn rows(r: &[&[f64]]) -> Mat {
    Mat::from_fn(r.len(), r[0].len(), |i, j| r[i][j])
}

/// `BASE` with one substring replaced (the replaced text must occur).
fn edit(old: &str, new: &str) -> String {
    assert!(BASE.contains(old), "{old:?} not in BASE");
    BASE.replacen(old, new, 1)
}

fn ok(text: &str) -> Problem {
    match Problem::from_toml_str(text, "t.toml") {
        Ok(p) => p,
        Err(e) => panic!("unexpected error: {e}"),
    }
}

fn err(text: &str) -> ModelError {
    match Problem::from_toml_str(text, "t.toml") {
        Ok(p) => panic!("accepted a bad problem: {p:?}"),
        Err(e) => e,
    }
}

/// The message is one line, starts with the file and names the key.
fn assert_msg(e: &ModelError, key: &str, fragment: &str) {
    let msg = e.to_string();
    assert!(!msg.contains('\n'), "multi-line message: {msg}");
    assert!(
        msg.starts_with("t.toml"),
        "message does not name the file: {msg}"
    );
    assert!(msg.contains(key), "message does not name {key}: {msg}");
    assert!(msg.contains(fragment), "message lacks {fragment:?}: {msg}");
    assert_eq!(e.file(), "t.toml");
}

fn manifest(p: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

// ---------------------------------------------------------------------------------------------
// The shipped examples.

#[test]
fn intuitive_example_loads() {
    let p = Problem::load(&manifest("examples/intuitive.toml")).unwrap();
    assert_eq!((p.n(), p.m(), p.p()), (2, 1, 1));
    assert_eq!(p.name.as_deref(), Some("intuitive"));
    // Section V-A: A = [[0, 1], [0, 0]], B = [1; 1], C = [1 0], Q = 0.2 I, R = 1, V = I.
    assert_eq!(p.a, rows(&[&[0.0, 1.0], &[0.0, 0.0]]));
    assert_eq!(p.b, rows(&[&[1.0], &[1.0]]));
    assert_eq!(p.c, rows(&[&[1.0, 0.0]]));
    assert_eq!(p.q, Mat::identity(2, 2) * 0.2);
    assert_eq!(p.r, rows(&[&[1.0]]));
    assert_eq!(p.v, Mat::identity(2, 2));
    assert_eq!(
        p.design,
        DesignDefaults {
            lambda: Some(0.01),
            epsilon: Some(1e-4),
            delta: Some(1e-3),
            max_iterations: None,
        }
    );
    assert_eq!(p.controllability(), &Controllability::Controllable);
    assert!(p.origin.ends_with("intuitive.toml"));
}

#[test]
fn admire_example_loads_with_the_json_matrices() {
    let p = Problem::load(&manifest("examples/admire.toml")).unwrap();
    assert_eq!((p.n(), p.m(), p.p()), (5, 7, 3));
    // A and B are bit-for-bit the ones in the shared ADMIRE data file (tests/data/admire.json
    // is a byte-for-byte copy of it; tests read nothing outside the repository).
    let text = std::fs::read_to_string(manifest("tests/data/admire.json"))
        .expect("tests/data/admire.json");
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let to_mat = |v: &serde_json::Value| -> Mat {
        let r: Vec<Vec<f64>> = serde_json::from_value(v.clone()).unwrap();
        Mat::from_fn(r.len(), r[0].len(), |i, j| r[i][j])
    };
    assert_eq!(p.a, to_mat(&json["A"]));
    assert_eq!(p.b, to_mat(&json["B"]));
    // The adversary measures states 1, 3 and 5; Q = I5, R = 10 I7, V = I5 (Section V-B).
    let mut c = Mat::zeros(3, 5);
    c[(0, 0)] = 1.0;
    c[(1, 2)] = 1.0;
    c[(2, 4)] = 1.0;
    assert_eq!(p.c, c);
    assert_eq!(p.q, Mat::identity(5, 5));
    // The paper's settings (Section V-B; `advobs::paper` gives each its TeX line).
    assert_eq!(p.r, Mat::identity(7, 7) * paper::ADMIRE_R);
    assert_eq!(p.v, Mat::identity(5, 5));
    assert_eq!(p.design.lambda, Some(paper::ADMIRE_LAMBDA));
    assert_eq!(p.design.epsilon, Some(paper::ADMIRE_EPSILON));
    assert_eq!(p.design.delta, Some(paper::ADMIRE_DELTA));
    assert_eq!(
        p.simulation.observer_poles.as_deref(),
        Some(&paper::OBSERVER_POLES[..])
    );
    assert!(p.is_controllable());
}

// ---------------------------------------------------------------------------------------------
// Shorthands.

#[test]
fn scalars_are_multiples_of_the_identity_and_integers_are_numbers() {
    let p = ok(&edit("Q = 0.2\nR = 1.0\nV = 1.0", "Q = 3\nR = 2\nV = 0.5"));
    assert_eq!(p.q, Mat::identity(2, 2) * 3.0);
    assert_eq!(p.r, rows(&[&[2.0]]));
    assert_eq!(p.v, Mat::identity(2, 2) * 0.5);
    let p = ok(&edit(
        "A = [[0.0, 1.0], [0.0, 0.0]]",
        "A = [[0, 1], [0, 0]]",
    ));
    assert_eq!(p.a, rows(&[&[0.0, 1.0], &[0.0, 0.0]]));
    let p = ok(&edit("lambda = 0.01", "lambda = 2"));
    assert_eq!(p.design.lambda, Some(2.0));
}

#[test]
fn lists_are_diagonals() {
    let p = ok(&edit("Q = 0.2", "Q = [1, 2]").replace("V = 1.0", "V = [0.5, 4.0]"));
    assert_eq!(p.q, rows(&[&[1.0, 0.0], &[0.0, 2.0]]));
    assert_eq!(p.v, rows(&[&[0.5, 0.0], &[0.0, 4.0]]));
    // A full matrix is taken as it is.
    let p = ok(&edit("Q = 0.2", "Q = [[2, 1], [1, 2]]"));
    assert_eq!(p.q, rows(&[&[2.0, 1.0], &[1.0, 2.0]]));
}

#[test]
fn states_form_equals_explicit_c() {
    let a = "A = [[0, 1, 0], [0, 0, 1], [-1, -2, -3]]";
    let b = "B = [[0], [0], [1]]";
    let base = BASE
        .replace("A = [[0.0, 1.0], [0.0, 0.0]]", a)
        .replace("B = [[1.0], [1.0]]", b);
    let explicit = ok(&base.replace("C = [[1.0, 0.0]]", "C = [[0, 0, 1], [1, 0, 0]]"));
    let short = ok(&base.replace("C = [[1.0, 0.0]]", "states = [3, 1]"));
    assert_eq!(explicit.c, short.c);
    assert_eq!(short.c, rows(&[&[0.0, 0.0, 1.0], &[1.0, 0.0, 0.0]]));
}

#[test]
fn optional_tables_and_keys() {
    // No name, no [design]: defaults are None.
    let minimal = BASE.replace("name = \"t\"\n", "").replace(
        "[design]\nlambda = 0.01\nepsilon = 1e-4\ndelta = 1e-3\n",
        "",
    );
    let p = ok(&minimal);
    assert_eq!(p.name, None);
    assert_eq!(p.design, DesignDefaults::default());
    assert_eq!(p.simulation, SimulationDefaults::default());
    // Every optional key.
    let full = format!(
        "{BASE}max_iterations = 40\n[simulation]\nx0 = [1, -1]\nobserver_poles = [-2, -3]\n\
         t_end = 10\nseed = 7\n"
    );
    let p = ok(&full);
    assert_eq!(p.design.max_iterations, Some(40));
    assert_eq!(
        p.simulation,
        SimulationDefaults {
            x0: Some(vec![1.0, -1.0]),
            observer_poles: Some(vec![-2.0, -3.0]),
            t_end: Some(10.0),
            seed: Some(7),
        }
    );
}

#[test]
fn round_trip_through_to_toml_string() {
    let full = format!(
        "{}max_iterations = 40\n[simulation]\nx0 = [0.1, -1e-300]\nobserver_poles = [-2, -3]\n\
         t_end = 10\nseed = 7\n",
        BASE.replace("name = \"t\"", r#"name = "quote \" and \\ backslash""#)
            .replace(
                "Q = 0.2",
                "Q = [[0.1, 0.30000000000000004], [0.30000000000000004, 1e10]]"
            )
            .replace(
                "A = [[0.0, 1.0], [0.0, 0.0]]",
                "A = [[-1e-7, 1.0], [0.1, 3.5e-20]]"
            )
    );
    let admire = Problem::load(&manifest("examples/admire.toml")).unwrap();
    for p in [ok(BASE), ok(&full), admire] {
        let text = p.to_toml_string();
        let q = match Problem::from_toml_str(&text, "round-trip.toml") {
            Ok(q) => q,
            Err(e) => panic!("{e}\n{text}"),
        };
        assert_eq!(q.name, p.name);
        // Bit-for-bit equal matrices (shortest round-trip number formatting).
        assert_eq!(q.a, p.a);
        assert_eq!(q.b, p.b);
        assert_eq!(q.c, p.c);
        assert_eq!(q.q, p.q);
        assert_eq!(q.r, p.r);
        assert_eq!(q.v, p.v);
        assert_eq!(q.design, p.design);
        assert_eq!(q.simulation, p.simulation);
        assert_eq!(q.controllability(), p.controllability());
    }
}

#[test]
fn nearly_symmetric_weights_are_symmetrised_and_rounding_negative_q_is_accepted() {
    // Asymmetry 1e-12 relative is below the 1e-10 tolerance: accepted and symmetrised.
    let p = ok(&edit("Q = 0.2", "Q = [[1.0, 0.5], [0.500000000001, 1.0]]"));
    assert_eq!(p.q[(0, 1)], p.q[(1, 0)]);
    assert!((p.q[(0, 1)] - 0.5000000000005).abs() < 1e-15);
    // Q = [[1, 1], [1, 1 - 2e-14]] has eigenvalue ~ -1e-14 (rounding level): accepted.
    let p = ok(&edit(
        "Q = 0.2",
        "Q = [[1.0, 1.0], [1.0, 0.99999999999998]]",
    ));
    assert_eq!(p.n(), 2);
}

#[test]
fn stabilizable_but_not_controllable_is_accepted_and_recorded() {
    // CAREX 1.2 (Laub 1979 Ex. 2): eigenvalue -0.5 is uncontrollable, 1 is controllable.
    let text = BASE
        .replace("A = [[0.0, 1.0], [0.0, 0.0]]", "A = [[4, 3], [-4.5, -3.5]]")
        .replace("B = [[1.0], [1.0]]", "B = [[1], [-1]]");
    let p = ok(&text);
    match p.controllability() {
        Controllability::StabilizableOnly {
            uncontrollable_eigenvalues,
        } => {
            assert_eq!(uncontrollable_eigenvalues.len(), 1);
            let (re, im) = uncontrollable_eigenvalues[0];
            assert!((re + 0.5).abs() < 1e-12 && im == 0.0, "{re} {im}");
        }
        other => panic!("expected StabilizableOnly, got {other:?}"),
    }
    assert!(!p.is_controllable());
}

#[test]
fn with_sensors_keeps_the_chosen_rows() {
    let admire = Problem::load(&manifest("examples/admire.toml")).unwrap();
    let sub = admire.with_sensors(&[2, 0]).unwrap();
    assert_eq!(sub.p(), 2);
    assert_eq!(sub.c.row(0), admire.c.row(2));
    assert_eq!(sub.c.row(1), admire.c.row(0));
    assert_eq!(sub.a, admire.a);
    assert!(matches!(
        admire.with_sensors(&[3]),
        Err(ModelError::SensorIndex { index: 3, p: 3, .. })
    ));
    assert!(matches!(
        admire.with_sensors(&[]),
        Err(ModelError::InvalidValue { .. })
    ));
}

#[test]
fn problem_new_validates_like_a_file() {
    let a = rows(&[&[0.0, 1.0], &[0.0, 0.0]]);
    let b = rows(&[&[1.0], &[1.0]]);
    let c = rows(&[&[1.0, 0.0]]);
    let q = Mat::identity(2, 2) * 0.2;
    let r = Mat::identity(1, 1);
    let v = Mat::identity(2, 2);
    let p = Problem::new(
        Some("mem".into()),
        a.clone(),
        b.clone(),
        c.clone(),
        q.clone(),
        r.clone(),
        v.clone(),
        DesignDefaults::default(),
    )
    .unwrap();
    assert_eq!(p.origin, MEMORY_ORIGIN);
    assert!(p.to_toml_string().contains("name = \"mem\""));
    let file = ok(BASE);
    assert_eq!(
        (p.a, p.b, p.c, p.q, p.r, p.v),
        (file.a, file.b, file.c, file.q, file.r, file.v)
    );

    let mut bad_q = q.clone();
    bad_q[(0, 1)] = 0.3;
    let e = Problem::new(
        None,
        a.clone(),
        b.clone(),
        c.clone(),
        bad_q,
        r.clone(),
        v.clone(),
        DesignDefaults::default(),
    )
    .unwrap_err();
    assert!(
        matches!(e, ModelError::NotSymmetric { row: 1, col: 2, .. }),
        "{e}"
    );
    assert!(
        e.to_string()
            .starts_with("<memory>: weights.Q: not symmetric"),
        "{e}"
    );

    let e = Problem::new(
        None,
        a.clone(),
        b.clone(),
        c.clone(),
        q.clone(),
        r.clone(),
        v.clone(),
        DesignDefaults {
            lambda: Some(0.0),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(matches!(e, ModelError::NotPositive { .. }), "{e}");
    assert_eq!(e.key(), Some("design.lambda"));

    let p = ok(BASE);
    let e = p
        .with_simulation(SimulationDefaults {
            x0: Some(vec![1.0]),
            ..Default::default()
        })
        .unwrap_err();
    assert!(matches!(e, ModelError::Dimension { .. }), "{e}");
    let q = p
        .with_simulation(SimulationDefaults {
            seed: Some(3),
            ..Default::default()
        })
        .unwrap();
    assert_eq!(q.simulation.seed, Some(3));
}

// ---------------------------------------------------------------------------------------------
// One test per validation rule.

#[test]
fn unreadable_file() {
    let e = Problem::load(Path::new("/nonexistent/dir/problem.toml")).unwrap_err();
    assert!(matches!(e, ModelError::Io { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.starts_with("/nonexistent/dir/problem.toml: cannot read"),
        "{msg}"
    );
}

#[test]
fn syntax_error_has_line_and_column() {
    let text = edit(
        "A = [[0.0, 1.0], [0.0, 0.0]]",
        "A = [[0.0, 1.0], [0.0 0.0]]",
    );
    let e = err(&text);
    match &e {
        ModelError::Syntax { line, column, .. } => {
            // BASE starts with a newline: the A line is line 4; the error is at or after the
            // offending "0.0 0.0" (column 19) on that line.
            assert_eq!(*line, 4, "{e}");
            assert!(*column >= 19, "{e}");
        }
        other => panic!("expected a syntax error, got {other}"),
    }
    assert!(e.to_string().starts_with("t.toml:4:"), "{e}");
    // A duplicate key is a syntax error too.
    let e = err(&edit("R = 1.0", "R = 1.0\nR = 2.0"));
    assert!(matches!(e, ModelError::Syntax { line: 11, .. }), "{e}");
}

#[test]
fn unknown_keys_in_every_table() {
    for (old, new, key) in [
        ("name = \"t\"", "name = \"t\"\nfoo = 1", "foo"),
        (
            "B = [[1.0], [1.0]]",
            "B = [[1.0], [1.0]]\nD = [[0.0]]",
            "plant.D",
        ),
        (
            "C = [[1.0, 0.0]]",
            "C = [[1.0, 0.0]]\nnoise = 0.1",
            "adversary.noise",
        ),
        ("V = 1.0", "V = 1.0\nS = 1.0", "weights.S"),
        ("lambda = 0.01", "lamda = 0.01", "design.lamda"),
        (
            "delta = 1e-3",
            "delta = 1e-3\n[simulation]\nx_0 = [1, 2]",
            "simulation.x_0",
        ),
        ("delta = 1e-3", "delta = 1e-3\n[extra]\nx = 1", "extra"),
    ] {
        let e = err(&edit(old, new));
        assert!(
            matches!(&e, ModelError::UnknownKey { key: k, .. } if k == key),
            "{e}"
        );
        assert_msg(&e, key, "unknown key");
    }
    // Hints: case slips and keys in the wrong table.
    let e = err(&edit("Q = 0.2", "q = 0.2"));
    assert_msg(&e, "weights.q", "did you mean `Q`");
    let e = err(&edit("name = \"t\"", "name = \"t\"\nlambda = 0.5"));
    assert_msg(&e, "lambda", "belongs in the [design] table");
}

#[test]
fn missing_required_keys() {
    for (old, key) in [
        ("A = [[0.0, 1.0], [0.0, 0.0]]\n", "plant.A"),
        ("B = [[1.0], [1.0]]\n", "plant.B"),
        ("C = [[1.0, 0.0]]\n", "adversary.C"),
        ("Q = 0.2\n", "weights.Q"),
        ("R = 1.0\n", "weights.R"),
        ("V = 1.0\n", "weights.V"),
    ] {
        let e = err(&edit(old, ""));
        assert!(
            matches!(&e, ModelError::MissingKey { key: k, .. } if k == key),
            "{e}"
        );
        assert_msg(&e, key, "missing required key");
    }
    let e = err(&edit("[weights]\nQ = 0.2\nR = 1.0\nV = 1.0\n", ""));
    assert!(
        matches!(&e, ModelError::MissingKey { key, .. } if key == "weights"),
        "{e}"
    );
    let e = err("");
    assert!(
        matches!(&e, ModelError::MissingKey { key, .. } if key == "plant"),
        "{e}"
    );
    // The adversary's alternative is mentioned.
    let e = err(&edit("C = [[1.0, 0.0]]\n", ""));
    assert_msg(&e, "adversary.C", "states");
}

#[test]
fn c_and_states_are_exclusive() {
    let e = err(&edit("C = [[1.0, 0.0]]", "C = [[1.0, 0.0]]\nstates = [1]"));
    assert!(matches!(e, ModelError::Conflict { .. }), "{e}");
    assert_msg(&e, "adversary", "exactly one of `C` and `states`");
}

#[test]
fn ragged_matrix_names_the_row() {
    let e = err(&edit(
        "A = [[0.0, 1.0], [0.0, 0.0]]",
        "A = [[0.0, 1.0], [0.0, 0.0, 5.0]]",
    ));
    assert!(
        matches!(
            e,
            ModelError::Ragged {
                row: 2,
                len: 3,
                expected: 2,
                ..
            }
        ),
        "{e}"
    );
    assert_msg(&e, "plant.A", "row 2 has 3 entries but row 1 has 2");
}

#[test]
fn empty_matrices() {
    for (old, new, key) in [
        ("A = [[0.0, 1.0], [0.0, 0.0]]", "A = []", "plant.A"),
        ("A = [[0.0, 1.0], [0.0, 0.0]]", "A = [[]]", "plant.A"),
        ("B = [[1.0], [1.0]]", "B = [[], []]", "plant.B"),
        ("C = [[1.0, 0.0]]", "C = []", "adversary.C"),
        ("C = [[1.0, 0.0]]", "states = []", "adversary.states"),
        ("Q = 0.2", "Q = []", "weights.Q"),
    ] {
        let e = err(&edit(old, new));
        assert!(
            matches!(&e, ModelError::Empty { key: k, .. } if k == key),
            "{e}"
        );
        assert_msg(&e, key, "empty");
    }
}

#[test]
fn non_numeric_entries_and_wrong_types() {
    let e = err(&edit("C = [[1.0, 0.0]]", "C = [[1.0, \"x\"]]"));
    assert!(
        matches!(e, ModelError::NonNumeric { row: 1, col: 2, .. }),
        "{e}"
    );
    assert_msg(&e, "adversary.C", "entry (1,2) is not a number");
    let e = err(&edit("Q = 0.2", "Q = [1.0, true]"));
    assert!(
        matches!(e, ModelError::NonNumeric { row: 1, col: 2, .. }),
        "{e}"
    );
    for (old, new, key) in [
        ("A = [[0.0, 1.0], [0.0, 0.0]]", "A = \"I\"", "plant.A"),
        ("A = [[0.0, 1.0], [0.0, 0.0]]", "A = [0.0, 1.0]", "plant.A"),
        ("B = [[1.0], [1.0]]", "B = [[1.0], 1.0]", "plant.B"),
        ("R = 1.0", "R = \"one\"", "weights.R"),
        ("lambda = 0.01", "lambda = \"small\"", "design.lambda"),
        ("name = \"t\"", "name = 3", "name"),
        ("C = [[1.0, 0.0]]", "states = [1.0]", "adversary.states"),
    ] {
        let e = err(&edit(old, new));
        assert!(
            matches!(&e, ModelError::WrongType { key: k, .. } if k == key),
            "{e}"
        );
        assert_msg(&e, key, "expected");
    }
    let e = err("plant = 3\n");
    assert!(
        matches!(&e, ModelError::WrongType { key, .. } if key == "plant"),
        "{e}"
    );
    assert_msg(&e, "plant", "expected a table");
}

#[test]
fn dimension_mismatches_say_expected_and_got() {
    for (old, new, key, expected, got) in [
        (
            "A = [[0.0, 1.0], [0.0, 0.0]]",
            "A = [[0, 1, 0], [0, 0, 1]]",
            "plant.A",
            "square",
            "2 x 3",
        ),
        (
            "B = [[1.0], [1.0]]",
            "B = [[1], [1], [1]]",
            "plant.B",
            "expected 2 rows",
            "3 x 1",
        ),
        (
            "C = [[1.0, 0.0]]",
            "C = [[1, 0, 0]]",
            "adversary.C",
            "expected 2 columns",
            "1 x 3",
        ),
        (
            "Q = 0.2",
            "Q = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]",
            "weights.Q",
            "expected 2 x 2",
            "3 x 3",
        ),
        (
            "R = 1.0",
            "R = [[1, 0], [0, 1]]",
            "weights.R",
            "expected 1 x 1",
            "2 x 2",
        ),
        (
            "V = 1.0",
            "V = [[1.0]]",
            "weights.V",
            "expected 2 x 2",
            "1 x 1",
        ),
        (
            "V = 1.0",
            "V = [1, 2, 3]",
            "weights.V",
            "expected 2 diagonal entries",
            "got 3",
        ),
    ] {
        let e = err(&edit(old, new));
        assert!(
            matches!(&e, ModelError::Dimension { key: k, .. } if k == key),
            "{e}"
        );
        assert_msg(&e, key, expected);
        assert_msg(&e, key, got);
    }
}

#[test]
fn nan_and_inf_are_reported_with_position() {
    for (old, new, key, row, col) in [
        (
            "A = [[0.0, 1.0], [0.0, 0.0]]",
            "A = [[0.0, 1.0], [nan, 0.0]]",
            "plant.A",
            2,
            1,
        ),
        ("B = [[1.0], [1.0]]", "B = [[1.0], [-inf]]", "plant.B", 2, 1),
        ("C = [[1.0, 0.0]]", "C = [[1.0, inf]]", "adversary.C", 1, 2),
        ("Q = 0.2", "Q = nan", "weights.Q", 1, 1),
        ("R = 1.0", "R = [[inf]]", "weights.R", 1, 1),
        ("V = 1.0", "V = [1.0, +inf]", "weights.V", 2, 2),
    ] {
        let e = err(&edit(old, new));
        match &e {
            ModelError::NonFinite {
                key: k,
                row: r,
                col: c,
                ..
            } => assert_eq!((k.as_str(), *r, *c), (key, row, col), "{e}"),
            other => panic!("expected NonFinite for {key}, got {other}"),
        }
        assert_msg(&e, key, &format!("entry ({row},{col})"));
        assert_msg(&e, key, "not finite");
    }
}

#[test]
fn non_symmetric_weights() {
    let e = err(&edit("Q = 0.2", "Q = [[1.0, 0.3], [0.1, 1.0]]"));
    assert_eq!(
        e.to_string(),
        "t.toml: weights.Q: not symmetric: entry (1,2) = 0.3 but (2,1) = 0.1"
    );
    let e = err(&edit("V = 1.0", "V = [[2.0, 0.0], [1e-6, 2.0]]"));
    assert!(
        matches!(e, ModelError::NotSymmetric { row: 1, col: 2, .. }),
        "{e}"
    );
    assert_msg(&e, "weights.V", "not symmetric");
    let two_inputs = edit("B = [[1.0], [1.0]]", "B = [[1.0, 0.0], [1.0, 1.0]]");
    let e = err(&two_inputs.replace("R = 1.0", "R = [[1.0, 0.2], [0.0, 1.0]]"));
    assert_msg(
        &e,
        "weights.R",
        "not symmetric: entry (1,2) = 0.2 but (2,1) = 0.0",
    );
}

#[test]
fn q_must_be_psd() {
    let e = err(&edit("Q = 0.2", "Q = [1.0, -0.5]"));
    match &e {
        ModelError::NotPsd { min_eig, .. } => assert_eq!(*min_eig, -0.5),
        other => panic!("expected NotPsd, got {other}"),
    }
    assert_msg(&e, "weights.Q", "not positive semidefinite");
    // An eigenvalue of -1e-8 on a unit-scale Q is beyond rounding: rejected.
    let e = err(&edit("Q = 0.2", "Q = [[1.0, 1.0], [1.0, 0.99999998]]"));
    assert!(matches!(e, ModelError::NotPsd { .. }), "{e}");
    // Q = 0 is PSD (no state weight): accepted.
    assert_eq!(ok(&edit("Q = 0.2", "Q = 0")).q, Mat::zeros(2, 2));
}

#[test]
fn r_and_v_must_be_pd() {
    for (old, new, key) in [
        ("R = 1.0", "R = 0", "weights.R"),
        ("R = 1.0", "R = -1", "weights.R"),
        ("V = 1.0", "V = [1, 0]", "weights.V"),
        ("V = 1.0", "V = [[1, 1], [1, 1]]", "weights.V"),
        ("V = 1.0", "V = [1, 1e-15]", "weights.V"),
    ] {
        let e = err(&edit(old, new));
        assert!(
            matches!(&e, ModelError::NotPd { key: k, .. } if k == key),
            "{new}: {e}"
        );
        assert_msg(&e, key, "not positive definite");
    }
    // Badly scaled but definite: accepted.
    assert_eq!(ok(&edit("V = 1.0", "V = [1, 1e-12]")).v[(1, 1)], 1e-12);
}

#[test]
fn unstabilizable_plant_names_the_eigenvalue() {
    // Unstable mode 1 untouched by B (CAREX 2.1 at eps = 0).
    let e = err(&edit(
        "A = [[0.0, 1.0], [0.0, 0.0]]\nB = [[1.0], [1.0]]",
        "A = [[1.0, 0.0], [0.0, -2.0]]\nB = [[0.0], [1.0]]",
    ));
    match &e {
        ModelError::NotStabilizable { eigenvalue, .. } => {
            assert!((eigenvalue.0 - 1.0).abs() < 1e-12 && eigenvalue.1 == 0.0)
        }
        other => panic!("expected NotStabilizable, got {other}"),
    }
    assert_msg(&e, "plant", "not stabilizable: eigenvalue 1 of A");
    // A marginal (zero) uncontrollable eigenvalue: the double integrator driven only in x1.
    let e = err(&edit("B = [[1.0], [1.0]]", "B = [[1.0], [0.0]]"));
    assert!(
        matches!(e, ModelError::NotStabilizable { eigenvalue: (re, _), .. } if re.abs() < 1e-12),
        "{e}"
    );
    // An uncontrollable oscillator (eigenvalues +-i).
    let e = err(&edit(
        "A = [[0.0, 1.0], [0.0, 0.0]]\nB = [[1.0], [1.0]]",
        "A = [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]\nB = [[0.0], [0.0], [1.0]]",
    )
    .replace("C = [[1.0, 0.0]]", "states = [1]"));
    assert_msg(&e, "plant", "eigenvalue 0");
    assert!(e.to_string().contains("1i"), "{e}");
}

#[test]
fn design_parameters_must_be_positive_and_finite() {
    for (old, new, key) in [
        ("lambda = 0.01", "lambda = -0.01", "design.lambda"),
        ("lambda = 0.01", "lambda = 0", "design.lambda"),
        ("epsilon = 1e-4", "epsilon = 0.0", "design.epsilon"),
        ("epsilon = 1e-4", "epsilon = nan", "design.epsilon"),
        ("delta = 1e-3", "delta = inf", "design.delta"),
        ("delta = 1e-3", "delta = -1", "design.delta"),
    ] {
        let e = err(&edit(old, new));
        assert!(
            matches!(&e, ModelError::NotPositive { key: k, .. } if k == key),
            "{e}"
        );
        assert_msg(&e, key, "must be positive and finite");
    }
    let e = err(&edit("delta = 1e-3", "delta = 1e-3\nmax_iterations = 0"));
    assert!(matches!(e, ModelError::InvalidValue { .. }), "{e}");
    assert_msg(&e, "design.max_iterations", "at least 1");
}

#[test]
fn state_indices_must_be_in_range() {
    for (states, index) in [("[0]", 0), ("[1, 3]", 3), ("[-1]", -1)] {
        let e = err(&edit("C = [[1.0, 0.0]]", &format!("states = {states}")));
        assert!(
            matches!(e, ModelError::StateIndex { index: i, n: 2, .. } if i == index),
            "{e}"
        );
        assert_msg(&e, "adversary.states", "out of range 1..=2");
    }
    let e = err(&edit("C = [[1.0, 0.0]]", "states = [2, 2]"));
    assert_msg(&e, "adversary.states", "listed twice");
}

#[test]
fn simulation_settings_are_checked() {
    let sim = |body: &str| format!("{BASE}[simulation]\n{body}\n");
    let e = err(&sim("x0 = [1, 2, 3]"));
    assert!(matches!(e, ModelError::Dimension { .. }), "{e}");
    assert_msg(&e, "simulation.x0", "expected 2 entries");
    let e = err(&sim("observer_poles = [-1, 0.5]"));
    assert_msg(&e, "simulation.observer_poles", "pole 2 = 0.5");
    let e = err(&sim("x0 = [1, nan]"));
    assert!(matches!(e, ModelError::NonFinite { col: 2, .. }), "{e}");
    let e = err(&sim("t_end = 0"));
    assert_msg(&e, "simulation.t_end", "must be positive");
    let e = err(&sim("seed = -3"));
    assert_msg(&e, "simulation.seed", "non-negative");
}
