//! `floodsph bench suite`: the speed–error front of each reference case.
//!
//! One table of cases ([`CASES`]) and one shared runner. Each case makes a scenario for a
//! particle spacing (generated, or a file of `scenarios/` with the spacing overridden), names a
//! metric and a reference (an exact solution, or the finest run of the sweep). Every run is a
//! subprocess `BIN run FILE --out DIR --threads N --quiet` of this very binary, and optionally of
//! a baseline binary (`--baseline-bin`, for the closed-domain cases an early version can run),
//! so that both are measured the same way: wall time, steps and particle-steps/s from the run's
//! summary.json (the solver's own clock, set-up included, files excluded), CPU time from
//! wait4(2), peak resident set from the child's VmHWM, the error from its gauges.csv.

use super::metrics::{
    convergence_order, l1_depth_error, max_final_depth_difference, max_speed, read_gauges_csv,
    speedup_at_equal_error,
};
use anyhow::{bail, Context};
use floodsph_cases::bump::{self, BumpFlow};
use floodsph_cases::dam_break::{ritter_depth, stoker, stoker_bore};
use floodsph_cases::metrics::median;
use floodsph_cases::GRAVITY;
use floodsph_results::GaugeSeries;
use floodsph_scenario::Scenario;
use plotters::prelude::*;
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

#[derive(clap::Args, Debug, Clone)]
pub struct SuiteArgs {
    /// A subset that takes about a minute on 2 cores (the coarse spacings of the cheap cases).
    #[arg(long, conflicts_with = "full")]
    pub quick: bool,
    /// Add the spacings that take longer than about ten minutes (EA test 2 fine, 2D M1/M2 at 10 m).
    #[arg(long)]
    pub full: bool,
    /// Only these cases (comma-separated names; `--list` shows them).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Folder for speed-vs-error.md and speed-vs-error/*.svg (default: docs for the whole
    /// suite; the work folder for `--quick` or `--only`, which would otherwise overwrite the
    /// whole suite's docs/speed-vs-error.md with a part of it).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Folder for the generated scenario files and the runs' outputs (default: a folder in the
    /// system's temporary directory).
    #[arg(long)]
    pub work: Option<PathBuf>,
    /// Solver threads per run.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// An earlier floodsph binary to run on the same scenario files (closed-domain cases only):
    /// its front goes on the same plots ("before").
    #[arg(long)]
    pub baseline_bin: Option<PathBuf>,
    /// A label for the baseline in the table and plots (e.g. its commit).
    #[arg(long, default_value = "baseline")]
    pub baseline_label: String,
    /// Runs per spacing; the wall and CPU times are their medians (the error is the same each
    /// time: the solver is deterministic).
    #[arg(long, default_value_t = 1)]
    pub repeats: usize,
    /// Stop a run that takes longer than this (s of wall time); the table says so.
    #[arg(long)]
    pub timeout_s: Option<f64>,
    /// Print the cases with their spacings and exit.
    #[arg(long)]
    pub list: bool,
}

/// How a case's error is measured.
#[derive(Clone, Copy)]
enum Reference {
    /// Against an exact solution: the metric of one run.
    Exact(fn(&Scenario, &[GaugeSeries]) -> f64),
    /// Against the finest run of the sweep: the metric of (run, finest run).
    Finest(fn(&[GaugeSeries], &[GaugeSeries]) -> f64),
}

struct Case {
    name: &'static str,
    title: &'static str,
    /// The metric, named as the table shows it.
    metric: &'static str,
    /// What the reference is.
    reference_text: &'static str,
    reference: Reference,
    /// The scenario (JSON) at a spacing; `scenarios` is the repository's scenarios/ folder.
    scenario: fn(f64, &Path) -> anyhow::Result<Value>,
    quick: &'static [f64],
    default: &'static [f64],
    /// Added by `--full` (each over ~10 min, or what they need as the finest reference).
    full: &'static [f64],
    /// Closed domain: a baseline without open boundaries can run it.
    closed: bool,
    /// `numerics` options set for this binary's runs only (the baseline's file goes without
    /// them: an earlier version refuses fields it does not know).
    options: &'static [(&'static str, bool)],
}

/// Stoker 2D, on its own and with options.
const STOKER_2D_CASE: Case = Case {
    name: "stoker_2d",
    title: "Dam break on a wet bed (Stoker) in a 2D channel 100 x 1 m, depth ratio 0.5",
    metric: "L1 depth / h_l along the centre line at t = 5 s",
    reference_text: "Stoker's exact solution; h_l = 1 m, h_r = 0.5 m, dam at 50 m, 200 gauges on y = 0.5 m at the midpoints of [x0 − c_l t, bore + 5 m]",
    reference: Reference::Exact(stoker_2d_error),
    scenario: stoker_2d_scenario,
    quick: &[],
    default: &[0.2, 0.1, 0.05],
    full: &[],
    closed: true,
    options: &[],
};

