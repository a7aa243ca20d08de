//! Every rule of `parse`, `validate` and `prepare`, each asserting the exact JSON path and a key
//! part of the message.

use crate::*;
use serde_json::{json, Value};

/// A valid 2D scenario on a plane 100 m x 50 m.
fn plane_2d() -> Value {
    json!({
        "version": 1,
        "name": "plane",
        "dimensions": 2,
        "duration_s": 100.0,
        "terrain": { "plane": { "extent": [0, 0, 100, 50], "z0": 10.0, "slope_x": -0.001 } },
        "manning": 0.03,
        "initial_water": [ { "box": [-10, -10, 20, 60], "depth": 0.5 },
                           { "polygon": [[50, 10], [60, 10], [55, 20]], "level": 10.2,
                             "velocity": [0.1, 0.0] } ],
        "boundaries": [
            { "type": "inflow", "segment": [[0, 0], [0, 50]],
              "discharge": [[0, 0], [10, 5], [20, 0]], "velocity_m_s": 0.5 },
            { "type": "outflow", "segment": [[0, 50], [30, 50]], "discharge": [[0, 1]] },
            { "type": "level", "segment": [[100, 10], [100, 40]], "level": [[0, 10], [50, 10.5]] },
            { "type": "free", "segment": [[30, 0], [60, 0]] }
        ],
        "gauges": [ { "name": "P1", "x": 50, "y": 25 },
                    { "name": "XS1", "segment": [[70, 0], [70, 50]] } ],
        "output": { "interval_s": 5.0, "wet_depth_m": 0.01, "extent_cell_size_m": 2.0 },
        "numerics": { "particle_spacing_m": 1.0, "cfl": 0.4, "smoothing_ratio": 1.2,
                      "min_friction_depth_m": 0.05, "stabilization": "artificial_viscosity",
                      "kernel": "wendland_c2" }
    })
}

/// A valid 1D scenario on a 100 m channel.
fn channel_1d() -> Value {
    json!({
        "version": 1,
        "dimensions": 1,
        "duration_s": 60.0,
        "terrain": { "profile": { "x": [0, 50, 100], "z": [1.0, 0.5, 0.0] } },
        "channel": { "width_m": 2.0 },
        "manning": 0.01,
        "initial_water": [ { "box": [40, 200], "depth": 0.2, "velocity": [0.3] } ],
        "boundaries": [
            { "type": "inflow", "x": 0, "discharge": [[0, 1]] },
            { "type": "free", "x": 100 }
        ],
        "gauges": [ { "name": "G1", "x": 25 } ]
    })
}

/// A valid 2D scenario on a 4 x 3 grid of 10 m cells (x 0..40, y 0..30) whose north-east cell
/// is null.
fn grid_2d() -> Value {
    json!({
        "version": 1,
        "dimensions": 2,
        "duration_s": 10.0,
        "terrain": { "grid": { "x0": 0, "y0": 0, "cell_size": 10, "ncols": 4, "nrows": 3,
                               "z": [1, 1, 1, null,
                                     1, 1, 1, 1,
                                     1, 1, 1, 1] } },
        "manning": 0.02,
        "boundaries": [
            // The west edge of the grid.
            { "type": "inflow", "segment": [[0, 0], [0, 30]], "discharge": [[0, 1]] },
            // Between the null cell (x 30..40, y 20..30) and the cell south of it.
            { "type": "free", "segment": [[30, 20], [40, 20]] }
        ],
        "gauges": [ { "name": "P1", "x": 35, "y": 15 } ]
    })
}

const SMALL_ASC: &str =
    "ncols 4\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 10\nNODATA_value -9999\n1 1 1 -9999\n1 1 1 1\n1 1 1 1\n";

fn set(v: &mut Value, pointer: &str, value: Value) {
    *v.pointer_mut(pointer)
        .unwrap_or_else(|| panic!("no {pointer} in the base scenario")) = value;
}

fn remove(v: &mut Value, pointer: &str) {
    let (parent, key) = pointer.rsplit_once('/').unwrap();
    let parent = v.pointer_mut(parent).unwrap();
    match parent {
        Value::Object(m) => {
            m.remove(key).unwrap();
        }
        Value::Array(a) => {
            a.remove(key.parse().unwrap());
        }
        _ => panic!("{pointer}"),
    }
}

fn with(mut v: Value, edits: &[(&str, Value)]) -> Value {
    for (pointer, value) in edits {
        set(&mut v, pointer, value.clone());
    }
    v
}

/// Remove the field at `pointer`.
fn without(v: Value, pointer: &str) -> Value {
    let mut v = v;
    remove(&mut v, pointer);
    v
}

fn load(text: &str) -> Result<Prepared, ScenarioError> {
    let s = parse(text)?;
    prepare(&s, FileAccess::Denied)
}

#[track_caller]
fn assert_refused(v: &Value, path: &str, message_part: &str) {
    match load(&v.to_string()) {
        Ok(_) => panic!("accepted, expected `{path}: ...{message_part}...`"),
        Err(e) => {
            assert_eq!(e.kind, ErrorKind::Invalid, "{e}");
            assert_eq!(e.path, path, "{e}");
            assert!(
                e.message.contains(message_part),
                "`{}` does not contain `{message_part}`",
                e.message
            );
        }
    }
}

