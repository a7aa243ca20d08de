//! `floodsph validate` and `floodsph run` refuse bad scenarios before any work starts: exit
//! status 2, the JSON path of the offending field on stderr, no output files.

use serde_json::{json, Value};
use std::path::Path;
use std::process::{Command, Output};

/// A valid 2D scenario on a plane 100 m x 50 m.
fn scenario() -> Value {
    json!({
        "version": 1,
        "dimensions": 2,
        "duration_s": 10.0,
        "terrain": { "plane": { "extent": [0, 0, 100, 50], "z0": 1.0, "slope_x": -0.001 } },
        "manning": 0.03,
        "initial_water": [ { "box": [0, 0, 20, 50], "depth": 0.2 } ],
        "boundaries": [
            { "type": "inflow", "segment": [[0, 0], [0, 50]], "discharge": [[0, 0], [5, 2], [10, 0]] },
            { "type": "free", "segment": [[100, 0], [100, 50]] }
        ],
        "gauges": [ { "name": "P1", "x": 50.0, "y": 25.0 }, { "name": "P2", "x": 80.0, "y": 25.0 } ],
        "output": { "interval_s": 1.0 },
        "numerics": { "cfl": 0.4 }
    })
}

fn edited(edit: impl FnOnce(&mut Value)) -> String {
    let mut v = scenario();
    edit(&mut v);
    v.to_string()
}

fn floodsph(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_floodsph"))
        .args(args)
        .output()
        .expect("running floodsph")
}

/// Files in `dir` (none if it does not exist).
fn files_in(dir: &Path) -> Vec<String> {
    match std::fs::read_dir(dir) {
        Ok(entries) => entries
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect(),
        Err(_) => Vec::new(),
    }
}