const CASES: &[Case] = &[
    Case {
        name: "ritter_1d",
        title: "Dam break on a dry bed (Ritter), 1D",
        metric: "L1 depth / h0 over the wave at t = 20 s",
        reference_text: "Ritter's exact solution; h0 = 1 m, dam at 200 m of 400 m, 400 gauges at the midpoints of [x0 − c0 t, x0 + 2 c0 t]",
        reference: Reference::Exact(ritter_error),
        scenario: ritter_scenario,
        quick: &[0.4, 0.2, 0.1],
        default: &[0.4, 0.2, 0.1, 0.05, 0.025],
        full: &[],
        closed: true,
        options: &[],
    },
    Case {
        name: "stoker_1d",
        title: "Dam break on a wet bed (Stoker), 1D, depth ratio 0.5",
        metric: "L1 depth / h_l over the wave at t = 10 s",
        reference_text: "Stoker's exact solution; h_l = 1 m, h_r = 0.5 m, dam at 100 m of 200 m, 400 gauges at the midpoints of [x0 − c_l t, bore + 10 m]",
        reference: Reference::Exact(stoker_error),
        scenario: stoker_scenario,
        quick: &[0.4, 0.2, 0.1],
        default: &[0.4, 0.2, 0.1, 0.05, 0.025],
        full: &[],
        closed: true,
        options: &[],
    },
    STOKER_2D_CASE,
    Case {
        name: "stoker_2d_lattice_shear",
        title: "Stoker 2D as above, with `numerics.lattice_shear_correction` (the baseline without it)",
        reference_text: "Stoker's exact solution, as stoker_2d",
        options: &[("lattice_shear_correction", true)],
        ..STOKER_2D_CASE
    },
    Case {
        name: "lake_at_rest_1d",
        title: "Lake at rest over a hump, 1D (scenarios/lake_at_rest_hump_1d.json)",
        metric: "max |v| (m/s) at 39 gauges over 40 output times, 20 s",
        reference_text: "water at rest (v = 0); surface 0.4 m over 0.05 (1 + sin π(4x + 0.5)), 0.25 < x < 0.75",
        reference: Reference::Exact(lake_error),
        scenario: lake_scenario,
        quick: &[0.02, 0.01],
        default: &[0.02, 0.01, 0.005, 0.0025],
        full: &[],
        closed: true,
        options: &[],
    },
    Case {
        name: "bump_subcritical",
        title: "Steady subcritical flow over a bump (Goutal & Maurel), 1D",
        metric: "L1 depth / mean exact depth, 1 ≤ x ≤ 24 m, at the end (steady or 200 s)",
        reference_text: "Bernoulli; q = 4.42 m²/s in (velocity q / exact depth), stage 2 m out",
        reference: Reference::Exact(bump_subcritical_error),
        scenario: bump_subcritical_scenario,
        quick: &[0.4],
        default: &[0.4, 0.2, 0.1],
        full: &[0.05],
        closed: false,
        options: &[],
    },
    Case {
        name: "bump_transcritical",
        title: "Steady transcritical flow over a bump, free outflow over a brink, 1D",
        metric: "L1 depth / mean exact depth, 1 ≤ x ≤ 24 m, at the end (steady or 200 s)",
        reference_text: "Bernoulli, critical on the crest; q = 1.53 m²/s in, free outflow over a brink (`overfall`)",
        reference: Reference::Exact(bump_transcritical_error),
        scenario: bump_transcritical_scenario,
        quick: &[],
        default: &[0.4, 0.2, 0.1],
        full: &[0.05],
        closed: false,
        options: &[],
    },
    Case {
        name: "bump_jump",
        title: "Steady transcritical flow over a bump with a hydraulic jump, 1D",
        metric: "L1 depth / mean exact depth, 1 ≤ x ≤ 24 m, at the end (steady or 200 s)",
        reference_text: "Bernoulli and Rankine–Hugoniot; q = 0.18 m²/s in, stage 0.33 m out",
        reference: Reference::Exact(bump_jump_error),
        scenario: bump_jump_scenario,
        quick: &[],
        default: &[0.4, 0.2, 0.1],
        full: &[0.05],
        closed: false,
        options: &[],
    },
    Case {
        name: "m1_1d",
        title: "M1 profile, 1D (scenarios/paper_m1_1d_100m.json)",
        metric: GVF_METRIC,
        reference_text: "the semi-analytical GVF profile (RK4), crates/cases",
        reference: Reference::Exact(m1_1d_error),
        scenario: m1_1d_scenario,
        quick: &[200.0],
        default: &[200.0, 100.0, 50.0],
        full: &[25.0],
        closed: false,
        options: &[],
    },
    Case {
        name: "m2_1d",
        title: "M2 profile, 1D (scenarios/paper_m2_1d_100m.json)",
        metric: GVF_METRIC,
        reference_text: "the semi-analytical GVF profile (RK4), crates/cases",
        reference: Reference::Exact(m2_1d_error),
        scenario: m2_1d_scenario,
        quick: &[],
        default: &[200.0, 100.0, 50.0],
        full: &[25.0],
        closed: false,
        options: &[],
    },
    Case {
        name: "m1_2d",
        title: "M1 profile, 2D, 400 m wide (scenarios/paper_m1_2d_100m.json)",
        metric: GVF_METRIC,
        reference_text: "the semi-analytical GVF profile (RK4), crates/cases",
        reference: Reference::Exact(m1_2d_error),
        scenario: m1_2d_scenario,
        quick: &[],
        default: &[200.0, 100.0],
        full: &[50.0, 25.0, 10.0],
        closed: false,
        options: &[],
    },
    Case {
        name: "m2_2d",
        title: "M2 profile, 2D, 400 m wide (scenarios/paper_m2_2d_100m.json)",
        metric: GVF_METRIC,
        reference_text: "the semi-analytical GVF profile (RK4), crates/cases",
        reference: Reference::Exact(m2_2d_error),
        scenario: m2_2d_scenario,
        quick: &[],
        default: &[200.0, 100.0],
        full: &[50.0, 25.0, 10.0],
        closed: false,
        options: &[],
    },
    Case {
        name: "ea3",
        title: "EA test 3, momentum over a hump (scenarios/ea3_hydrograph.json)",
        metric: "max |final level − finest run's| at P1, P2 (m, as depth: same bed)",
        reference_text: "the finest run of the sweep (no exact solution)",
        reference: Reference::Finest(max_final_depth_difference),
        scenario: ea3_scenario,
        quick: &[],
        default: &[8.0, 4.0, 2.0],
        full: &[1.0, 0.5],
        closed: false,
        options: &[],
    },
    Case {
        name: "ea2",
        title: "EA test 2, filling of floodplain depressions, 48 h (scenarios/ea2_hydrograph.json)",
        metric: "max |final level − finest run's| at the 16 points (m, as depth: same bed)",
        reference_text: "the finest run of the sweep (no exact solution)",
        reference: Reference::Finest(max_final_depth_difference),
        scenario: ea2_scenario,
        quick: &[],
        default: &[160.0, 80.0, 40.0],
        full: &[20.0, 10.0],
        closed: false,
        options: &[],
    },
];

impl Case {
    fn spacings(&self, args: &SuiteArgs) -> Vec<f64> {
        let mut s: Vec<f64> = if args.quick {
            self.quick.to_vec()
        } else {
            self.default.to_vec()
        };
        if args.full {
            s.extend_from_slice(self.full);
        }
        s
    }
    /// The spacings of the full definition that this invocation leaves out.
    fn left_out(&self, args: &SuiteArgs) -> Vec<f64> {
        let run = self.spacings(args);
        self.default
            .iter()
            .chain(self.full)
            .copied()
            .filter(|s| !run.contains(s))
            .collect()
    }
}

// --- the cases' scenarios and metrics -------------------------------------------------------

/// `n` midpoints of equal intervals over [a, b].
fn midpoints(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| a + (k as f64 + 0.5) * (b - a) / n as f64)
        .collect()
}