#[test]
fn the_base_scenarios_are_valid() {
    for v in [plane_2d(), channel_1d(), grid_2d()] {
        let p = load(&v.to_string()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(p.scenario, serde_json::from_value::<Scenario>(v).unwrap());
    }
    let p = load(&channel_1d().to_string()).unwrap();
    assert_eq!(p.channel_width_m, 2.0);
    assert_eq!(p.output_interval_s, 0.6, "default: duration / 100");
    assert_eq!(p.bed.extent(), (0.0, 0.0, 100.0, 0.0));
    assert_eq!(p.bed.elevation(75.0, 3.0), Some(0.25));
    let p = load(&plane_2d().to_string()).unwrap();
    assert_eq!(p.output_interval_s, 5.0);
    assert_eq!(p.channel_width_m, 1.0);
    assert_eq!(p.manning, ManningField::Uniform(0.03));
    assert_eq!(p.scenario.numerics.kernel(), KernelShape::WendlandC2);
    assert_eq!(
        load(&channel_1d().to_string())
            .unwrap()
            .scenario
            .numerics
            .kernel(),
        KernelShape::CubicSpline,
        "default"
    );
    assert_eq!(p.bed.elevation(10.0, 5.0), Some(10.0 - 0.01));
    assert_eq!(p.bed.elevation(101.0, 5.0), None);
    assert!(matches!(
        &p.scenario.boundaries[0],
        Boundary::Inflow { velocity_m_s: Some(ValueOrSeries::Constant(v)), .. } if *v == 0.5
    ));
}

#[test]
fn a_scenario_round_trips_through_serialization() {
    let s = parse(&plane_2d().to_string()).unwrap();
    let again = parse(&serde_json::to_string(&s).unwrap()).unwrap();
    assert_eq!(s, again);
    let g = parse(&grid_2d().to_string()).unwrap();
    assert_eq!(g, parse(&serde_json::to_string(&g).unwrap()).unwrap());
}

// ---- parse: syntax and types ------------------------------------------------------------------

#[test]
fn not_json_is_a_syntax_error() {
    for text in [
        "",
        "{",
        "{\"version\": 1,}",
        "[1, 2",
        "{\"version\": 1} trailing",
        "nope",
    ] {
        let e = parse(text).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Syntax, "{text}: {e}");
        assert!(e.message.starts_with("invalid JSON: "), "{e}");
    }
    // A syntax error deep inside keeps the path it was found at.
    let text = plane_2d()
        .to_string()
        .replace("\"z0\":10.0", "\"z0\":10.0.0");
    let e = parse(&text).unwrap_err();
    assert_eq!(e.kind, ErrorKind::Syntax);
    assert_eq!(e.path, "terrain.plane", "{e}");
}

#[test]
fn missing_fields() {
    assert_refused(
        &without(plane_2d(), "/duration_s"),
        "",
        "missing field `duration_s`",
    );
    assert_refused(
        &without(plane_2d(), "/terrain/plane/z0"),
        "terrain.plane",
        "missing field `z0`",
    );
    assert_refused(
        &without(plane_2d(), "/boundaries/0/discharge"),
        "boundaries[0]",
        "missing field `discharge`",
    );
    assert_refused(
        &without(plane_2d(), "/boundaries/2/level"),
        "boundaries[2]",
        "missing field `level`",
    );
    assert_refused(
        &without(plane_2d(), "/boundaries/0/type"),
        "boundaries[0]",
        "missing field `type`",
    );
    assert_refused(
        &without(plane_2d(), "/gauges/0/name"),
        "gauges[0]",
        "missing field `name`",
    );
    assert_refused(
        &with(plane_2d(), &[("/terrain", json!({}))]),
        "terrain",
        "terrain needs one of `grid`",
    );
}

#[test]
fn unknown_fields_everywhere() {
    let cases: &[(&str, &str)] = &[
        ("", ""),
        ("/terrain", "terrain."),
        ("/terrain/plane", "terrain.plane."),
        ("/output", "output."),
        ("/numerics", "numerics."),
        ("/initial_water/0", "initial_water[0]."),
        ("/boundaries/3", "boundaries[3]."),
        ("/gauges/1", "gauges[1]."),
    ];
    for (pointer, prefix) in cases {
        let mut v = plane_2d();
        v.pointer_mut(pointer)
            .unwrap()
            .as_object_mut()
            .unwrap()
            .insert("colour".into(), json!(1));
        assert_refused(&v, &format!("{prefix}colour"), "unknown field `colour`");
    }
    let mut v = channel_1d();
    v["channel"]["depth"] = json!(1);
    assert_refused(&v, "channel.depth", "unknown field `depth`");
    let mut v = grid_2d();
    v["terrain"]["grid"]["colour"] = json!(1);
    assert_refused(&v, "terrain.grid.colour", "unknown field `colour`");
    let v = with(
        plane_2d(),
        &[("/manning", json!({ "grid": {}, "shade": 1 }))],
    );
    assert_refused(&v, "manning.grid", "missing field");
    let v = with(plane_2d(), &[("/manning", json!({ "shade": 1 }))]);
    assert_refused(
        &v,
        "manning.shade",
        "unknown field `shade`, expected one of `grid`, `ascii_grid`, `ascii_grid_file`",
    );
    // A field that belongs to another kind of boundary.
    let mut v = plane_2d();
    v["boundaries"][3]["discharge"] = json!([[0, 1]]);
    assert_refused(
        &v,
        "boundaries[3]",
        "unknown field `discharge`: a boundary of type `free` does not take it",
    );
    let mut v = plane_2d();
    v["boundaries"][2]["velocity_m_s"] = json!(1.0);
    assert_refused(&v, "boundaries[2]", "unknown field `velocity_m_s`");
    let mut v = plane_2d();
    v["boundaries"][0]["level"] = json!([[0, 1]]);
    assert_refused(&v, "boundaries[0]", "unknown field `level`");
    // `overfall` is a free edge's alone, and a boolean.
    let mut v = plane_2d();
    v["boundaries"][2]["overfall"] = json!(true);
    assert_refused(
        &v,
        "boundaries[2]",
        "unknown field `overfall`: a boundary of type `level` does not take it",
    );
    let mut v = plane_2d();
    v["boundaries"][3]["overfall"] = json!("yes");
    assert_refused(&v, "boundaries[3].overfall", "expected a boolean");
    let mut v = plane_2d();
    v["boundaries"][3]["overfall"] = json!(true);
    let s: Scenario = serde_json::from_value(v).unwrap();
    assert!(matches!(
        s.boundaries[3],
        Boundary::Free { overfall: true, .. }
    ));
}

