//! `floodsph bench suite`: a tiny case end to end (generated scenario, subprocess run, metric,
//! table and plot written). No timing is asserted.

use std::process::{Command, Output};

/// Run `floodsph` and return its output, failing the test with its stderr if it failed.
fn succeeded(command: &mut Command) -> Output {
    let output = command.output().unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

#[test]
fn quick_stoker_writes_a_table_with_a_finite_error_and_a_plot() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("docs");
    let work = dir.path().join("work");
    succeeded(
        Command::new(env!("CARGO_BIN_EXE_floodsph"))
            .args(["bench", "suite", "--quick", "--only", "stoker_1d", "--out"])
            .arg(&out)
            .arg("--work")
            .arg(&work),
    );
    let md = std::fs::read_to_string(out.join("speed-vs-error.md")).unwrap();
    // The per-run rows of the case: the error is the last column.
    let errors: Vec<f64> = md
        .lines()
        .filter(|l| l.starts_with("| current |"))
        .map(|l| {
            let cells: Vec<&str> = l.trim_matches('|').split('|').map(str::trim).collect();
            cells.last().unwrap().parse::<f64>().unwrap()
        })
        .collect();
    assert_eq!(errors.len(), 3, "{md}");
    // L1 / h_l of a wet dam break at a few hundred particles: small but not zero.
    assert!(
        errors
            .iter()
            .all(|e| e.is_finite() && *e > 0.0 && *e < 0.05),
        "{errors:?}"
    );
    assert!(md.contains("Observed order"), "{md}");
    let svg = std::fs::read_to_string(out.join("speed-vs-error/stoker_1d.svg")).unwrap();
    assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(200)]);
}

/// A part of the suite without `--out` writes to its work folder, not over docs/ (run from a
/// folder with a docs/speed-vs-error.md, which must come out untouched).
#[test]
fn a_part_of_the_suite_leaves_docs_alone() {
    let dir = tempfile::tempdir().unwrap();
    let docs = dir.path().join("docs");
    std::fs::create_dir_all(&docs).unwrap();
    std::fs::write(docs.join("speed-vs-error.md"), "the whole suite\n").unwrap();
    let work = dir.path().join("work");
    let output = succeeded(
        Command::new(env!("CARGO_BIN_EXE_floodsph"))
            .current_dir(dir.path())
            .args(["bench", "suite", "--quick", "--only", "ritter_1d", "--work"])
            .arg(&work),
    );
    assert_eq!(
        std::fs::read_to_string(docs.join("speed-vs-error.md")).unwrap(),
        "the whole suite\n"
    );
    assert!(!docs.join("speed-vs-error").exists());
    let md = std::fs::read_to_string(work.join("speed-vs-error.md")).unwrap();
    assert!(
        md.contains("## ritter_1d") && !md.contains("## stoker_1d"),
        "{md}"
    );
    assert!(String::from_utf8_lossy(&output.stderr).contains("speed-vs-error.md"));
}

#[test]
fn an_unknown_case_is_refused_with_the_names() {
    let out = Command::new(env!("CARGO_BIN_EXE_floodsph"))
        .args(["bench", "suite", "--only", "nope"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("nope") && err.contains("ritter_1d"), "{err}");
}

#[test]
fn the_throughput_sweep_keeps_its_flags() {
    let out = succeeded(Command::new(env!("CARGO_BIN_EXE_floodsph")).args([
        "bench",
        "--particles",
        "400",
        "--threads",
        "1",
        "--steps",
        "2",
        "--repeats",
        "1",
    ]));
    assert!(String::from_utf8_lossy(&out.stdout).contains("| 1 | 400 | 2 |"));
}