fn point_gauges(xs: &[f64]) -> Value {
    Value::Array(
        xs.iter()
            .enumerate()
            .map(|(k, &x)| json!({ "name": format!("g{k:03}"), "x": x }))
            .collect(),
    )
}

fn gauge_xs(scenario: &Scenario) -> Vec<f64> {
    scenario
        .gauges
        .iter()
        .map(|g| g.x.unwrap_or(f64::NAN))
        .collect()
}

const RITTER: (f64, f64, f64) = (1.0, 400.0, 20.0); // h0, length, t
const STOKER: (f64, f64, f64, f64) = (1.0, 0.5, 200.0, 10.0); // h_l, h_r, length, t
const DAM_GAUGES: usize = 400;

fn dam_break_1d(h_l: f64, h_r: f64, length: f64, t: f64, dx: f64, xs: &[f64]) -> Value {
    let x0 = length / 2.0;
    let mut water = vec![json!({ "box": [0.0, x0], "depth": h_l })];
    if h_r > 0.0 {
        water.push(json!({ "box": [x0, length], "depth": h_r }));
    }
    json!({
        "version": 1, "dimensions": 1, "duration_s": t,
        "name": format!("dam break {h_l} / {h_r} m, {dx} m spacing (floodsph bench suite)"),
        "terrain": { "plane": { "extent": [0.0, length], "z0": 0.0 } },
        "manning": 0.0,
        "initial_water": water,
        "gauges": point_gauges(xs),
        "output": { "interval_s": t },
        "numerics": { "particle_spacing_m": dx }
    })
}

fn ritter_window() -> (f64, f64) {
    let (h0, length, t) = RITTER;
    let c0 = (GRAVITY * h0).sqrt();
    (length / 2.0 - c0 * t, length / 2.0 + 2.0 * c0 * t)
}

fn ritter_scenario(dx: f64, _: &Path) -> anyhow::Result<Value> {
    let (h0, length, t) = RITTER;
    let (a, b) = ritter_window();
    Ok(dam_break_1d(
        h0,
        0.0,
        length,
        t,
        dx,
        &midpoints(a, b, DAM_GAUGES),
    ))
}

fn ritter_error(scenario: &Scenario, gauges: &[GaugeSeries]) -> f64 {
    let (h0, length, t) = RITTER;
    l1_depth_error(&gauge_xs(scenario), gauges, |x| {
        ritter_depth(x, t, length / 2.0, h0)
    }) / h0
}

fn stoker_window() -> (f64, f64) {
    let (h_l, h_r, length, t) = STOKER;
    let x0 = length / 2.0;
    (
        x0 - (GRAVITY * h_l).sqrt() * t,
        stoker_bore(t, x0, h_l, h_r) + 10.0,
    )
}

fn stoker_scenario(dx: f64, _: &Path) -> anyhow::Result<Value> {
    let (h_l, h_r, length, t) = STOKER;
    let (a, b) = stoker_window();
    Ok(dam_break_1d(
        h_l,
        h_r,
        length,
        t,
        dx,
        &midpoints(a, b, DAM_GAUGES),
    ))
}

fn stoker_error(scenario: &Scenario, gauges: &[GaugeSeries]) -> f64 {
    let (h_l, h_r, length, t) = STOKER;
    l1_depth_error(&gauge_xs(scenario), gauges, |x| {
        stoker(x, t, length / 2.0, h_l, h_r).0
    }) / h_l
}

const STOKER_2D: (f64, f64, f64, f64) = (1.0, 0.5, 100.0, 5.0); // h_l, h_r, length, t

fn stoker_2d_window() -> (f64, f64) {
    let (h_l, h_r, length, t) = STOKER_2D;
    let x0 = length / 2.0;
    (
        x0 - (GRAVITY * h_l).sqrt() * t,
        stoker_bore(t, x0, h_l, h_r) + 5.0,
    )
}

fn stoker_2d_scenario(dx: f64, _: &Path) -> anyhow::Result<Value> {
    let (h_l, h_r, length, t) = STOKER_2D;
    let (a, b) = stoker_2d_window();
    let x0 = length / 2.0;
    let gauges: Vec<Value> = midpoints(a, b, 200)
        .iter()
        .enumerate()
        .map(|(k, &x)| json!({ "name": format!("g{k:03}"), "x": x, "y": 0.5 }))
        .collect();
    Ok(json!({
        "version": 1, "dimensions": 2, "duration_s": t,
        "name": format!("Stoker in a 2D channel 1 m wide, {dx} m spacing (floodsph bench suite)"),
        "terrain": { "plane": { "extent": [0.0, 0.0, length, 1.0], "z0": 0.0 } },
        "manning": 0.0,
        "initial_water": [ { "box": [0.0, 0.0, x0, 1.0], "depth": h_l },
                           { "box": [x0, 0.0, length, 1.0], "depth": h_r } ],
        "gauges": gauges,
        "output": { "interval_s": t },
        "numerics": { "particle_spacing_m": dx }
    }))
}

fn stoker_2d_error(scenario: &Scenario, gauges: &[GaugeSeries]) -> f64 {
    let (h_l, h_r, length, t) = STOKER_2D;
    l1_depth_error(&gauge_xs(scenario), gauges, |x| {
        stoker(x, t, length / 2.0, h_l, h_r).0
    }) / h_l
}