#[test]
fn wrong_types_name_what_was_expected() {
    assert_refused(
        &with(plane_2d(), &[("/duration_s", json!("long"))]),
        "duration_s",
        "expected f64",
    );
    assert_refused(
        &with(plane_2d(), &[("/version", json!("1"))]),
        "version",
        "expected u32",
    );
    assert_refused(
        &with(plane_2d(), &[("/dimensions", json!(2.5))]),
        "dimensions",
        "expected u8",
    );
    assert_refused(
        &with(plane_2d(), &[("/manning", json!("n"))]),
        "manning",
        "expected Manning's n: a number, or an object",
    );
    assert_refused(
        &with(plane_2d(), &[("/manning", json!([0.1]))]),
        "manning",
        "expected Manning's n",
    );
    assert_refused(
        &with(plane_2d(), &[("/boundaries/0/velocity_m_s", json!("fast"))]),
        "boundaries[0].velocity_m_s",
        "expected a number or a time series",
    );
    assert_refused(
        &with(
            plane_2d(),
            &[("/boundaries/0/velocity_m_s", json!([[0, 1], [1, "x"]]))],
        ),
        "boundaries[0].velocity_m_s[1][1]",
        "expected f64",
    );
    assert_refused(
        &with(
            plane_2d(),
            &[("/boundaries/0/discharge/1", json!([10, 5, 1]))],
        ),
        "boundaries[0].discharge[1]",
        "too many elements",
    );
    assert_refused(
        &with(
            plane_2d(),
            &[("/boundaries/0/discharge/2/1", json!("zero"))],
        ),
        "boundaries[0].discharge[2][1]",
        "expected f64",
    );
    assert_refused(
        &with(plane_2d(), &[("/boundaries/0/type", json!("inflw"))]),
        "boundaries[0].type",
        "unknown variant `inflw`",
    );
    assert_refused(
        &with(plane_2d(), &[("/gauges/0/x", json!("east"))]),
        "gauges[0].x",
        "expected f64",
    );
    assert_refused(
        &with(plane_2d(), &[("/numerics/stabilization", json!("magic"))]),
        "numerics.stabilization",
        "unknown variant `magic`",
    );
    assert_refused(
        &with(plane_2d(), &[("/numerics/kernel", json!("gaussian"))]),
        "numerics.kernel",
        "unknown variant `gaussian`",
    );
    // Its coefficient is fitted to the cubic spline's lattice at the default ratio.
    for other in [
        ("/numerics/smoothing_ratio", json!(1.5)),
        ("/numerics/kernel", json!("wendland_c2")),
    ] {
        let mut v = with(plane_2d(), &[other]);
        v["numerics"]["lattice_shear_correction"] = json!(true);
        assert_refused(
            &v,
            "numerics.lattice_shear_correction",
            "cubic spline kernel at smoothing_ratio 1.2",
        );
    }
    // Above its range the explicit step breaks; a 1D lattice has no shear to stiffen.
    for c in [0.6, -0.1] {
        let mut v = plane_2d();
        v["numerics"]["lattice_shear_stiffness"] = json!(c);
        assert_refused(
            &v,
            "numerics.lattice_shear_stiffness",
            "must be in [0, 0.5]",
        );
    }
    let mut v = plane_2d();
    v["numerics"]["lattice_shear_stiffness"] = json!(0.5);
    assert!(load(&v.to_string()).is_ok());
    let mut v = channel_1d();
    v["numerics"]["lattice_shear_stiffness"] = json!(0.1);
    assert_refused(
        &v,
        "numerics.lattice_shear_stiffness",
        "is for 2D scenarios",
    );
    assert_refused(
        &with(plane_2d(), &[("/initial_water", json!({}))]),
        "initial_water",
        "expected a sequence",
    );
    assert_refused(
        &with(grid_2d(), &[("/terrain/grid/z/1", json!(true))]),
        "terrain.grid.z[1]",
        "expected f64",
    );
    assert_refused(
        &with(grid_2d(), &[("/terrain/grid/ncols", json!(-4))]),
        "terrain.grid.ncols",
        "expected usize",
    );
}

#[test]
fn manning_and_velocity_forms() {
    let v = with(plane_2d(), &[("/manning", json!(0))]);
    assert_eq!(
        load(&v.to_string()).unwrap().manning,
        ManningField::Uniform(0.0)
    );
    let mut v = plane_2d();
    v["boundaries"][0]["velocity_m_s"] = json!([[0, 0.5], [10, 1]]);
    let p = load(&v.to_string()).unwrap();
    let Boundary::Inflow {
        velocity_m_s: Some(ValueOrSeries::Series(s)),
        ..
    } = &p.scenario.boundaries[0]
    else {
        panic!("a series");
    };
    assert_eq!(s, &vec![[0.0, 0.5], [10.0, 1.0]]);
}

#[test]
fn numbers_out_of_range_are_invalid_not_syntax() {
    let text = plane_2d()
        .to_string()
        .replace("\"duration_s\":100.0", "\"duration_s\":1e999");
    let e = parse(&text).unwrap_err();
    assert_eq!(
        (e.kind, e.path.as_str()),
        (ErrorKind::Invalid, "duration_s"),
        "{e}"
    );
    assert!(e.message.contains("not a finite number"), "{e}");
    let text = plane_2d().to_string().replace("[10,5]", "[10,-1e400]");
    let e = parse(&text).unwrap_err();
    assert_eq!(
        (e.kind, e.path.as_str()),
        (ErrorKind::Invalid, "boundaries[0].discharge[1][1]"),
        "{e}"
    );
}

#[test]
fn two_forms_of_one_thing() {
    let mut v = plane_2d();
    v["terrain"]["profile"] = json!({ "x": [0, 1], "z": [0, 0] });
    assert_refused(&v, "terrain", "exactly one of `grid`, `ascii_grid`, `ascii_grid_file`, `plane`, `profile`; found `plane` and `profile`");
    let v = with(
        plane_2d(),
        &[(
            "/manning",
            json!({ "ascii_grid": SMALL_ASC, "ascii_grid_file": "n.asc" }),
        )],
    );
    assert_refused(&v, "manning", "found `ascii_grid` and `ascii_grid_file`");
}

// ---- validate ---------------------------------------------------------------------------------

#[test]
fn top_level_rules() {
    assert_refused(
        &with(plane_2d(), &[("/version", json!(2))]),
        "version",
        "unsupported version 2",
    );
    assert_refused(
        &with(plane_2d(), &[("/dimensions", json!(3))]),
        "dimensions",
        "must be 1 or 2, found 3",
    );
    assert_refused(
        &with(plane_2d(), &[("/duration_s", json!(0))]),
        "duration_s",
        "must be > 0",
    );
    assert_refused(
        &with(plane_2d(), &[("/duration_s", json!(-5))]),
        "duration_s",
        "must be > 0, found -5",
    );
    let mut v = plane_2d();
    v["channel"] = json!({ "width_m": 1 });
    assert_refused(&v, "channel", "for 1D scenarios");
    assert_refused(
        &with(channel_1d(), &[("/channel/width_m", json!(0))]),
        "channel.width_m",
        "must be > 0",
    );
    assert_refused(
        &with(plane_2d(), &[("/manning", json!(-0.01))]),
        "manning",
        "must be >= 0, found -0.01",
    );
}

