//! Negative numbers as flag values: `--flag -1` is the flag's value, exactly as `--flag=-1`, for
//! every value-taking flag of every command (issue 19), so a negative number reaches the flag's
//! own one-line range check (exit 2) instead of clap's "unexpected argument".

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn advobs(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_advobs"))
        .args(args)
        .output()
        .expect("cannot run the advobs binary")
}

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples")
        .join(name)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The subcommands, read from `advobs --help`.
fn subcommands() -> Vec<String> {
    let help = String::from_utf8_lossy(&advobs(&["--help"]).stdout).into_owned();
    help.lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|c| c != "help")
        .collect()
}

/// The value-taking long flags of a subcommand (`--name <VALUE>` in its `--help`).
fn value_flags(sub: &str) -> Vec<String> {
    let help = String::from_utf8_lossy(&advobs(&[sub, "--help"]).stdout).into_owned();
    help.lines()
        .filter_map(|l| {
            let l = l.trim_start();
            // "-o, --out <OUT>" or "--lambda <LAMBDA>".
            let l = l
                .split_once(", ")
                .filter(|(s, _)| s.len() == 2)
                .map_or(l, |(_, r)| r);
            let (name, tail) = l.strip_prefix("--")?.split_once(' ')?;
            tail.starts_with('<').then(|| format!("--{name}"))
        })
        .collect()
}

/// Whether the subcommand's usage line has a positional problem file.
fn takes_file(sub: &str) -> bool {
    let help = String::from_utf8_lossy(&advobs(&[sub, "--help"]).stdout).into_owned();
    help.lines()
        .find(|l| l.starts_with("Usage:"))
        .is_some_and(|l| l.contains("<FILE>"))
}

#[test]
fn every_value_flag_takes_a_negative_number_as_its_value() {
    let subs = subcommands();
    assert!(subs.len() >= 10, "commands: {subs:?}");
    let mut checked = 0;
    for sub in &subs {
        let flags = value_flags(sub);
        for flag in &flags {
            // A missing problem file: both forms must fail the same way, after clap took -1.
            let joined_flag = format!("{flag}=-1");
            let (mut spaced, mut joined) = (vec![sub.as_str()], vec![sub.as_str()]);
            if takes_file(sub) {
                spaced.push("no-such-file.toml");
                joined.push("no-such-file.toml");
            }
            spaced.extend([flag.as_str(), "-1"]);
            joined.push(&joined_flag);
            if !takes_file(sub) {
                // Nothing would fail before the run starts: end with --help, which clap reaches
                // only when it took -1 as the value (an unexpected argument errors first).
                spaced.push("--help");
                joined.push("--help");
            }
            let (spaced, joined) = (advobs(&spaced), advobs(&joined));
            let (es, ej) = (stderr(&spaced), stderr(&joined));
            assert!(
                !es.contains("unexpected argument"),
                "{sub} {flag} -1 was not taken as the value: {es}"
            );
            assert_eq!(spaced.status.code(), joined.status.code(), "{sub} {flag}");
            assert_eq!(es, ej, "{sub} {flag}: the two forms differ");
            assert!(!es.contains("panicked"), "{sub} {flag}: {es}");
            checked += 1;
        }
    }
    assert!(checked >= 40, "only {checked} flags found");
}

#[test]
fn negative_values_get_the_flags_own_range_error() {
    let file = example("intuitive.toml");
    let file = file.to_str().unwrap();
    for (args, message) in [
        (
            vec!["design", file, "--lambda", "-1"],
            "--lambda must be a positive finite number, got -1",
        ),
        (
            vec!["design", file, "--lambda", "0.1", "--epsilon", "-1e-4"],
            "--epsilon must be a positive finite number",
        ),
        (
            vec!["bounds", file, "--lambda", "-0.5"],
            "--lambda must be a positive finite number",
        ),
    ] {
        let spaced = advobs(&args);
        let mut joined_args: Vec<String> = args[..args.len() - 2]
            .iter()
            .map(|s| s.to_string())
            .collect();
        joined_args.push(format!("{}={}", args[args.len() - 2], args[args.len() - 1]));
        let joined = Command::new(env!("CARGO_BIN_EXE_advobs"))
            .args(&joined_args)
            .output()
            .unwrap();
        assert_eq!(
            spaced.status.code(),
            Some(2),
            "{args:?}: {}",
            stderr(&spaced)
        );
        assert!(
            stderr(&spaced).contains(message),
            "{args:?}: {}",
            stderr(&spaced)
        );
        assert_eq!(stderr(&spaced), stderr(&joined), "{args:?}");
        assert_eq!(stderr(&spaced).lines().count(), 1, "{}", stderr(&spaced));
    }
}