/// Write a generated scenario as pretty JSON; its path back.
fn write_scenario(path: &Path, scenario: &Value) -> anyhow::Result<PathBuf> {
    std::fs::write(path, serde_json::to_string_pretty(scenario)? + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(path.to_path_buf())
}

/// A scenario file of `scenarios/` as JSON, its grid file made absolute.
fn scenario_file(scenarios: &Path, name: &str) -> anyhow::Result<Value> {
    let path = scenarios.join(name);
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let mut v: Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    if let Some(file) = v.pointer_mut("/terrain/ascii_grid_file") {
        let rel = file.as_str().unwrap_or_default().to_string();
        let abs = std::fs::canonicalize(scenarios.join(&rel))
            .with_context(|| format!("{}: terrain.ascii_grid_file {rel}", path.display()))?;
        *file = Value::String(abs.display().to_string());
    }
    Ok(v)
}

/// Set `numerics.particle_spacing_m` (and mark the name).
fn with_spacing(mut v: Value, dx: f64) -> Value {
    if v.get("numerics").is_none() {
        v["numerics"] = json!({});
    }
    v["numerics"]["particle_spacing_m"] = json!(dx);
    let name = v["name"].as_str().unwrap_or("").to_string();
    v["name"] = json!(format!("{name} [floodsph bench suite: spacing {dx} m]"));
    v
}

fn lake_scenario(dx: f64, scenarios: &Path) -> anyhow::Result<Value> {
    let mut v = with_spacing(scenario_file(scenarios, "lake_at_rest_hump_1d.json")?, dx);
    v["duration_s"] = json!(20.0);
    v["gauges"] = point_gauges(&(1..40).map(|k| 0.025 * k as f64).collect::<Vec<_>>());
    v["output"] = json!({ "interval_s": 0.5 });
    Ok(v)
}

fn lake_error(_: &Scenario, gauges: &[GaugeSeries]) -> f64 {
    max_speed(gauges)
}

/// A bump case: the discharge per unit width and the depth held at the outlet (None: a free
/// outflow), whose exact steady state is `floodsph_cases::bump`'s.
#[derive(Debug, Clone, Copy)]
struct BumpCase {
    q: f64,
    downstream_depth_m: Option<f64>,
}

impl BumpCase {
    fn exact(&self) -> BumpFlow {
        BumpFlow::new(self.q, self.downstream_depth_m).expect("the suite's bump cases are valid")
    }
}

const BUMP_SUBCRITICAL: BumpCase = BumpCase {
    q: 4.42,
    downstream_depth_m: Some(2.0),
};
const BUMP_TRANSCRITICAL: BumpCase = BumpCase {
    q: 1.53,
    downstream_depth_m: None,
};
const BUMP_JUMP: BumpCase = BumpCase {
    q: 0.18,
    downstream_depth_m: Some(0.33),
};

fn bump_scenario(case: BumpCase, dx: f64) -> Value {
    let (q, flow) = (case.q, case.exact());
    // The bed: flat, and the parabola sampled every 2 cm (a piecewise-linear profile).
    let mut xs = vec![0.0];
    xs.extend((0..=200).map(|k| 8.0 + 0.02 * k as f64));
    xs.push(bump::LENGTH_M);
    let zs: Vec<f64> = xs.iter().map(|&x| bump::bed_z(x)).collect();
    let upstream = flow.depth_at(0.0);
    let (outlet, start_level) = match case.downstream_depth_m {
        Some(depth) => (
            json!({ "type": "level", "x": bump::LENGTH_M, "level": [[0.0, depth]] }),
            flow.depth_at(bump::LENGTH_M),
        ),
        // A free edge is transmissive: the water standing downstream would stay. The channel
        // ends in a brink, so it runs off and the crest becomes the control.
        None => (
            json!({ "type": "free", "x": bump::LENGTH_M, "overfall": true }),
            upstream,
        ),
    };
    json!({
        "version": 1, "dimensions": 1, "duration_s": 200.0,
        "name": format!("steady flow over a bump, q {q} m2/s, {dx} m spacing (floodsph bench suite)"),
        "terrain": { "profile": { "x": xs, "z": zs } },
        "channel": { "width_m": 1.0 },
        "manning": 0.0,
        "initial_water": [ { "box": [0.0, bump::LENGTH_M], "level": start_level } ],
        "boundaries": [
            { "type": "inflow", "x": 0.0, "discharge": [[0.0, q]], "velocity_m_s": q / upstream },
            outlet
        ],
        "gauges": point_gauges(&(0..100).map(|k| 0.125 + 0.25 * k as f64).collect::<Vec<_>>()),
        "output": { "interval_s": 2.0 },
        "numerics": { "particle_spacing_m": dx,
                      "stop_when_steady": { "tolerance": 1e-4, "window_s": 20.0 } }
    })
}

fn bump_error(case: BumpCase, scenario: &Scenario, gauges: &[GaugeSeries]) -> f64 {
    let flow = case.exact();
    let xs = gauge_xs(scenario);
    let inside: Vec<usize> = (0..xs.len())
        .filter(|&k| xs[k] >= 1.0 && xs[k] <= 24.0)
        .collect();
    let sel_x: Vec<f64> = inside.iter().map(|&k| xs[k]).collect();
    let sel_g: Vec<GaugeSeries> = inside
        .iter()
        .filter_map(|&k| gauges.get(k).cloned())
        .collect();
    let mean_exact = sel_x.iter().map(|&x| flow.depth_at(x)).sum::<f64>() / sel_x.len() as f64;
    l1_depth_error(&sel_x, &sel_g, |x| flow.depth_at(x)) / mean_exact
}

fn bump_subcritical_scenario(dx: f64, _: &Path) -> anyhow::Result<Value> {
    Ok(bump_scenario(BUMP_SUBCRITICAL, dx))
}
fn bump_transcritical_scenario(dx: f64, _: &Path) -> anyhow::Result<Value> {
    Ok(bump_scenario(BUMP_TRANSCRITICAL, dx))
}
fn bump_jump_scenario(dx: f64, _: &Path) -> anyhow::Result<Value> {
    Ok(bump_scenario(BUMP_JUMP, dx))
}
fn bump_subcritical_error(s: &Scenario, g: &[GaugeSeries]) -> f64 {
    bump_error(BUMP_SUBCRITICAL, s, g)
}
fn bump_transcritical_error(s: &Scenario, g: &[GaugeSeries]) -> f64 {
    bump_error(BUMP_TRANSCRITICAL, s, g)
}
fn bump_jump_error(s: &Scenario, g: &[GaugeSeries]) -> f64 {
    bump_error(BUMP_JUMP, s, g)
}

const GVF_METRIC: &str = "Table 5's Error d = max |d − d_sa| / d_sa at the gauges, median over the outputs of the last quarter of the run";

/// The median over the last quarter's outputs: M2 never becomes steady (its last stations swing
/// as particles leave at the control), and one output may fall anywhere in a swing.
fn gvf_error(case: &floodsph_cases::paper::GvfCase, s: &Scenario, g: &[GaugeSeries]) -> f64 {
    use floodsph_cases::metrics::errors_over_the_last_part;
    let sa = floodsph_cases::reference_profile(case);
    let over = errors_over_the_last_part(s, g, &sa, (0.0, case.length_m));
    median(&over.iter().map(|e| e.depth).collect::<Vec<_>>())
}

fn m1_1d_scenario(dx: f64, dir: &Path) -> anyhow::Result<Value> {
    Ok(with_spacing(
        scenario_file(dir, "paper_m1_1d_100m.json")?,
        dx,
    ))
}
fn m2_1d_scenario(dx: f64, dir: &Path) -> anyhow::Result<Value> {
    Ok(with_spacing(
        scenario_file(dir, "paper_m2_1d_100m.json")?,
        dx,
    ))
}
fn m1_2d_scenario(dx: f64, dir: &Path) -> anyhow::Result<Value> {
    Ok(with_spacing(
        scenario_file(dir, "paper_m1_2d_100m.json")?,
        dx,
    ))
}
fn m2_2d_scenario(dx: f64, dir: &Path) -> anyhow::Result<Value> {
    Ok(with_spacing(
        scenario_file(dir, "paper_m2_2d_100m.json")?,
        dx,
    ))
}
fn m1_1d_error(s: &Scenario, g: &[GaugeSeries]) -> f64 {
    gvf_error(&floodsph_cases::paper::M1_1D, s, g)
}
fn m2_1d_error(s: &Scenario, g: &[GaugeSeries]) -> f64 {
    gvf_error(&floodsph_cases::paper::M2_1D, s, g)
}
fn m1_2d_error(s: &Scenario, g: &[GaugeSeries]) -> f64 {
    gvf_error(&floodsph_cases::paper::M1_2D, s, g)
}
fn m2_2d_error(s: &Scenario, g: &[GaugeSeries]) -> f64 {
    gvf_error(&floodsph_cases::paper::M2_2D, s, g)
}
fn ea3_scenario(dx: f64, dir: &Path) -> anyhow::Result<Value> {
    Ok(with_spacing(scenario_file(dir, "ea3_hydrograph.json")?, dx))
}
fn ea2_scenario(dx: f64, dir: &Path) -> anyhow::Result<Value> {
    Ok(with_spacing(scenario_file(dir, "ea2_hydrograph.json")?, dx))
}

// --- the runner -----------------------------------------------------------------------------

/// One run of one binary at one spacing.
#[derive(Debug, Clone)]
struct Measured {
    spacing_m: f64,
    wall_s: f64,
    particles_max: u64,
    steps: u64,
    particle_steps_per_s: f64,
    peak_rss_bytes: Option<u64>,
    /// CPU time of the run's process, all threads, user + system (s).
    cpu_s: f64,
    status: String,
    volume_error_pct: f64,
    /// None until computed (a Finest reference needs every run first).
    error: Option<f64>,
    gauges: Vec<GaugeSeries>,
    scenario: Scenario,
}

/// A run that did not finish: its message.
type RunResult = Result<Measured, String>;

/// Run `bin run FILE` and read what it wrote.
fn run_once(
    bin: &Path,
    scenario_path: &Path,
    out: &Path,
    dx: f64,
    scenario: &Scenario,
    settings: &Settings,
) -> RunResult {
    let (threads, timeout) = (settings.threads, settings.timeout_s);
    let _ = std::fs::remove_dir_all(out);
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let stderr_path = out.join("stderr.txt");
    let stderr = std::fs::File::create(&stderr_path).map_err(|e| e.to_string())?;
    let mut child = Command::new(bin)
        .arg("run")
        .arg(scenario_path)
        .arg("--out")
        .arg(out)
        .arg("--threads")
        .arg(threads.to_string())
        .arg("--quiet")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .map_err(|e| format!("starting {}: {e}", bin.display()))?;
    let usage =
        wait_with_usage(&mut child, timeout).map_err(|e| format!("waiting for the run: {e}"))?;
    if usage.timed_out {
        return Err(format!(
            "stopped after the {} s timeout",
            timeout.unwrap_or_default()
        ));
    }
    if !usage.success {
        let text = std::fs::read_to_string(&stderr_path).unwrap_or_default();
        let last = text.lines().last().unwrap_or("").trim().to_string();
        return Err(format!("exit {}: {last}", usage.code));
    }
    let summary: Value = std::fs::read_to_string(out.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .ok_or("no readable summary.json")?;
    let gauges = std::fs::read_to_string(out.join("gauges.csv"))
        .map_err(|e| format!("gauges.csv: {e}"))
        .and_then(|t| read_gauges_csv(&t))?;
    let num = |p: &str| {
        summary
            .pointer(p)
            .and_then(Value::as_f64)
            .unwrap_or(f64::NAN)
    };
    Ok(Measured {
        spacing_m: dx,
        wall_s: num("/wall_s"),
        particles_max: summary
            .get("particles_max")
            .or_else(|| summary.get("particles_final"))
            .and_then(Value::as_u64)
            .unwrap_or(0),
        steps: summary.get("steps").and_then(Value::as_u64).unwrap_or(0),
        particle_steps_per_s: num("/particle_steps_per_s"),
        peak_rss_bytes: usage.peak_rss_bytes,
        cpu_s: usage.cpu_s,
        status: summary["status"].as_str().unwrap_or("?").to_string(),
        volume_error_pct: num("/volume/error_pct"),
        error: None,
        gauges,
        scenario: scenario.clone(),
    })
}

/// How a child process ended, and what it used.
struct Usage {
    timed_out: bool,
    success: bool,
    code: i32,
    cpu_s: f64,
    peak_rss_bytes: Option<u64>,
}

/// Reap `child` with wait4(2): its exit status and CPU time. The peak resident set is the
/// child's own VmHWM, read from /proc/PID/status every 10 ms while it runs (the last reading
/// before it exits): wait4's ru_maxrss cannot be used, Linux carries the parent's peak over
/// into it at exec, so it reported the suite's own growing footprint.
fn wait_with_usage(
    child: &mut std::process::Child,
    timeout_s: Option<f64>,
) -> std::io::Result<Usage> {
    let pid = child.id() as libc::pid_t;
    let started = Instant::now();
    let mut killed = false;
    let status_file = format!("/proc/{pid}/status");
    let mut peak_rss_bytes = None;
    let mut status: libc::c_int = 0;
    // SAFETY: rusage is plain data that wait4 fills; status is a valid out-pointer; the pid is
    // our own child, not yet reaped (std's Child is not waited on anywhere else).
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let r = loop {
        let r = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut usage) };
        if r == -1 && std::io::Error::last_os_error().kind() == std::io::ErrorKind::Interrupted {
            continue;
        }
        if r == 0 {
            if let Some(b) = super::proc_status_bytes(&status_file, "VmHWM:") {
                peak_rss_bytes = Some(b);
            }
            if !killed && timeout_s.is_some_and(|t| started.elapsed().as_secs_f64() > t) {
                // Our own child, by its pid (std's kill sends SIGKILL to exactly that process).
                child.kill()?;
                killed = true;
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
            continue;
        }
        break r;
    };
    if r == -1 {
        return Err(std::io::Error::last_os_error());
    }
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    let exited = libc::WIFEXITED(status);
    Ok(Usage {
        timed_out: killed,
        success: exited && libc::WEXITSTATUS(status) == 0,
        code: if exited {
            libc::WEXITSTATUS(status)
        } else {
            -libc::WTERMSIG(status)
        },
        cpu_s: secs(usage.ru_utime) + secs(usage.ru_stime),
        peak_rss_bytes,
    })
}

/// Every run of one case by one binary, errors computed.
/// How every run of an invocation is made.
struct Settings {
    work: PathBuf,
    threads: usize,
    repeats: usize,
    timeout_s: Option<f64>,
}

fn sweep(
    case: &Case,
    bin: &Path,
    label: &str,
    spacings: &[f64],
    files: &[PathBuf],
    settings: &Settings,
) -> Vec<RunResult> {
    let (work, repeats) = (&settings.work, settings.repeats);
    let mut runs: Vec<RunResult> = Vec::new();
    for (&dx, file) in spacings.iter().zip(files) {
        let started = Instant::now();
        let text = std::fs::read_to_string(file).unwrap_or_default();
        let run = match floodsph_scenario::parse(&text) {
            Ok(scenario) => {
                let out = work.join(format!("{}_{label}_{dx}", case.name));
                let mut first = run_once(bin, file, &out, dx, &scenario, settings);
                if let Ok(m) = first.as_mut() {
                    let (mut walls, mut cpus) = (vec![m.wall_s], vec![m.cpu_s]);
                    for _ in 1..repeats {
                        if let Ok(again) = run_once(bin, file, &out, dx, &scenario, settings) {
                            walls.push(again.wall_s);
                            cpus.push(again.cpu_s);
                        }
                    }
                    m.wall_s = median(&walls);
                    m.cpu_s = median(&cpus);
                    m.particle_steps_per_s *= walls[0] / m.wall_s.max(1e-12);
                }
                first
            }
            Err(e) => Err(format!("scenario: {e}")),
        };
        let run = run.map(|mut m| {
            if let Reference::Exact(metric) = case.reference {
                m.error = Some(metric(&m.scenario, &m.gauges));
            }
            m
        });
        match &run {
            Ok(m) => eprintln!(
                "  {} {label} dx {dx}: {:.2} s wall ({:.1} s total), {} particles, {} steps, error {}",
                case.name,
                m.wall_s,
                started.elapsed().as_secs_f64(),
                m.particles_max,
                m.steps,
                m.error.map_or("(after the sweep)".into(), |e| format!("{e:.3e}"))
            ),
            Err(e) => eprintln!("  {} {label} dx {dx}: failed: {e}", case.name),
        }
        runs.push(run);
    }
    if let Reference::Finest(metric) = case.reference {
        // The finest completed run is the reference (its own error is 0 and is not plotted).
        let finest = runs
            .iter()
            .filter_map(|r| r.as_ref().ok())
            .min_by(|a, b| a.spacing_m.total_cmp(&b.spacing_m))
            .map(|m| (m.spacing_m, m.gauges.clone()));
        if let Some((dx_ref, reference)) = finest {
            for m in runs.iter_mut().flatten() {
                if m.spacing_m != dx_ref {
                    m.error = Some(metric(&m.gauges, &reference));
                }
            }
        }
    }
    runs
}

struct CaseResult<'a> {
    case: &'a Case,
    spacings: Vec<f64>,
    current: Vec<RunResult>,
    baseline: Option<Vec<RunResult>>,
}