#[test]
fn terrain_rules() {
    assert_refused(
        &with(grid_2d(), &[("/terrain/grid/cell_size", json!(0))]),
        "terrain.grid.cell_size",
        "must be > 0",
    );
    assert_refused(
        &with(grid_2d(), &[("/terrain/grid/ncols", json!(0))]),
        "terrain.grid.ncols",
        "at least 1",
    );
    assert_refused(
        &with(grid_2d(), &[("/terrain/grid/nrows", json!(0))]),
        "terrain.grid.nrows",
        "at least 1",
    );
    assert_refused(
        &with(grid_2d(), &[("/terrain/grid/ncols", json!(5))]),
        "terrain.grid.z",
        "expected ncols x nrows = 5 x 3 values, found 12",
    );
    let v = without(grid_2d(), "/terrain/grid/z/11");
    assert_refused(&v, "terrain.grid.z", "found 11");
    let v = with(
        grid_2d(),
        &[(
            "/terrain/grid/z",
            json!([null, null, null, null, null, null, null, null, null, null, null, null]),
        )],
    );
    assert_refused(&v, "terrain.grid.z", "every cell is null");
    assert_refused(
        &with(plane_2d(), &[("/terrain/plane/extent", json!([0, 0, 100]))]),
        "terrain.plane.extent",
        "expected 4 numbers [xmin, ymin, xmax, ymax], found 3",
    );
    assert_refused(
        &with(
            plane_2d(),
            &[("/terrain/plane/extent", json!([0, 60, 100, 50]))],
        ),
        "terrain.plane.extent",
        "ymin (60) must be < ymax (50)",
    );
    assert_refused(
        &with(
            plane_2d(),
            &[("/terrain/plane/extent", json!([100, 0, 100, 50]))],
        ),
        "terrain.plane.extent",
        "xmin (100) must be < xmax (100)",
    );
    let one_d_plane = json!({ "plane": { "extent": [0, 0, 100, 1], "z0": 0 } });
    assert_refused(
        &with(channel_1d(), &[("/terrain", one_d_plane)]),
        "terrain.plane.extent",
        "expected 2 numbers [xmin, xmax], found 4",
    );
    let sloped = json!({ "plane": { "extent": [0, 100], "z0": 0, "slope_y": 0.1 } });
    assert_refused(
        &with(channel_1d(), &[("/terrain", sloped)]),
        "terrain.plane.slope_y",
        "must be 0",
    );
    let profile = json!({ "profile": { "x": [0, 100], "z": [0, 0] } });
    assert_refused(
        &with(plane_2d(), &[("/terrain", profile)]),
        "terrain.profile",
        "a profile is 1D only",
    );
    assert_refused(
        &with(channel_1d(), &[("/terrain", grid_2d()["terrain"].clone())]),
        "terrain.grid",
        "a grid terrain is 2D only",
    );
    assert_refused(
        &with(
            channel_1d(),
            &[("/terrain", json!({ "ascii_grid": SMALL_ASC }))],
        ),
        "terrain.ascii_grid",
        "2D only",
    );
    assert_refused(
        &with(channel_1d(), &[("/terrain/profile/x", json!([0, 50, 50]))]),
        "terrain.profile.x[2]",
        "x must increase (50 after 50)",
    );
    assert_refused(
        &with(channel_1d(), &[("/terrain/profile/x", json!([0, 60, 50]))]),
        "terrain.profile.x[2]",
        "x must increase",
    );
    assert_refused(
        &with(channel_1d(), &[("/terrain/profile/z", json!([0, 1]))]),
        "terrain.profile.z",
        "has 2 values, but x has 3",
    );
    let short = json!({ "profile": { "x": [0], "z": [0] } });
    assert_refused(
        &with(channel_1d(), &[("/terrain", short)]),
        "terrain.profile.x",
        "at least 2 points, found 1",
    );
    assert_refused(
        &with(
            plane_2d(),
            &[("/terrain", json!({ "ascii_grid_file": " " }))],
        ),
        "terrain.ascii_grid_file",
        "must name a file",
    );
}

#[test]
fn initial_water_rules() {
    let iw = |region: Value| with(plane_2d(), &[("/initial_water/0", region)]);
    assert_refused(
        &iw(json!({ "depth": 1 })),
        "initial_water[0]",
        "needs `box` or `polygon`",
    );
    assert_refused(
        &iw(json!({ "box": [0, 0, 1, 1], "polygon": [[0, 0], [1, 0], [0, 1]], "depth": 1 })),
        "initial_water[0]",
        "not both",
    );
    assert_refused(
        &iw(json!({ "box": [0, 0, 1, 1] })),
        "initial_water[0]",
        "needs `level` or `depth`",
    );
    assert_refused(
        &iw(json!({ "box": [0, 0, 1, 1], "level": 1, "depth": 1 })),
        "initial_water[0]",
        "either `level` or `depth`, not both",
    );
    assert_refused(
        &iw(json!({ "box": [0, 0, 1], "depth": 1 })),
        "initial_water[0].box",
        "expected 4 numbers",
    );
    assert_refused(
        &iw(json!({ "box": [5, 0, 1, 1], "depth": 1 })),
        "initial_water[0].box",
        "xmin (5) must be < xmax (1)",
    );
    assert_refused(
        &iw(json!({ "box": [0, 0, 1, 1], "depth": -1 })),
        "initial_water[0].depth",
        "must be >= 0, found -1",
    );
    assert_refused(
        &iw(json!({ "polygon": [[0, 0], [1, 0]], "depth": 1 })),
        "initial_water[0].polygon",
        "at least 3 points, found 2",
    );
    assert_refused(
        &iw(json!({ "polygon": [[0, 0], [1, 1], [2, 2]], "depth": 1 })),
        "initial_water[0].polygon",
        "zero area",
    );
    assert_refused(
        &iw(json!({ "box": [0, 0, 1, 1], "depth": 1, "velocity": [1] })),
        "initial_water[0].velocity",
        "expected 2 numbers [vx, vy], found 1",
    );
    let v = with(
        channel_1d(),
        &[("/initial_water/0/velocity", json!([1, 0]))],
    );
    assert_refused(
        &v,
        "initial_water[0].velocity",
        "expected 1 number [vx], found 2",
    );
    let v = with(
        channel_1d(),
        &[("/initial_water/0/box", json!([0, 0, 10, 10]))],
    );
    assert_refused(
        &v,
        "initial_water[0].box",
        "expected 2 numbers [xmin, xmax]",
    );
    let v = with(
        channel_1d(),
        &[(
            "/initial_water/0",
            json!({ "polygon": [[0, 0], [1, 0], [0, 1]], "depth": 1 }),
        )],
    );
    assert_refused(&v, "initial_water[0].polygon", "a polygon is 2D only");
}