/// Both subcommands refuse `text` with status 2 and `expected` (the path and the start of the
/// message) on stderr; `run` writes nothing.
#[track_caller]
fn assert_refused(case: &str, text: &str, expected: &str) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("scenario.json");
    std::fs::write(&file, text).unwrap();
    let out = dir.path().join("out");

    let validate = floodsph(&["validate".as_ref(), file.as_os_str()]);
    let stderr = String::from_utf8_lossy(&validate.stderr);
    assert_eq!(
        validate.status.code(),
        Some(2),
        "{case}: validate: {stderr}"
    );
    assert!(
        stderr.contains(expected),
        "{case}: validate: `{stderr}` lacks `{expected}`"
    );

    let run = floodsph(&[
        "run".as_ref(),
        file.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--quiet".as_ref(),
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{case}: run: {stderr}");
    assert!(
        stderr.contains(expected),
        "{case}: run: `{stderr}` lacks `{expected}`"
    );
    assert_eq!(
        files_in(&out),
        Vec::<String>::new(),
        "{case}: run wrote files"
    );
}

#[test]
fn a_valid_scenario_passes_validate() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("ok.json");
    std::fs::write(&file, scenario().to_string()).unwrap();
    let out = floodsph(&["validate".as_ref(), file.as_os_str()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("valid (2D, 10 s)"), "{stdout}");
}

#[test]
fn invalid_json() {
    assert_refused(
        "truncated",
        r#"{ "version": 1, "dimensions": 2,"#,
        "invalid JSON: EOF while parsing",
    );
    assert_refused(
        "trailing comma",
        &scenario().to_string().replace("}]", "},]"),
        "invalid JSON: ",
    );
}

#[test]
fn missing_field() {
    let text = edited(|v| {
        v.as_object_mut().unwrap().remove("duration_s");
    });
    assert_refused("duration_s", &text, "missing field `duration_s`");
    let text = edited(|v| {
        v["boundaries"][0]
            .as_object_mut()
            .unwrap()
            .remove("discharge");
    });
    assert_refused(
        "discharge",
        &text,
        "boundaries[0]: missing field `discharge`",
    );
}

#[test]
fn unknown_field() {
    assert_refused(
        "output.colour",
        &edited(|v| v["output"]["colour"] = json!("blue")),
        "output.colour: unknown field `colour`",
    );
    assert_refused(
        "gauge field",
        &edited(|v| v["gauges"][1]["z"] = json!(1)),
        "gauges[1].z: unknown field `z`",
    );
}

#[test]
fn wrong_type() {
    assert_refused(
        "duration",
        &edited(|v| v["duration_s"] = json!("ten")),
        "duration_s: invalid type: string \"ten\", expected f64",
    );
    assert_refused(
        "manning",
        &edited(|v| v["manning"] = json!(true)),
        "manning: invalid type: boolean `true`, expected Manning's n",
    );
}

#[test]
fn negative_value() {
    assert_refused(
        "manning",
        &edited(|v| v["manning"] = json!(-0.03)),
        "manning: must be >= 0, found -0.03",
    );
    assert_refused(
        "depth",
        &edited(|v| v["initial_water"][0]["depth"] = json!(-1)),
        "initial_water[0].depth: must be >= 0",
    );
    assert_refused(
        "discharge",
        &edited(|v| v["boundaries"][0]["discharge"][1][1] = json!(-2)),
        "boundaries[0].discharge[1]: discharge must be >= 0",
    );
}

#[test]
fn nan_ish_value() {
    let text = scenario()
        .to_string()
        .replace("\"duration_s\":10.0", "\"duration_s\":1e999");
    assert!(text.contains("1e999"));
    assert_refused("1e999", &text, "duration_s: number out of range");
    assert_refused(
        "string",
        &edited(|v| v["numerics"]["cfl"] = json!("NaN")),
        "numerics.cfl: invalid type: string \"NaN\"",
    );
}

#[test]
fn grid_length_mismatch() {
    let text = edited(|v| {
        v["terrain"] = json!({ "grid": { "x0": 0, "y0": 0, "cell_size": 50, "ncols": 2, "nrows": 1, "z": [1, 1, 1] } });
    });
    assert_refused(
        "inline grid",
        &text,
        "terrain.grid.z: expected ncols x nrows = 2 x 1 values, found 3",
    );
    let short_row = "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 50\n1\n";
    let text = edited(|v| v["terrain"] = json!({ "ascii_grid": short_row }));
    assert_refused(
        "ascii grid",
        &text,
        "terrain.ascii_grid: row 1 (line 6) has 1 values, expected 2",
    );
}

#[test]
fn segment_outside_the_domain() {
    let text = edited(|v| v["boundaries"][1]["segment"] = json!([[100, 0], [100, 60]]));
    assert_refused(
        "off the edge",
        &text,
        "boundaries[1].segment[1]: end (100, 60) is not on the domain's edge",
    );
    let text = edited(|v| v["boundaries"][1]["segment"] = json!([[0, 0], [100, 50]]));
    assert_refused(
        "across",
        &text,
        "boundaries[1].segment: the segment from (0, 0) to (100, 50) crosses the domain's interior",
    );
}

#[test]
fn non_increasing_series() {
    let text = edited(|v| v["boundaries"][0]["discharge"][2][0] = json!(5));
    assert_refused(
        "discharge",
        &text,
        "boundaries[0].discharge[2]: time must increase",
    );
}

#[test]
fn duplicate_gauge_names() {
    let text = edited(|v| v["gauges"][1]["name"] = json!("P1"));
    assert_refused(
        "P1 twice",
        &text,
        "gauges[1].name: gauge name `P1` is already used by gauges[0]",
    );
}

#[test]
fn gauge_outside_the_domain() {
    let text = edited(|v| v["gauges"][1]["x"] = json!(150.0));
    assert_refused(
        "P2 east",
        &text,
        "gauges[1]: gauge P2 at (150, 25) is outside the domain",
    );
}

#[test]
fn unreadable_grid_file() {
    let text = edited(|v| v["terrain"] = json!({ "ascii_grid_file": "missing.asc" }));
    assert_refused(
        "missing file",
        &text,
        "terrain.ascii_grid_file: cannot read",
    );
}