/// (error, cost) of every run with an error; the cost is the wall time, or with `cpu` the CPU
/// time, which on a machine shared with other work is the steadier measure of a one-thread run.
fn front(runs: &[RunResult], cpu: bool) -> Vec<(f64, f64)> {
    runs.iter()
        .flatten()
        .filter_map(|m| m.error.map(|e| (e, if cpu { m.cpu_s } else { m.wall_s })))
        .filter(|(e, w)| *e > 0.0 && e.is_finite() && *w > 0.0)
        .collect()
}

fn order_of(runs: &[RunResult]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = runs
        .iter()
        .flatten()
        .filter_map(|m| m.error.map(|e| (m.spacing_m, e)))
        .collect();
    convergence_order(&pts)
}

pub fn run(args: &SuiteArgs) -> anyhow::Result<()> {
    if args.list {
        for c in CASES {
            println!(
                "{:20} quick {:?}  default {:?}  --full adds {:?}  {}",
                c.name, c.quick, c.default, c.full, c.title
            );
        }
        return Ok(());
    }
    if args.threads == 0 {
        bail!("--threads: must be at least 1");
    }
    for name in &args.only {
        if !CASES.iter().any(|c| c.name == name) {
            let names: Vec<&str> = CASES.iter().map(|c| c.name).collect();
            bail!("--only: no case {name:?} (cases: {})", names.join(", "));
        }
    }
    let bin = std::env::current_exe().context("finding this binary")?;
    let scenarios = floodsph_cases::scenarios_dir();
    let work = args
        .work
        .clone()
        .unwrap_or_else(|| std::env::temp_dir().join("floodsph-bench-suite"));
    std::fs::create_dir_all(&work).with_context(|| format!("creating {}", work.display()))?;
    let settings = Settings {
        work: work.clone(),
        threads: args.threads,
        repeats: args.repeats.max(1),
        timeout_s: args.timeout_s,
    };
    let load_before = super::load_average();
    let started = Instant::now();
    let mut results = Vec::new();
    for case in CASES {
        if !args.only.is_empty() && !args.only.iter().any(|n| n == case.name) {
            continue;
        }
        let spacings = case.spacings(args);
        if spacings.is_empty() {
            continue;
        }
        eprintln!("{}: spacings {spacings:?}", case.name);
        let (mut files, mut current_files) = (Vec::new(), Vec::new());
        for &dx in &spacings {
            let mut v = (case.scenario)(dx, &scenarios)
                .with_context(|| format!("{} at {dx} m", case.name))?;
            let path = write_scenario(&work.join(format!("{}_{dx}.json", case.name)), &v)?;
            files.push(path.clone());
            if case.options.is_empty() {
                current_files.push(path);
                continue;
            }
            for &(key, value) in case.options {
                v["numerics"][key] = json!(value);
            }
            let name = format!("{}_{dx}_current.json", case.name);
            current_files.push(write_scenario(&work.join(name), &v)?);
        }
        let current = sweep(case, &bin, "current", &spacings, &current_files, &settings);
        let baseline = match (&args.baseline_bin, case.closed) {
            (Some(b), true) => Some(sweep(case, b, "baseline", &spacings, &files, &settings)),
            _ => None,
        };
        results.push(CaseResult {
            case,
            spacings,
            current,
            baseline,
        });
    }
    let total_s = started.elapsed().as_secs_f64();
    let load_after = super::load_average();
    let out = match &args.out {
        Some(out) => out.clone(),
        None if args.quick || !args.only.is_empty() => work.clone(),
        None => PathBuf::from("docs"),
    };
    let plots = out.join("speed-vs-error");
    std::fs::create_dir_all(&plots).with_context(|| format!("creating {}", plots.display()))?;
    for r in &results {
        plot_front(&plots.join(format!("{}.svg", r.case.name)), r, args)?;
    }
    let md = markdown(&results, args, total_s, &load_before, &load_after)?;
    let path = out.join("speed-vs-error.md");
    std::fs::write(&path, md).with_context(|| format!("writing {}", path.display()))?;
    eprintln!("wrote {} ({total_s:.0} s)", path.display());
    Ok(())
}