#[test]
fn boundary_rules() {
    let v = without(plane_2d(), "/boundaries/0/segment");
    assert_refused(&v, "boundaries[0]", "a 2D boundary needs `segment`");
    let mut v = plane_2d();
    v["boundaries"][0]["x"] = json!(0);
    assert_refused(&v, "boundaries[0].x", "`x` is for 1D boundaries");
    let v = without(channel_1d(), "/boundaries/1/x");
    assert_refused(&v, "boundaries[1]", "a 1D boundary needs `x`");
    let mut v = channel_1d();
    v["boundaries"][1]["segment"] = json!([[0, 0], [0, 1]]);
    assert_refused(
        &v,
        "boundaries[1].segment",
        "`segment` is for 2D boundaries",
    );
    assert_refused(
        &with(
            plane_2d(),
            &[("/boundaries/0/segment", json!([[0, 5], [0, 5]]))],
        ),
        "boundaries[0].segment",
        "the same point",
    );
    // Series.
    assert_refused(
        &with(plane_2d(), &[("/boundaries/0/discharge", json!([]))]),
        "boundaries[0].discharge",
        "at least one point",
    );
    assert_refused(
        &with(plane_2d(), &[("/boundaries/0/discharge/2/0", json!(10))]),
        "boundaries[0].discharge[2]",
        "time must increase (10 after 10)",
    );
    assert_refused(
        &with(plane_2d(), &[("/boundaries/0/discharge/2/0", json!(5))]),
        "boundaries[0].discharge[2]",
        "time must increase",
    );
    assert_refused(
        &with(plane_2d(), &[("/boundaries/0/discharge/1/1", json!(-1))]),
        "boundaries[0].discharge[1]",
        "discharge must be >= 0, found -1",
    );
    assert_refused(
        &with(plane_2d(), &[("/boundaries/1/discharge/0/1", json!(-2))]),
        "boundaries[1].discharge[0]",
        "discharge must be >= 0",
    );
    assert_refused(
        &with(
            plane_2d(),
            &[("/boundaries/2/level", json!([[0, 1], [0, 2]]))],
        ),
        "boundaries[2].level[1]",
        "time must increase",
    );
    assert_refused(
        &with(plane_2d(), &[("/boundaries/0/velocity_m_s", json!(0))]),
        "boundaries[0].velocity_m_s",
        "must be > 0",
    );
    assert_refused(
        &with(
            plane_2d(),
            &[("/boundaries/0/velocity_m_s", json!([[0, 1], [5, 0]]))],
        ),
        "boundaries[0].velocity_m_s[1]",
        "velocity must be > 0",
    );
    // Negative times are allowed; the series holds its first value before it starts.
    assert!(
        load(&with(plane_2d(), &[("/boundaries/0/discharge/0/0", json!(-5))]).to_string()).is_ok()
    );
}

#[test]
fn gauge_rules() {
    assert_refused(
        &with(plane_2d(), &[("/gauges/1/name", json!("P1"))]),
        "gauges[1].name",
        "gauge name `P1` is already used by gauges[0]",
    );
    assert_refused(
        &with(plane_2d(), &[("/gauges/0/name", json!(" "))]),
        "gauges[0].name",
        "must not be empty",
    );
    assert_refused(
        &without(plane_2d(), "/gauges/0/y"),
        "gauges[0]",
        "a 2D point gauge needs `y`",
    );
    assert_refused(
        &without(plane_2d(), "/gauges/0/x"),
        "gauges[0]",
        "needs `x` and `y` (a point) or `segment` (a line)",
    );
    let mut v = channel_1d();
    v["gauges"][0]["y"] = json!(0);
    assert_refused(&v, "gauges[0].y", "omit `y`");
    let mut v = plane_2d();
    v["gauges"][1]["x"] = json!(1);
    assert_refused(&v, "gauges[1]", "not both");
    let v = with(
        channel_1d(),
        &[(
            "/gauges/0",
            json!({ "name": "XS", "segment": [[0, 0], [1, 0]] }),
        )],
    );
    assert_refused(&v, "gauges[0].segment", "line gauges are 2D only");
    assert_refused(
        &with(
            plane_2d(),
            &[("/gauges/1/segment", json!([[70, 1], [70, 1]]))],
        ),
        "gauges[1].segment",
        "the same point",
    );
}

#[test]
fn output_and_numerics_rules() {
    assert_refused(
        &with(plane_2d(), &[("/output/interval_s", json!(0))]),
        "output.interval_s",
        "must be > 0",
    );
    assert_refused(
        &with(plane_2d(), &[("/output/interval_s", json!(1e-6))]),
        "output.interval_s",
        "at most 1000000",
    );
    assert_refused(
        &with(plane_2d(), &[("/output/wet_depth_m", json!(-0.1))]),
        "output.wet_depth_m",
        "must be >= 0",
    );
    assert_refused(
        &with(plane_2d(), &[("/output/extent_cell_size_m", json!(0))]),
        "output.extent_cell_size_m",
        "must be > 0",
    );
    assert_refused(
        &with(plane_2d(), &[("/numerics/particle_spacing_m", json!(-1))]),
        "numerics.particle_spacing_m",
        "must be > 0",
    );
    assert_refused(
        &with(plane_2d(), &[("/numerics/cfl", json!(0))]),
        "numerics.cfl",
        "must be in (0, 1], found 0",
    );
    assert_refused(
        &with(plane_2d(), &[("/numerics/cfl", json!(1.5))]),
        "numerics.cfl",
        "must be in (0, 1]",
    );
    assert!(load(&with(plane_2d(), &[("/numerics/cfl", json!(1))]).to_string()).is_ok());
    assert_refused(
        &with(plane_2d(), &[("/numerics/smoothing_ratio", json!(0.5))]),
        "numerics.smoothing_ratio",
        "must be in [1, 3], found 0.5",
    );
    assert_refused(
        &with(plane_2d(), &[("/numerics/smoothing_ratio", json!(3.5))]),
        "numerics.smoothing_ratio",
        "must be in [1, 3]",
    );
    assert_refused(
        &with(plane_2d(), &[("/numerics/min_friction_depth_m", json!(0))]),
        "numerics.min_friction_depth_m",
        "must be > 0",
    );
    let mut settled = plane_2d();
    settled["numerics"]["initial_settling_s"] = json!(2);
    assert_refused(
        &with(
            settled.clone(),
            &[("/numerics/initial_settling_s", json!(0))],
        ),
        "numerics.initial_settling_s",
        "must be > 0",
    );
    assert_refused(
        &settled,
        "numerics.initial_settling_s",
        "closed domain; this scenario has 4 open boundaries",
    );
    assert_refused(
        &with(settled.clone(), &[("/boundaries", json!([]))]),
        "numerics.initial_settling_s",
        "initial_water[1] has a velocity",
    );
    let lake = with(
        settled,
        &[
            ("/boundaries", json!([])),
            ("/initial_water/1/velocity", json!([0, 0])),
        ],
    );
    assert!(load(&lake.to_string()).is_ok());
}

#[test]
fn validate_catches_non_finite_values_built_in_code() {
    // JSON cannot hold NaN, but a scenario built in code can.
    let mut s: Scenario = serde_json::from_value(plane_2d()).unwrap();
    s.duration_s = f64::NAN;
    let e = validate(&s).unwrap_err();
    assert_eq!(
        (e.path.as_str(), e.message.as_str()),
        ("duration_s", "must be a finite number, found NaN")
    );
    let mut s: Scenario = serde_json::from_value(plane_2d()).unwrap();
    s.gauges[0].x = Some(f64::INFINITY);
    assert_eq!(validate(&s).unwrap_err().path, "gauges[0].x");
    let mut s: Scenario = serde_json::from_value(plane_2d()).unwrap();
    s.boundaries[0] = Boundary::Free {
        segment: Some([[0.0, f64::NAN], [0.0, 1.0]]),
        x: None,
        overfall: false,
    };
    assert_eq!(
        validate(&s).unwrap_err().path,
        "boundaries[0].segment[0][1]"
    );
    // `prepare` validates too.
    let e = prepare(&s, FileAccess::Denied).unwrap_err();
    assert_eq!(e.path, "boundaries[0].segment[0][1]");
}

// ---- prepare: terrain forms -------------------------------------------------------------------