fn cell_error(m: &Measured) -> String {
    match m.error {
        Some(e) => format!("{e:.3e}"),
        None => "reference".into(),
    }
}

fn rows(md: &mut String, label: &str, runs: &[RunResult], spacings: &[f64]) -> std::fmt::Result {
    for (run, dx) in runs.iter().zip(spacings) {
        match run {
            Ok(m) => writeln!(
                md,
                "| {label} | {dx} | {} | {} | {:.2} | {:.2} | {:.3e} | {} | {} | {:.1e} | {} |",
                m.particles_max,
                m.steps,
                m.wall_s,
                m.cpu_s,
                m.particle_steps_per_s,
                m.peak_rss_bytes
                    .map_or("?".into(), |b| format!("{:.1}", b as f64 / 1048576.0)),
                m.status,
                m.volume_error_pct,
                cell_error(m)
            )?,
            Err(e) => writeln!(
                md,
                "| {label} | {dx} | | | | | | | failed: {} | | |",
                e.replace('|', "/")
            )?,
        }
    }
    Ok(())
}

fn markdown(
    results: &[CaseResult],
    args: &SuiteArgs,
    total_s: f64,
    load_before: &str,
    load_after: &str,
) -> anyhow::Result<String> {
    let mut md = String::new();
    let mut command = String::from("floodsph bench suite");
    if args.quick {
        command += " --quick";
    }
    if args.full {
        command += " --full";
    }
    if !args.only.is_empty() {
        command += &format!(" --only {}", args.only.join(","));
    }
    if args.threads != 1 {
        command += &format!(" --threads {}", args.threads);
    }
    if args.repeats > 1 {
        command += &format!(" --repeats {}", args.repeats);
    }
    if let Some(t) = args.timeout_s {
        command += &format!(" --timeout-s {t}");
    }
    if args.baseline_bin.is_some() {
        command += &format!(
            " --baseline-bin BIN --baseline-label {}",
            args.baseline_label
        );
    }
    writeln!(md, "# Speed against error\n")?;
    writeln!(md, "{}", PREAMBLE)?;
    writeln!(
        md,
        "This run: `{command}`, commit {}, {} solver thread(s) per run, {:.0} s in all; load average (1, 5, 15 min) {load_before} before and {load_after} after.\n",
        super::commit(),
        args.threads,
        total_s
    )?;
    writeln!(md, "## Summary\n")?;
    writeln!(
        md,
        "| case | metric | spacings run (m) | finest error | observed order | {} at equal error |",
        if args.baseline_bin.is_some() {
            format!("speed-up over {}", args.baseline_label)
        } else {
            "speed-up over the baseline".into()
        }
    )?;
    writeln!(md, "|---|---|---|---|---|---|")?;
    for r in results {
        let finest = r
            .current
            .iter()
            .flatten()
            .filter_map(|m| m.error.map(|e| (m.spacing_m, e)))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map_or("–".into(), |(dx, e)| format!("{e:.2e} ({dx} m)"));
        let order = order_of(&r.current).map_or("–".into(), |p| format!("{p:.2}"));
        let speedup = match &r.baseline {
            None => "not run".to_string(),
            Some(b) => {
                let range = |cpu: bool| {
                    let s = speedup_at_equal_error(&front(b, cpu), &front(&r.current, cpu));
                    let (lo, hi) = s.iter().fold((f64::INFINITY, 0.0f64), |(a, b), (_, r)| {
                        (a.min(*r), b.max(*r))
                    });
                    (s.len(), lo, hi)
                };
                let ((k, lo, hi), (_, clo, chi)) = (range(false), range(true));
                if k == 0 {
                    "fronts do not overlap in error".into()
                } else {
                    format!("{lo:.2}x .. {hi:.2}x wall, {clo:.2}x .. {chi:.2}x CPU ({k} points)")
                }
            }
        };
        let spacings: Vec<String> = r.spacings.iter().map(|s| s.to_string()).collect();
        writeln!(
            md,
            "| [{}](#{}) | {} | {} | {finest} | {order} | {speedup} |",
            r.case.name,
            r.case.name.replace('_', "-"),
            r.case.metric.replace('|', "\\|"),
            spacings.join(", ")
        )?;
    }
    writeln!(md)?;
    for r in results {
        let c = r.case;
        writeln!(md, "## {}\n", c.name)?;
        writeln!(
            md,
            "{}. Reference: {}. Metric: {}.\n",
            c.title,
            c.reference_text,
            c.metric.replace('|', "\\|")
        )?;
        writeln!(
            md,
            "| version | spacing (m) | particles (max) | steps | wall (s) | CPU (s) | particle-steps/s | peak memory (MiB) | status | volume error (%) | error |"
        )?;
        writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|")?;
        rows(&mut md, "current", &r.current, &r.spacings)?;
        if let Some(b) = &r.baseline {
            rows(&mut md, &args.baseline_label, b, &r.spacings)?;
        }
        writeln!(md)?;
        let order = order_of(&r.current)
            .map_or("– (fewer than two errors)".into(), |p| format!("{p:.2}"));
        write!(
            md,
            "Observed order (least-squares slope of ln error against ln spacing): current {order}"
        )?;
        if let Some(b) = &r.baseline {
            let ob = order_of(b).map_or("–".into(), |p| format!("{p:.2}"));
            write!(md, ", {} {ob}", args.baseline_label)?;
            for (cpu, what) in [(false, "Wall"), (true, "CPU")] {
                let s = speedup_at_equal_error(&front(b, cpu), &front(&r.current, cpu));
                if !s.is_empty() {
                    let list: Vec<String> = s
                        .iter()
                        .map(|(e, x)| format!("{x:.2}x at {e:.2e}"))
                        .collect();
                    write!(
                        md,
                        ". {what} time of {} / current at equal error: {}",
                        args.baseline_label,
                        list.join(", ")
                    )?;
                }
            }
        }
        writeln!(md, ".\n")?;
        let left = c.left_out(args);
        if !left.is_empty() {
            writeln!(
                md,
                "Not run by this invocation: spacings {left:?} m (`floodsph bench suite --only {}{}`).\n",
                c.name,
                if c.full.iter().any(|s| left.contains(s)) { " --full" } else { "" }
            )?;
        }
        writeln!(md, "![{}](speed-vs-error/{}.svg)\n", c.name, c.name)?;
    }
    let skipped: Vec<&str> = CASES
        .iter()
        .filter(|c| !results.iter().any(|r| r.case.name == c.name))
        .map(|c| c.name)
        .collect();
    if !skipped.is_empty() {
        writeln!(
            md,
            "Cases not run by this invocation: {} (`floodsph bench suite --only NAME`, `--list` shows their spacings).",
            skipped.join(", ")
        )?;
    }
    Ok(md)
}