#[test]
fn every_terrain_form_loads() {
    let p = load(&grid_2d().to_string()).unwrap();
    let Bed::Grid(g) = &p.bed else {
        panic!("a grid")
    };
    assert_eq!((g.ncols, g.nrows, g.cell_size), (4, 3, 10.0));
    assert!(g.values[3].is_nan());
    assert!(!p.bed.contains(35.0, 25.0), "the null cell is outside");
    assert!(p.bed.contains(35.0, 15.0));

    let ascii = with(
        grid_2d(),
        &[("/terrain", json!({ "ascii_grid": SMALL_ASC }))],
    );
    let from_text = load(&ascii.to_string()).unwrap();
    assert_eq!(
        format!("{:?}", from_text.bed),
        format!("{:?}", p.bed),
        "same grid as inline"
    );

    let dir = std::env::temp_dir().join(format!("floodsph-scenario-test-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("dem")).unwrap();
    std::fs::write(dir.join("dem/small.asc"), SMALL_ASC.replace('\n', "\r\n")).unwrap();
    let file = with(
        grid_2d(),
        &[("/terrain", json!({ "ascii_grid_file": "dem/small.asc" }))],
    );
    let s = parse(&file.to_string()).unwrap();
    let from_file = prepare(&s, FileAccess::RelativeTo(&dir)).unwrap();
    assert_eq!(format!("{:?}", from_file.bed), format!("{:?}", p.bed));

    let e = prepare(&s, FileAccess::Denied).unwrap_err();
    assert_eq!(e.path, "terrain.ascii_grid_file");
    assert_eq!(
        e.message,
        "ascii_grid_file is not accepted by the server; send the grid's text in ascii_grid"
    );

    let missing = with(
        grid_2d(),
        &[("/terrain", json!({ "ascii_grid_file": "dem/absent.asc" }))],
    );
    let e = prepare(
        &parse(&missing.to_string()).unwrap(),
        FileAccess::RelativeTo(&dir),
    )
    .unwrap_err();
    assert_eq!(e.path, "terrain.ascii_grid_file");
    assert!(
        e.message.contains("cannot read") && e.message.contains("absent.asc"),
        "{e}"
    );

    std::fs::write(
        dir.join("bad.asc"),
        SMALL_ASC.replace("1 1 1 1\n1 1", "1 1 1\n1 1"),
    )
    .unwrap();
    let bad = with(
        grid_2d(),
        &[("/terrain", json!({ "ascii_grid_file": "bad.asc" }))],
    );
    let e = prepare(
        &parse(&bad.to_string()).unwrap(),
        FileAccess::RelativeTo(&dir),
    )
    .unwrap_err();
    assert_eq!(e.path, "terrain.ascii_grid_file");
    assert!(
        e.message
            .ends_with("bad.asc: row 2 (line 8) has 3 values, expected 4"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();

    let plane_1d = json!({ "plane": { "extent": [0, 100], "z0": 2, "slope_x": -0.01 } });
    let p = load(&with(channel_1d(), &[("/terrain", plane_1d)]).to_string()).unwrap();
    assert_eq!(
        p.bed,
        Bed::Plane {
            xmin: 0.0,
            ymin: 0.0,
            xmax: 100.0,
            ymax: 0.0,
            z0: 2.0,
            slope_x: -0.01,
            slope_y: 0.0
        }
    );
    assert_eq!(p.bed.elevation(50.0, 123.0), Some(1.5));
}

#[test]
fn ascii_grid_errors_carry_the_path() {
    let bad = SMALL_ASC.replace("1 1 1 1\n1 1", "1 1 1\n1 1");
    let v = with(grid_2d(), &[("/terrain", json!({ "ascii_grid": bad }))]);
    assert_refused(
        &v,
        "terrain.ascii_grid",
        "row 2 (line 8) has 3 values, expected 4",
    );
    let v = with(
        grid_2d(),
        &[("/terrain", json!({ "ascii_grid": "nrows 2\n" }))],
    );
    assert_refused(&v, "terrain.ascii_grid", "the header has no `ncols`");
    let all_nodata =
        "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\nnodata_value -1\n-1 -1\n";
    let v = with(
        grid_2d(),
        &[("/terrain", json!({ "ascii_grid": all_nodata }))],
    );
    assert_refused(&v, "terrain.ascii_grid", "every cell is NODATA");
}

// ---- prepare: Manning -------------------------------------------------------------------------

#[test]
fn manning_grids() {
    let inline = json!({ "grid": { "x0": 0, "y0": 0, "cell_size": 20, "ncols": 2, "nrows": 2,
                                   "z": [0.03, 0.05, 0.02, 0.04] } });
    let p = load(&with(grid_2d(), &[("/manning", inline.clone())]).to_string()).unwrap();
    assert_eq!(p.manning.at(30.0, 30.0), 0.05);
    assert_eq!(p.manning.at(5.0, 5.0), 0.02);
    let p = load(
        &with(
            plane_2d(),
            &[(
                "/manning",
                json!({ "ascii_grid":
        "ncols 1\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 100\n0.04\n" }),
            )],
        )
        .to_string(),
    )
    .unwrap();
    assert_eq!(p.manning.at(50.0, 25.0), 0.04);

    let negative = json!({ "grid": { "x0": 0, "y0": 0, "cell_size": 20, "ncols": 2, "nrows": 2, "z": [0.03, -0.05, 0.02, 0.04] } });
    assert_refused(
        &with(grid_2d(), &[("/manning", negative)]),
        "manning.grid.z[1]",
        "must be >= 0, found -0.05",
    );
    let negative = "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 50\n0.03 -0.1\n";
    assert_refused(
        &with(
            grid_2d(),
            &[("/manning", json!({ "ascii_grid": negative }))],
        ),
        "manning.ascii_grid",
        "row 1, value 2: Manning's n must be >= 0, found -0.1",
    );
    assert_refused(
        &with(
            grid_2d(),
            &[("/manning", json!({ "ascii_grid": "ncols x\n" }))],
        ),
        "manning.ascii_grid",
        "`ncols` value `x`",
    );
    // Too small to cover the domain.
    let small = json!({ "grid": { "x0": 0, "y0": 0, "cell_size": 10, "ncols": 2, "nrows": 2, "z": [0.03, 0.05, 0.02, 0.04] } });
    assert_refused(
        &with(grid_2d(), &[("/manning", small.clone())]),
        "manning",
        "the Manning grid has no value at (25, 5), inside the domain",
    );
    assert_refused(
        &with(plane_2d(), &[("/manning", small)]),
        "manning",
        "has no value at (100, 50)",
    );
    let holes = json!({ "grid": { "x0": 0, "y0": 0, "cell_size": 20, "ncols": 2, "nrows": 2, "z": [0.03, 0.05, null, 0.04] } });
    assert_refused(
        &with(grid_2d(), &[("/manning", holes)]),
        "manning",
        "has no value at (5, 5)",
    );
    assert_refused(
        &with(channel_1d(), &[("/manning", inline)]),
        "manning",
        "a Manning grid is 2D only",
    );
    assert_refused(
        &with(
            plane_2d(),
            &[("/manning", json!({ "ascii_grid_file": "n.asc" }))],
        ),
        "manning.ascii_grid_file",
        "not accepted by the server",
    );
}

// ---- prepare: the domain ----------------------------------------------------------------------

#[test]
fn boundaries_on_a_plane_lie_on_one_side() {
    assert_refused(
        &with(
            plane_2d(),
            &[("/boundaries/0/segment", json!([[0, 0], [0, 60]]))],
        ),
        "boundaries[0].segment[1]",
        "end (0, 60) is not on the domain's edge (the rectangle x 0..100, y 0..50)",
    );
    assert_refused(
        &with(
            plane_2d(),
            &[("/boundaries/0/segment", json!([[1, 5], [1, 50]]))],
        ),
        "boundaries[0].segment[0]",
        "end (1, 5) is not on the domain's edge",
    );
    // Both ends on the edge, but across the domain.
    assert_refused(
        &with(
            plane_2d(),
            &[("/boundaries/0/segment", json!([[0, 0], [100, 50]]))],
        ),
        "boundaries[0].segment",
        "crosses the domain's interior at (50, 25)",
    );
    assert_refused(
        &with(
            plane_2d(),
            &[("/boundaries/0/segment", json!([[0, 10], [10, 0]]))],
        ),
        "boundaries[0].segment",
        "crosses the domain's interior",
    );
    // Within the tolerance (1e-6 x the largest side = 1e-4 m).
    assert!(load(
        &with(
            plane_2d(),
            &[(
                "/boundaries/0/segment",
                json!([[0.00005, 0], [-0.00005, 50]])
            )]
        )
        .to_string()
    )
    .is_ok());
    assert_refused(
        &with(
            plane_2d(),
            &[("/boundaries/0/segment", json!([[0.001, 10], [0, 50]]))],
        ),
        "boundaries[0].segment[0]",
        "not on the domain's edge",
    );
}

#[test]
fn boundaries_on_a_grid_follow_its_edge() {
    // The outer edge of the grid, a NODATA edge, and along the NODATA cell's west side.
    let ok = [
        json!([[40, 0], [40, 20]]),
        json!([[30, 20], [40, 20]]),
        json!([[30, 20], [30, 30]]),
        json!([[0, 30], [30, 30]]),
    ];
    for s in ok {
        let v = with(grid_2d(), &[("/boundaries/1/segment", s.clone())]);
        assert!(
            load(&v.to_string()).is_ok(),
            "{s}: {:?}",
            load(&v.to_string()).err()
        );
    }
    // The north edge of the null cell is not on the domain's edge.
    assert_refused(&with(grid_2d(), &[("/boundaries/1/segment", json!([[30, 30], [40, 30]]))]), "boundaries[1].segment[1]", "end (40, 30) is not on the domain's edge (the grid x 0..40, y 0..30, without its NODATA cells)");
    // Inside a cell, on an interior grid line, and off the grid.
    assert_refused(
        &with(
            grid_2d(),
            &[("/boundaries/1/segment", json!([[5, 5], [0, 5]]))],
        ),
        "boundaries[1].segment[0]",
        "end (5, 5)",
    );
    assert_refused(
        &with(
            grid_2d(),
            &[("/boundaries/1/segment", json!([[10, 0], [10, 10]]))],
        ),
        "boundaries[1].segment[1]",
        "end (10, 10)",
    );
    assert_refused(
        &with(
            grid_2d(),
            &[("/boundaries/1/segment", json!([[50, 0], [50, 10]]))],
        ),
        "boundaries[1].segment[0]",
        "end (50, 0)",
    );
    // Both ends on the edge, through the middle.
    let mut v = grid_2d();
    v["terrain"]["grid"]["ncols"] = json!(8);
    v["terrain"]["grid"]["nrows"] = json!(6);
    let mut z = vec![json!(1); 48];
    z[7] = Value::Null;
    v["terrain"]["grid"]["z"] = json!(z);
    v["boundaries"][1]["segment"] = json!([[0, 30], [80, 30]]);
    v["gauges"][0]["y"] = json!(5);
    assert_refused(
        &v,
        "boundaries[1].segment",
        "crosses the domain's interior at (10, 30)",
    );
}

#[test]
fn boundaries_in_1d_are_channel_ends() {
    assert_refused(
        &with(channel_1d(), &[("/boundaries/1/x", json!(50))]),
        "boundaries[1].x",
        "x = 50 is not an end of the channel (0 or 100)",
    );
    assert_refused(
        &with(channel_1d(), &[("/boundaries/1/x", json!(0))]),
        "boundaries[1].x",
        "the channel end x = 0 already has a boundary (boundaries[0])",
    );
    assert!(
        load(&with(channel_1d(), &[("/boundaries/1/x", json!(100.00001))]).to_string()).is_ok()
    );
}

#[test]
fn gauges_lie_in_the_domain() {
    let mut v = plane_2d();
    v["gauges"]
        .as_array_mut()
        .unwrap()
        .push(json!({ "name": "P3", "x": 150.0, "y": 20.0 }));
    assert_refused(
        &v,
        "gauges[2]",
        "gauge P3 at (150, 20) is outside the domain",
    );
    assert!(
        load(&with(plane_2d(), &[("/gauges/0/x", json!(100))]).to_string()).is_ok(),
        "on the edge"
    );
    assert_refused(
        &with(grid_2d(), &[("/gauges/0/y", json!(25))]),
        "gauges[0]",
        "gauge P1 at (35, 25) is outside the domain (the grid",
    );
    assert_refused(
        &with(grid_2d(), &[("/gauges/0/x", json!(-1))]),
        "gauges[0]",
        "gauge P1 at (-1, 15) is outside",
    );
    // On the edge between a domain cell and the null cell.
    assert!(load(&with(grid_2d(), &[("/gauges/0/y", json!(20))]).to_string()).is_ok());
    assert_refused(
        &with(channel_1d(), &[("/gauges/0/x", json!(-0.5))]),
        "gauges[0]",
        "gauge G1 at x = -0.5 is outside the domain (the channel x 0..100)",
    );
    // Line gauges: ends in the bounding rectangle, passing through the domain.
    assert_refused(
        &with(
            plane_2d(),
            &[("/gauges/1/segment", json!([[70, 0], [70, 51]]))],
        ),
        "gauges[1]",
        "gauge XS1 from (70, 0) to (70, 51) is outside the domain",
    );
    let mut v = grid_2d();
    v["gauges"][0] = json!({ "name": "XS", "segment": [[35, 22], [39, 28]] });
    assert_refused(
        &v,
        "gauges[0]",
        "gauge XS from (35, 22) to (39, 28) is outside",
    );
    v["gauges"][0] = json!({ "name": "XS", "segment": [[35, 25], [35, 15]] });
    assert!(load(&v.to_string()).is_ok(), "reaches over the null cell");
}

#[test]
fn initial_water_must_touch_the_domain() {
    assert_refused(
        &with(
            plane_2d(),
            &[("/initial_water/0/box", json!([100, 0, 120, 50]))],
        ),
        "initial_water[0].box",
        "the region covers no part of the domain (the rectangle",
    );
    assert_refused(
        &with(
            plane_2d(),
            &[(
                "/initial_water/1/polygon",
                json!([[110, 0], [120, 0], [115, 10]]),
            )],
        ),
        "initial_water[1].polygon",
        "covers no part of the domain",
    );
    // A polygon around the whole domain covers it.
    assert!(load(
        &with(
            plane_2d(),
            &[(
                "/initial_water/1/polygon",
                json!([[-10, -10], [200, -10], [50, 200]])
            )]
        )
        .to_string()
    )
    .is_ok());
    let mut v = grid_2d();
    v["initial_water"] = json!([{ "box": [31, 21, 39, 29], "depth": 1 }]);
    assert_refused(
        &v,
        "initial_water[0].box",
        "covers no part of the domain (the grid",
    );
    let mut v = grid_2d();
    v["initial_water"] = json!([{ "box": [-100, -100, 1, 1], "depth": 1 },
                                { "polygon": [[32, 22], [38, 22], [35, 28]], "level": 3 }]);
    assert_refused(
        &v,
        "initial_water[1].polygon",
        "covers no part of the domain",
    );
    v["initial_water"][1]["polygon"] = json!([[-10, -10], [100, -10], [-10, 100]]);
    assert!(load(&v.to_string()).is_ok());
    assert_refused(
        &with(channel_1d(), &[("/initial_water/0/box", json!([-10, 0]))]),
        "initial_water[0].box",
        "covers no part of the domain (the channel x 0..100)",
    );
}

#[test]
fn grid_helpers() {
    let g = Grid {
        x0: 0.0,
        y0: 0.0,
        cell_size: 10.0,
        ncols: 4,
        nrows: 3,
        values: (0..12).map(f64::from).collect(),
    };
    assert_eq!(g.extent(), (0.0, 0.0, 40.0, 30.0));
    assert_eq!(g.cell_of(40.0, 30.0), Some((3, 2)));
    assert_eq!(g.cell_of(f64::NAN, 5.0), None);
    assert_eq!(g.cell_of(-0.1, 5.0), None);
    assert_eq!(
        g.get(3, 2),
        Some(3.0),
        "row 2 from the south is the first row"
    );
    assert_eq!(g.get(4, 0), None);
    assert_eq!(g.cell_centre(1, 0), (15.0, 5.0));
    assert!(!g.is_domain_cell(-1, 0));
    assert_eq!(g.domain_cell_count(), 12);
}

/// Every number of the base scenarios replaced in turn by extreme values: refused or accepted,
/// never a panic.
#[test]
fn extreme_numbers_never_panic() {
    fn pointers(v: &Value, at: String, out: &mut Vec<String>) {
        match v {
            Value::Number(_) => out.push(at),
            Value::Array(a) => a
                .iter()
                .enumerate()
                .for_each(|(i, x)| pointers(x, format!("{at}/{i}"), out)),
            Value::Object(m) => m
                .iter()
                .for_each(|(k, x)| pointers(x, format!("{at}/{k}"), out)),
            _ => {}
        }
    }
    let extremes = [
        json!(-1e300),
        json!(1e300),
        json!(0),
        json!(-0.0),
        json!(1e-300),
        json!(u64::MAX),
        json!(i64::MIN),
    ];
    let dir = std::env::temp_dir();
    for base in [plane_2d(), channel_1d(), grid_2d()] {
        let mut numbers = Vec::new();
        pointers(&base, String::new(), &mut numbers);
        for pointer in &numbers {
            for x in &extremes {
                let v = with(base.clone(), &[(pointer, x.clone())]);
                if let Ok(s) = parse(&v.to_string()) {
                    let _ = prepare(&s, FileAccess::RelativeTo(&dir));
                }
            }
        }
    }
}

#[test]
fn far_away_segment_ends_are_refused_not_a_panic() {
    assert_refused(
        &with(
            grid_2d(),
            &[("/boundaries/1/segment", json!([[-1e300, 0], [0, 10]]))],
        ),
        "boundaries[1].segment[0]",
        "not on the domain's edge",
    );
    assert_refused(
        &with(
            grid_2d(),
            &[("/boundaries/1/segment", json!([[0, 1e300], [0, 10]]))],
        ),
        "boundaries[1].segment[0]",
        "not on the domain's edge",
    );
}