const PREAMBLE: &str = "Generated by `floodsph bench suite` (src/bench/suite.rs: one table of \
cases, one shared runner; `floodsph bench suite --list` shows the cases and their spacings). \
For each case and particle spacing the suite writes a scenario file (generated, or a file of \
`scenarios/` with `numerics.particle_spacing_m` overridden) and runs it as a subprocess, \
`floodsph run FILE --out DIR --threads N --quiet`, of this very binary and, with \
`--baseline-bin`, of an earlier binary on the same file (closed-domain cases only: the first \
landed version refuses open boundaries). Both are measured the same way: wall time, steps and \
particle-steps/s from the run's summary.json (the solver's own clock: set-up and stepping, \
no file writing; with `--repeats N` the median of N runs), CPU time from wait4(2), peak memory \
(the child's VmHWM, its peak resident set, polled every 10 ms), the error from its gauges.csv with the metric \
named per case. The reference is an exact solution where there is one (Ritter, Stoker, water \
at rest, Bernoulli and Rankine–Hugoniot over the bump, the GVF profile of M1/M2) and otherwise \
the finest run of the sweep (EA tests 2 and 3), which then has no error of its own and is not \
plotted. Each plot is a case's speed–error front: error against wall time, log–log, one point \
per spacing, labelled with the spacing; a baseline's front is on the same plot. The observed \
order is the least-squares slope of ln(error) against ln(spacing); the speed-up at equal error \
is the baseline's wall time, interpolated log–log along its front at the current run's error, \
over the current run's wall time (only where the current error lies within the baseline \
front's range); the same is given with CPU times, which for a one-thread run are what its wall \
time would be on a core of its own, and so the steadier figure on a machine shared with other \
work.\n";

// --- plots ----------------------------------------------------------------------------------

fn plot_front(path: &Path, r: &CaseResult, args: &SuiteArgs) -> anyhow::Result<()> {
    // (label, points (wall, error, spacing)) per front.
    type Front = (String, Vec<(f64, f64, f64)>);
    let mut fronts: Vec<Front> = Vec::new();
    let points = |runs: &[RunResult]| -> Vec<(f64, f64, f64)> {
        let mut p: Vec<(f64, f64, f64)> = runs
            .iter()
            .flatten()
            .filter_map(|m| m.error.map(|e| (m.wall_s, e, m.spacing_m)))
            .filter(|(w, e, _)| *w > 0.0 && *e > 0.0 && w.is_finite() && e.is_finite())
            .collect();
        p.sort_by(|a, b| a.0.total_cmp(&b.0));
        p
    };
    fronts.push((format!("current ({})", super::commit()), points(&r.current)));
    if let Some(b) = &r.baseline {
        fronts.push((args.baseline_label.clone(), points(b)));
    }
    let all: Vec<&(f64, f64, f64)> = fronts.iter().flat_map(|f| &f.1).collect();
    let (mut x0, mut x1, mut y0, mut y1) = all.iter().fold(
        (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64),
        |(a, b, c, d), p| (a.min(p.0), b.max(p.0), c.min(p.1), d.max(p.1)),
    );
    if all.is_empty() {
        (x0, x1, y0, y1) = (0.1, 1.0, 0.1, 1.0);
    }
    // Pad a factor around the data on both log axes.
    // Log–log on linear axes of log10 values (plotters' log axes label only whole decades,
    // and a front often spans less than one): pad a factor 1.5 around the data.
    let pad = 1.5f64.log10();
    let (x0, x1) = (x0.log10() - pad, x1.log10() + pad);
    let (y0, y1) = (y0.log10() - pad, y1.log10() + pad);
    let root = SVGBackend::new(path, (800, 500)).into_drawing_area();
    let err = |e: &dyn std::fmt::Display| anyhow::anyhow!("drawing {}: {e}", path.display());
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut ch = ChartBuilder::on(&root)
        .caption(r.case.title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| err(&e))?;
    ch.configure_mesh()
        .x_desc("wall time (s)")
        .y_desc(r.case.metric)
        .x_labels(8)
        .y_labels(8)
        .y_label_formatter(&|v| format!("{:.1e}", 10f64.powf(*v)))
        .x_label_formatter(&|v| format!("{:.3}", 10f64.powf(*v)))
        .draw()
        .map_err(|e| err(&e))?;
    for (k, (label, pts)) in fronts.into_iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        ch.draw_series(LineSeries::new(
            pts.iter().map(|p| (p.0.log10(), p.1.log10())),
            color.stroke_width(2),
        ))
        .map_err(|e| err(&e))?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        ch.draw_series(
            pts.iter()
                .map(|p| Circle::new((p.0.log10(), p.1.log10()), 4, color.filled())),
        )
        .map_err(|e| err(&e))?;
        ch.draw_series(pts.iter().map(|p| {
            Text::new(
                format!("{} m", p.2),
                (p.0.log10(), p.1.log10()),
                ("sans-serif", 12).into_font().color(&BLACK),
            )
        }))
        .map_err(|e| err(&e))?;
    }
    ch.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
