//! `floodsph report [--quick] --out DIR`: runs the cases of the SPH-SWE paper (CASES.md) from
//! `scenarios/`, and writes `DIR/paper-cases.md` (our figures next to the paper's: Table 5
//! errors, Table 6 volume loss, particles and run time) with SVG plots in `DIR/paper-cases/`.
//!
//! The reference solutions and metrics are in `floodsph-cases`; this module only runs, tabulates
//! and draws. A case that fails (diverges, or is refused) is reported as such, never dropped.

use anyhow::Context;
use floodsph_cases::channel_fv;
use floodsph_cases::ea::{self, TEST2_POINT_BED_M, TEST3_TROUGH_BED_M};
use floodsph_cases::metrics::{self, stations_from_gauges};
use floodsph_cases::paper::{self, GvfCase, TABLE5};
use floodsph_cases::waves::{
    loop_width_m, peak, rating_curve, ATTENUATION, ATTENUATION_CHANNEL, TRANSLATION,
    TRANSLATION_CHANNEL,
};
use floodsph_cases::{
    inflow_volume_m3, load_scenario, profile_errors, reference_profile, ProfileErrors,
};
use floodsph_scenario::Prepared;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// Only the cases that take seconds to minutes (1D and 2D 100 m profiles, EA test 3 at 2 m).
    #[arg(long)]
    quick: bool,
    /// Output folder: paper-cases.md and paper-cases/*.svg are written there.
    #[arg(long, default_value = "docs")]
    out: PathBuf,
    /// The folder of the scenario files.
    #[arg(long, default_value = "scenarios")]
    scenarios: PathBuf,
    /// Run only the cases whose file name contains one of these (repeatable).
    #[arg(long)]
    only: Vec<String>,
    /// Solver threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Folder of the run records: each case run writes `<case>.json.gz` there (its summary and
    /// gauges, the commit, the time and the machine's load), which `--reuse` reads back. Kept
    /// in the repository by default: the 10 m profiles take an hour or more each, and a report
    /// written whole on another machine needs every case's record.
    #[arg(long, default_value = "docs/paper-cases/records")]
    runs: PathBuf,
    /// Take a case from its record in `--runs` instead of running it, where one exists: a long
    /// report can be run in parts (`--only`), then written whole. The provenance table says
    /// which commit and when each row was run.
    #[arg(long)]
    reuse: bool,
}

/// What one case's run left: enough to write its rows and plots again without re-running it.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct RunRecord {
    file: String,
    commit: String,
    started_utc: String,
    threads: usize,
    load_average_before: String,
    load_average_after: String,
    summary: floodsph_results::Summary,
    /// The gauges' series; for the steady profiles (whose rows read the outputs of the last
    /// quarter of the run, `metrics::LAST_PART`, and whose plots the last) those samples.
    gauges: Vec<floodsph_results::GaugeSeries>,
}

/// The samples of a gauge in the last [`metrics::LAST_PART`] of its run (and at least its last).
fn last_part(samples: &[floodsph_results::GaugeSample]) -> Vec<floodsph_results::GaugeSample> {
    let Some(last) = samples.last() else {
        return Vec::new();
    };
    let from = metrics::last_part_from(last.t);
    samples.iter().filter(|s| s.t >= from).copied().collect()
}

/// The record of a case in the folder of records.
fn record_path(runs: &Path, file: &str) -> PathBuf {
    runs.join(format!("{file}.gz"))
}

fn write_record(path: &Path, record: &RunRecord) -> Result<(), String> {
    use std::io::Write as _;
    let json = serde_json::to_vec(record).map_err(|e| e.to_string())?;
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    gz.write_all(&json).map_err(|e| e.to_string())?;
    let bytes = gz.finish().map_err(|e| e.to_string())?;
    std::fs::write(path, bytes).map_err(|e| e.to_string())
}

const GVF_CASES: [(&str, GvfCase, usize, bool); 6] = [
    ("paper_m1_1d_100m.json", paper::M1_1D, 0, true),
    ("paper_m2_1d_100m.json", paper::M2_1D, 1, true),
    ("paper_m1_2d_100m.json", paper::M1_2D, 2, true),
    ("paper_m2_2d_100m.json", paper::M2_2D, 3, true),
    ("paper_m1_2d_10m.json", paper::M1_2D, 4, false),
    ("paper_m2_2d_10m.json", paper::M2_2D, 5, false),
];
const WAVE_CASES: [&str; 4] = [
    "paper_wave_translation.json",
    "paper_wave_attenuation.json",
    "paper_wave_translation_free.json",
    "paper_wave_attenuation_free.json",
];
/// (file, Table 6 case, in the quick report)
const EA3_CASES: [(&str, Option<u32>, bool); 6] = [
    ("paper_ea3_case1.json", Some(1), true),
    ("paper_ea3_case2.json", Some(2), true),
    ("paper_ea3_case3.json", Some(3), false),
    ("paper_ea3_case4.json", Some(4), true),
    ("paper_ea3_case5.json", Some(5), true),
    ("ea3_hydrograph.json", None, true),
];
const EA2_CASES: [(&str, Option<u32>); 5] = [
    ("paper_ea2_case6.json", Some(6)),
    ("paper_ea2_case7.json", Some(7)),
    ("paper_ea2_case8.json", Some(8)),
    ("paper_ea2_case9.json", Some(9)),
    ("ea2_hydrograph.json", None),
];
/// Width of the wave channel (m): the 2D point gauges' discharge is width x depth x vx.
const WAVE_WIDTH_M: f64 = 60.0;
/// Cell size of the finite-volume reference of the wave cases (m): within 0.8 % of 5 m cells at
/// the last station (crates/cases tests).
const REFERENCE_CELL_M: f64 = 2.5;

/// What the report reads of a run: the solver's summary and gauges.
struct CaseOutput {
    summary: floodsph_results::Summary,
    gauges: Vec<floodsph_results::GaugeSeries>,
}

/// One case's run: what it produced, or why it did not.
struct CaseRun {
    file: &'static str,
    result: Result<(Prepared, CaseOutput), String>,
}

impl CaseRun {
    fn ok(&self) -> Option<(&Prepared, &CaseOutput)> {
        self.result.as_ref().ok().map(|(p, o)| (p, o))
    }
}

/// The provenance of one row: where its run came from.
struct Provenance {
    file: &'static str,
    commit: String,
    started_utc: String,
    threads: usize,
    load: String,
    reused: bool,
}

fn now_utc() -> String {
    let ms = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64);
    floodsph_results::rfc3339(ms)
}

fn read_record(path: &Path) -> Option<RunRecord> {
    let file = std::fs::File::open(path).ok()?;
    match serde_json::from_reader(std::io::BufReader::new(flate2::read::GzDecoder::new(file))) {
        Ok(r) => Some(r),
        Err(e) => {
            eprintln!(
                "  {}: not a run record ({e}): running the case",
                path.display()
            );
            None
        }
    }
}

pub fn run(args: ReportArgs) -> anyhow::Result<()> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = args.threads {
        builder = builder.num_threads(n.max(1));
    }
    let pool = builder.build().context("starting the solver threads")?;
    let wanted = |file: &str, quick_case: bool| {
        (!args.quick || quick_case)
            && (args.only.is_empty() || args.only.iter().any(|o| file.contains(o.as_str())))
    };
    let plots = args.out.join("paper-cases");
    std::fs::create_dir_all(&plots).with_context(|| format!("creating {}", plots.display()))?;
    let started = Instant::now();
    std::fs::create_dir_all(&args.runs)
        .with_context(|| format!("creating {}", args.runs.display()))?;
    let provenance = std::cell::RefCell::new(Vec::<Provenance>::new());
    let run_one = |file: &'static str| -> CaseRun {
        let path = args.scenarios.join(file);
        let record_path = record_path(&args.runs, file);
        let prepared = load_scenario(&path).map_err(|e| format!("{}: {e}", path.display()));
        if args.reuse {
            if let Some(r) = prepared
                .is_ok()
                .then(|| read_record(&record_path))
                .flatten()
            {
                eprintln!(
                    "{file}: from {} ({}, {})",
                    record_path.display(),
                    r.commit,
                    r.started_utc
                );
                provenance.borrow_mut().push(Provenance {
                    file,
                    commit: r.commit,
                    started_utc: r.started_utc,
                    threads: r.threads,
                    load: format!("{} / {}", r.load_average_before, r.load_average_after),
                    reused: true,
                });
                let output = CaseOutput {
                    summary: r.summary,
                    gauges: r.gauges,
                };
                return CaseRun {
                    file,
                    result: prepared.map(|p| (p, output)),
                };
            }
        }
        eprintln!("running {} ...", path.display());
        let (commit, started_utc, load_before) = (
            crate::bench::commit(),
            now_utc(),
            crate::bench::load_average(),
        );
        let t0 = Instant::now();
        let result = prepared.and_then(|p| {
            floodsph_sph::run(&p, &pool, &mut ProgressLines::every(PROGRESS_EVERY_S))
                .map(|o| {
                    (
                        p,
                        CaseOutput {
                            summary: o.summary,
                            gauges: o.gauges,
                        },
                    )
                })
                .map_err(|e| e.to_string())
        });
        let load_after = crate::bench::load_average();
        match &result {
            Ok((_, o)) => {
                eprintln!(
                    "  {}: {} s simulated in {:.1} s, {} particles, volume error {:.1e} %",
                    o.summary.status,
                    o.summary.simulated_s,
                    t0.elapsed().as_secs_f64(),
                    o.summary.particles_final,
                    o.summary.volume.error_pct
                );
                let record = RunRecord {
                    file: file.to_string(),
                    commit: commit.clone(),
                    started_utc: started_utc.clone(),
                    threads: pool.current_num_threads(),
                    load_average_before: load_before.clone(),
                    load_average_after: load_after.clone(),
                    summary: o.summary.clone(),
                    gauges: if GVF_CASES.iter().any(|c| c.0 == file) {
                        o.gauges
                            .iter()
                            .map(|g| floodsph_results::GaugeSeries {
                                name: g.name.clone(),
                                kind: g.kind,
                                samples: last_part(&g.samples),
                            })
                            .collect()
                    } else {
                        o.gauges.clone()
                    },
                };
                // A record that cannot be written costs only the reuse: say so, go on.
                if let Err(e) = write_record(&record_path, &record) {
                    eprintln!("  could not write {}: {e}", record_path.display());
                }
            }
            Err(e) => eprintln!("  failed: {e}"),
        }
        provenance.borrow_mut().push(Provenance {
            file,
            commit,
            started_utc,
            threads: pool.current_num_threads(),
            load: format!("{load_before} / {load_after}"),
            reused: false,
        });
        CaseRun { file, result }
    };

    // The Markdown so far is written after every case, so that a long report that is stopped
    // still leaves what it has.
    let md_path = args.out.join("paper-cases.md");
    let save = |md: &str| {
        std::fs::write(&md_path, md).with_context(|| format!("writing {}", md_path.display()))
    };
    let mut md = String::new();
    writeln!(md, "# The cases of the SPH-SWE paper, run by floodsph\n")?;
    writeln!(
        md,
        "Generated by `floodsph report{}` ({} solver threads for the cases it runs{}). The \
         paper: Fadl-Elmola, Ciocan & Popescu, Water 13(12):1671, 2021 (SWE-SPHysics on a CPU); \
         its figures are in /work/shared/CASES.md and `crates/cases/src/paper.rs`. The scenario \
         files are in `scenarios/` (their `name` says how each case was set). Reference \
         solutions and metrics: `crates/cases`. Cases not run say so.\n",
        if args.quick { " --quick" } else { "" },
        pool.current_num_threads(),
        if args.reuse {
            "; rows from earlier runs' records where the last table says so, with their \
             commit, time, threads and the machine's load"
        } else {
            ""
        }
    )?;

    writeln!(md, "## How the cases are set\n")?;
    for line in [
        "- **M1/M2** (`paper_m{1,2}_{1d_100m,2d_100m,2d_10m}.json`): inflow of q x width at x = 0 \
         (no velocity: the engine derives the normal depth), a `level` boundary at the downstream \
         depth at x = L. Initial water: the expected profile in 1 km boxes (depth at each box's \
         centre, velocity q/d), so that the run starts near the steady state. The 2D M1 files set \
         the Wendland C2 kernel (`kernel`) at `smoothing_ratio` 2.4 (the case gives none): where \
         the water deepens toward the 5 m stage the particles, entering in rows, are packed up \
         to 2.5 times closer along the channel than across it, and at the default 1.2 a \
         transverse mode of that lattice grows from round-off until the rows break up (the \
         cross-channel noise the paper blames on its walls). The cubic spline at 1.6 held at \
         100 m, but in the long 10 m run its particles paired up, the lattice next to the level \
         edge broke up and the edge stood up to 1 m over its stage (Error d 2.57e-1); the \
         Wendland kernel does not pair. M2's water thins downstream, its lattice is not \
         compressed, and its files keep the cubic spline at 1.2. With the cubic spline at 100 m \
         (commit cf477f1), Error d / vx / vy at ratios 1.2, 1.4, 1.6, 1.8 and 2.0: M1 0.195 / 9.7e-2 / 6.0e-2 (never steady), 1.2e-2 / 2.5e-3 / 1e-12, 5.9e-3 / \
         1.7e-3 / 1e-9, 6.3e-3 / 1.1e-3 / 6e-10, 5.5e-3 / 1.5e-3 / 2e-12; M2 1.9e-2 / 1.8e-2 / \
         2e-15, 2.7e-2 / 2.1e-2 / 2e-12, 1.7e-2 / 3.1e-2 / 8e-11, 2.9e-2 / 3.2e-2 / 8e-14, \
         2.6e-2 / 3.6e-2 / 1e-15.",
        "- **Waves** (`paper_wave_*.json`): 2D, 15 km x 60 m, 10 m spacing; the paper gives the \
         hydrographs only as figures: a linear rise from the base flow to the peak at half the \
         time base and a linear fall back. Downstream a constant outflow at the base flow (as the \
         paper) or a free outflow (`*_free.json`). Initial water: normal depth for the base flow, \
         moving at its velocity.",
        "- **EA test 3** cases 1–5 (`paper_ea3_case*.json`): the inflow velocity of Table 3 held \
         constant while water enters, so the inflow depth follows the discharge and peaks at the \
         table's depth. Case 4 used particle splitting in the paper; splitting is not implemented \
         here: case 4 runs at 5 m spacing without splitting. `ea3_hydrograph.json`: the discharge \
         only, as a user would give it.",
        "- **EA test 2** cases 6–9 (`paper_ea2_case*.json`): as test 3. Case 7's depth x velocity \
         (0.75 x 2.67 = 2.0 m²/s) carries the 20 m³/s peak over 10 m, not 100 m: its inflow \
         segment is y = 1990..2000 m (our reading). `ea2_hydrograph.json`: the discharge only.",
        "- **Terrain of the EA tests**: the EA DEMs extend beyond the modelled areas (test 3: \
         x from −50, y from −20; test 2: 200 m on every side). `ascii_grid_file` cannot clip, so \
         `scenarios/ea/` holds the DEMs cut to the modelled areas (whole cells, values \
         unchanged): test 3 0..300 x 0..100 m, test 2 0..2000 x 0..2000 m (gzipped).",
    ] {
        writeln!(md, "{line}")?;
    }
    writeln!(md)?;

    // ---- A: steady profiles ----
    writeln!(md, "## A. Steady M1 and M2 profiles (Table 5)\n")?;
    writeln!(
        md,
        "Errors over every gauge along the channel (1D: every 100 m; 2D: every 100 m (Δx 100 m) \
         or 50 m (Δx 10 m) on 3 or 5 lines across), against the RK4 integration of \
         dd/dx = (S0 − Sf)/(1 − Fr²) from the downstream depth, at the run's last output. \
         Error d = max |d − d_sa|/d_sa, Error vx = max |vx − vx_sa|/√(g d_sa), \
         Error vy = max |vy|/√(g d_sa). A run that does not become steady (status `completed`, \
         not `steady`) keeps moving: M2's last stations before its near-critical control swing \
         as each particle leaves, and one output can fall anywhere in a swing. The columns \
         \"last quarter\" give the median and the maximum of the same errors over every output \
         in the last quarter of the simulated time (from the run's record; \"–\" for a record \
         that kept the last output only).\n"
    )?;
    writeln!(
        md,
        "| case | Error d ours | last quarter: median, max | paper | Error vx ours | last quarter: median, max | paper | Error vy ours | paper | where (x of max d, vx) | status | simulated (s) | wall (s) | volume error (%) |"
    )?;
    writeln!(
        md,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    )?;
    let mut gvf_figs = vec![];
    for (file, case, row, quick_case) in GVF_CASES {
        let t5 = TABLE5[row];
        let paper_vy = t5.vy.map_or("–".to_string(), |v| format!("{v:.2e}"));
        if !wanted(file, quick_case) {
            writeln!(
                md,
                "| {} | not run | | {:.2e} | | | {:.2e} | | {paper_vy} | | | | | |",
                t5.label, t5.depth, t5.vx
            )?;
            continue;
        }
        let r = run_one(file);
        match r.ok() {
            Some((p, o)) => {
                let sa = reference_profile(&case);
                let stations = stations_from_gauges(&p.scenario, &o.gauges);
                let e = profile_errors(&stations, &sa, (0.0, case.length_m));
                let over = metrics::errors_over_the_last_part(
                    &p.scenario,
                    &o.gauges,
                    &sa,
                    (0.0, case.length_m),
                );
                let spread = |pick: fn(&ProfileErrors) -> f64| {
                    if over.len() < 2 {
                        return "–".to_string();
                    }
                    let (median, max) =
                        metrics::median_and_max(&over.iter().map(pick).collect::<Vec<_>>());
                    format!("{median:.2e}, {max:.2e} ({} outputs)", over.len())
                };
                let (spread_d, spread_vx) = (spread(|e| e.depth), spread(|e| e.vx));
                let s = &o.summary;
                let vy = if case.dimensions == 1 {
                    "–".to_string()
                } else {
                    format!("{:.2e}", e.vy)
                };
                writeln!(
                    md,
                    "| {} | {:.2e} | {spread_d} | {:.2e} | {:.2e} | {spread_vx} | {:.2e} | {vy} | {paper_vy} | {:.0} m, {:.0} m | {} | {} | {:.1} | {:.1e} |",
                    t5.label, e.depth, t5.depth, e.vx, t5.vx, e.at_x[0], e.at_x[1], s.status, s.simulated_s, s.wall_s, s.volume.error_pct
                )?;
                let name = file.trim_end_matches(".json");
                let sa_curve: Vec<(f64, f64)> =
                    sa.x.iter()
                        .zip(&sa.depth)
                        .step_by(20)
                        .map(|(&x, &d)| (x, d))
                        .collect();
                let sph: Vec<(f64, f64)> = stations.iter().map(|s| (s.x, s.depth)).collect();
                chart(
                    &plots.join(format!("{name}.svg")),
                    &format!(
                        "{} {}D, Δx {} m: depth at t = {} s",
                        case.profile, case.dimensions, s.particle_spacing_m, s.simulated_s
                    ),
                    "x (m)",
                    "depth (m)",
                    vec![
                        Curve::line("semi-analytical (RK4)", sa_curve),
                        Curve::points("SPH (gauges)", sph),
                    ],
                )?;
                gvf_figs.push(name.to_string());
            }
            None => {
                let e = r.result.as_ref().err().cloned().unwrap_or_default();
                writeln!(
                    md,
                    "| {} | failed: {e} | | {:.2e} | | | {:.2e} | | {paper_vy} | | | | | |",
                    t5.label, t5.depth, t5.vx
                )?;
            }
        }
        save(&md)?;
    }
    writeln!(md)?;
    for name in gvf_figs {
        writeln!(md, "![{name}](paper-cases/{name}.svg)\n")?;
    }

    // ---- C and D: EA tests, Table 6 ----
    writeln!(md, "## C, D. Environment Agency tests 3 and 2 (Table 6)\n")?;
    writeln!(
        md,
        "Volume lost = 100 x (∫Q dt − volume gained in the domain) / ∫Q dt (the domain is closed but \
         for the inflow). Speed-up = the paper's run time / ours (different CPUs: theirs is not \
         stated beyond \"a CPU\"; ours is this machine with the threads above).\n"
    )?;
    writeln!(md, "| case | file | volume lost ours (%) | paper | particles at the end ours | paper | run time ours (s) | paper | speed-up | status |")?;
    writeln!(md, "|---|---|---|---|---|---|---|---|---|---|")?;
    let mut ea3_runs = vec![];
    for (file, case, quick_case) in EA3_CASES {
        let r = if wanted(file, quick_case) {
            Some(run_one(file))
        } else {
            None
        };
        table6_row(&mut md, file, case, r.as_ref())?;
        save(&md)?;
        if let Some(r) = r {
            ea3_runs.push(r);
        }
    }
    let mut ea2_runs = vec![];
    for (file, case) in EA2_CASES {
        let r = if wanted(file, false) {
            Some(run_one(file))
        } else {
            None
        };
        table6_row(&mut md, file, case, r.as_ref())?;
        save(&md)?;
        if let Some(r) = r {
            ea2_runs.push(r);
        }
    }
    writeln!(md)?;

    // EA test 3: the troughs.
    if !ea3_runs.is_empty() {
        writeln!(md, "### EA test 3: levels in the troughs (P1 = (150, 50), P2 = (250, 50); bed {TEST3_TROUGH_BED_M} m, crest {} m)\n", ea::TEST3_CREST_M)?;
        writeln!(md, "| file | P1 wet from (s) | P1 max level (m) | P1 at 900 s | P2 wet from (s) | P2 max level (m) | P2 at 900 s |")?;
        writeln!(md, "|---|---|---|---|---|---|---|")?;
        let mut by_point: [Vec<Curve>; 2] = [vec![], vec![]];
        for r in &ea3_runs {
            let Some((_, o)) = r.ok() else { continue };
            let mut cells = vec![];
            for (k, (name, _, _)) in ea::TEST3_POINTS.iter().enumerate() {
                let Some(g) = o.gauges.iter().find(|g| g.name == *name) else {
                    continue;
                };
                let levels: Vec<(f64, Option<f64>)> =
                    g.samples.iter().map(|s| (s.t, s.level)).collect();
                let wet = ea::first_wet(&levels, TEST3_TROUGH_BED_M, 0.01);
                let max = g
                    .samples
                    .iter()
                    .filter_map(|s| s.level)
                    .fold(f64::NAN, f64::max);
                let last = g.samples.last().and_then(|s| s.level);
                cells.push(format!(
                    "{} | {} | {}",
                    wet.map_or("dry".into(), |t| format!("{t:.0}")),
                    if max.is_nan() {
                        "–".into()
                    } else {
                        format!("{max:.3}")
                    },
                    last.map_or("dry".into(), |z| format!("{z:.3}"))
                ));
                by_point[k].push(Curve::line(
                    r.file.trim_end_matches(".json"),
                    g.samples
                        .iter()
                        .map(|s| (s.t, s.level.unwrap_or(TEST3_TROUGH_BED_M)))
                        .collect(),
                ));
            }
            writeln!(md, "| {} | {} |", r.file, cells.join(" | "))?;
        }
        // Convergence with spacing: case 1 (2 m) against case 3 (0.5 m), same inflow.
        let final_level = |file: &str, point: &str| {
            ea3_runs
                .iter()
                .find(|r| r.file == file)
                .and_then(|r| r.ok())
                .and_then(|(_, o)| o.gauges.iter().find(|g| g.name == point))
                .and_then(|g| g.samples.last())
                .and_then(|s| s.level)
        };
        let diffs: Vec<String> = ea::TEST3_POINTS
            .iter()
            .filter_map(|(name, _, _)| {
                let coarse = final_level("paper_ea3_case1.json", name)?;
                let fine = final_level("paper_ea3_case3.json", name)?;
                Some(format!("{name} {:+.1} cm", 100.0 * (coarse - fine)))
            })
            .collect();
        if !diffs.is_empty() {
            writeln!(
                md,
                "\nConvergence with spacing (the issue's bound: 2 m against 1 m within 1 cm): the \
                 final levels of case 1 (2 m) minus those of case 3 (0.5 m, the same inflow): {}.",
                diffs.join(", ")
            )?;
        }
        for (k, curves) in by_point.into_iter().enumerate() {
            let name = ea::TEST3_POINTS[k].0;
            chart(
                &plots.join(format!("ea3_{name}.svg")),
                &format!("EA test 3: level at {name} (bed where dry)"),
                "t (s)",
                "level (m)",
                curves,
            )?;
            writeln!(md, "\n![EA test 3 {name}](paper-cases/ea3_{name}.svg)")?;
        }
        writeln!(md)?;
    }
    // EA test 2: the 16 points.
    if !ea2_runs.is_empty() {
        writeln!(
            md,
            "### EA test 2: depth at the 16 points at the end (48 h)\n\n\
             Level minus the point's bed; dry where the depth is under the scenario's \
             `wet_depth_m` (1 cm: a thin film's kernel reaches a point it does not fill).\n"
        )?;
        let header: Vec<String> = (1..=16).map(|k| format!("p{k}")).collect();
        writeln!(md, "| file | {} |", header.join(" | "))?;
        writeln!(md, "|---|{}", "---|".repeat(16))?;
        for r in &ea2_runs {
            let Some((p, o)) = r.ok() else { continue };
            let wet_depth = p.scenario.output.wet_depth_m();
            let depths: Vec<String> = (1..=16)
                .map(|k| {
                    let g = o.gauges.iter().find(|g| g.name == format!("p{k}"));
                    g.and_then(|g| g.samples.last())
                        .filter(|s| s.depth.is_some_and(|d| d >= wet_depth))
                        .and_then(|s| s.level)
                        .map_or("dry".into(), |z| {
                            format!("{:.3}", z - TEST2_POINT_BED_M[k - 1])
                        })
                })
                .collect();
            writeln!(md, "| {} | {} |", r.file, depths.join(" | "))?;
            let name = r.file.trim_end_matches(".json");
            let curves: Vec<Curve> = o
                .gauges
                .iter()
                .enumerate()
                .map(|(k, g)| {
                    let bed = TEST2_POINT_BED_M.get(k).copied().unwrap_or(0.0);
                    Curve::line(
                        &g.name,
                        g.samples
                            .iter()
                            .map(|s| (s.t / 3600.0, s.level.unwrap_or(bed)))
                            .collect(),
                    )
                })
                .collect();
            chart(
                &plots.join(format!("{name}.svg")),
                &format!("{name}: level at the 16 points (bed where dry)"),
                "t (h)",
                "level (m)",
                curves,
            )?;
        }
        for r in &ea2_runs {
            if r.ok().is_some() {
                let name = r.file.trim_end_matches(".json");
                writeln!(md, "\n![{name}](paper-cases/{name}.svg)")?;
            }
        }
        writeln!(md)?;
    }
    // ---- B: waves ----
    writeln!(md, "## B. Flood waves in a straight channel\n")?;
    writeln!(
        md,
        "Discharge at the centre-line point gauges as {WAVE_WIDTH_M} m x depth x vx. The peak should \
         attenuate along the channel for the diffusive wave and translate almost unchanged for \
         the kinematic one; the rating curve (discharge against level) loops, widely for \
         attenuation and narrowly for translation. Loop width: the largest level difference \
         between rising and falling limb at equal discharge, at x = 7500 m.\n"
    )?;
    writeln!(
        md,
        "Reference for the runs with a free outflow: the same shallow-water equations in 1D (a wide \
         channel, as the 2D channel's frictionless walls make it), solved by a second-order \
         finite-volume scheme on {REFERENCE_CELL_M} m cells (`crates/cases/src/channel_fv.rs`). The \
         kinematic-wave expectation, a peak that translates unchanged, is not what these \
         equations do in the translation case: it runs at Froude numbers 1.5–1.8, where uniform \
         flow with Manning friction is unstable (above 3/2), and the front steepens into a bore \
         behind which the peak grows.\n"
    )?;
    writeln!(md, "| run | peak Q at x = 500 m (m³/s, at s) | peak Q at x = 14500 m | ratio | reference peak at 500 m / 14500 m | peak at 14500 m against the reference | loop width at 7500 m (m) | status | wall (s) | volume error (%) |")?;
    writeln!(md, "|---|---|---|---|---|---|---|---|---|---|")?;
    let reference_peaks = |file: &str, duration_s: f64| -> Option<(f64, f64)> {
        if !file.ends_with("_free.json") {
            return None;
        }
        let (channel, hydrograph) = if file.contains("translation") {
            (TRANSLATION_CHANNEL, TRANSLATION)
        } else {
            (ATTENUATION_CHANNEL, ATTENUATION)
        };
        let series = channel_fv::discharge_series(
            &channel,
            &hydrograph,
            duration_s,
            REFERENCE_CELL_M,
            &[500.0, 14500.0],
            20.0,
        );
        let top = |s: &[(f64, f64)]| s.iter().map(|p| p.1).fold(0.0, f64::max);
        Some((top(&series[0]), top(&series[1])))
    };
    let mut wave_figs = vec![];
    for file in WAVE_CASES {
        if !wanted(file, false) {
            writeln!(md, "| {file} | not run | | | | | | | | |")?;
            continue;
        }
        let r = run_one(file);
        let Some((_, o)) = r.ok() else {
            writeln!(
                md,
                "| {file} | failed: {} | | | | | | | | |",
                r.result.as_ref().err().cloned().unwrap_or_default()
            )?;
            continue;
        };
        let q_of = |s: &floodsph_results::GaugeSample| Some(WAVE_WIDTH_M * s.depth? * s.vx?);
        let find = |name: &str| o.gauges.iter().find(|g| g.name == name);
        let p_first = find("x00500").and_then(|g| peak(g, q_of));
        let p_last = find("x14500").and_then(|g| peak(g, q_of));
        let loop_w = find("x07500").map(|g| loop_width_m(&rating_curve(g, Some(WAVE_WIDTH_M))));
        let fmt_peak = |p: Option<(f64, f64)>| {
            p.map_or("dry".to_string(), |(t, q)| format!("{q:.0} at {t:.0}"))
        };
        let ratio = match (p_first, p_last) {
            (Some(a), Some(b)) => format!("{:.2}", b.1 / a.1),
            _ => "–".into(),
        };
        let s = &o.summary;
        let (reference, against) = match (reference_peaks(file, s.simulated_s), p_last) {
            (Some((a, b)), Some((_, q))) => (
                format!("{a:.0} / {b:.0}"),
                format!("{:+.1} %", 100.0 * (q / b - 1.0)),
            ),
            (Some((a, b)), None) => (format!("{a:.0} / {b:.0}"), "–".into()),
            _ => ("–".into(), "–".into()),
        };
        writeln!(
            md,
            "| {file} | {} | {} | {ratio} | {reference} | {against} | {} | {} | {:.0} | {:.1e} |",
            fmt_peak(p_first),
            fmt_peak(p_last),
            loop_w.map_or("–".into(), |w| format!("{w:.3}")),
            s.status,
            s.wall_s,
            s.volume.error_pct
        )?;
        let name = file.trim_end_matches(".json");
        let hydro: Vec<Curve> = o
            .gauges
            .iter()
            .map(|g| {
                Curve::line(
                    &g.name,
                    g.samples
                        .iter()
                        .filter_map(|s| Some((s.t, q_of(s)?)))
                        .collect(),
                )
            })
            .collect();
        chart(
            &plots.join(format!("{name}_hydrographs.svg")),
            &format!("{name}: discharge at the stations"),
            "t (s)",
            "Q (m³/s)",
            hydro,
        )?;
        let rating: Vec<Curve> = ["x02500", "x07500", "x12500"]
            .iter()
            .filter_map(|n| find(n))
            .map(|g| {
                Curve::line(
                    &g.name,
                    rating_curve(g, Some(WAVE_WIDTH_M))
                        .into_iter()
                        .map(|(z, q)| (q, z))
                        .collect(),
                )
            })
            .collect();
        chart(
            &plots.join(format!("{name}_rating.svg")),
            &format!("{name}: rating curves"),
            "Q (m³/s)",
            "level (m)",
            rating,
        )?;
        wave_figs.push(name.to_string());
        save(&md)?;
    }
    writeln!(md)?;
    for name in wave_figs {
        writeln!(md, "![{name} hydrographs](paper-cases/{name}_hydrographs.svg) ![{name} rating](paper-cases/{name}_rating.svg)\n")?;
    }

    writeln!(md, "## Where each row comes from\n")?;
    writeln!(
        md,
        "Every case run leaves a record in `{}`; with `--reuse` a row is taken from its record \
         instead of being run again (a long report in parts). Load average: 1, 5 and 15 minutes \
         before / after the run, on this machine's 2 cores.\n",
        args.runs.display()
    )?;
    writeln!(
        md,
        "| file | commit | started (UTC) | threads | load average | from |"
    )?;
    writeln!(md, "|---|---|---|---|---|---|")?;
    for p in provenance.borrow().iter() {
        writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} |",
            p.file,
            p.commit,
            p.started_utc,
            p.threads,
            p.load,
            if p.reused { "record" } else { "this run" }
        )?;
    }
    writeln!(md)?;
    writeln!(
        md,
        "Report generated in {:.0} s of wall time.",
        started.elapsed().as_secs_f64()
    )?;
    save(&md)?;
    eprintln!("wrote {}", md_path.display());
    Ok(())
}

fn table6_row(
    md: &mut String,
    file: &str,
    case: Option<u32>,
    run: Option<&CaseRun>,
) -> anyhow::Result<()> {
    let t6 = case.and_then(paper::table6);
    let (p_lost, p_particles, p_time) =
        t6.map_or(("–".into(), "–".into(), "–".into()), |t| {
            (
                format!("{}", t.volume_lost_pct),
                format!("{}", t.particles_final),
                format!("{}", t.run_time_s),
            )
        });
    let label = case.map_or("user".to_string(), |c| c.to_string());
    match run.map(|r| (r, r.ok())) {
        None => writeln!(
            md,
            "| {label} | {file} | not run | {p_lost} | | {p_particles} | | {p_time} | | |"
        )?,
        Some((r, None)) => writeln!(
            md,
            "| {label} | {file} | failed: {} | {p_lost} | | {p_particles} | | {p_time} | | |",
            r.result.as_ref().err().cloned().unwrap_or_default()
        )?,
        Some((_, Some((p, o)))) => {
            let s = &o.summary;
            let expected = inflow_volume_m3(&p.scenario, s.simulated_s);
            let gained = s.volume.final_m3 - s.volume.initial_m3 + s.volume.outflow_m3;
            let lost = 100.0 * (expected - gained) / expected.max(1e-300);
            let speed_up = t6.map_or("–".into(), |t| {
                format!("{:.0}x", t.run_time_s / s.wall_s.max(1e-9))
            });
            writeln!(
                md,
                "| {label} | {file} | {lost:.1e} | {p_lost} | {} | {p_particles} | {:.1} | {p_time} | {speed_up} | {} |",
                s.particles_final, s.wall_s, s.status
            )?;
        }
    }
    Ok(())
}

/// One curve of a chart.
struct Curve {
    label: String,
    points: Vec<(f64, f64)>,
    as_points: bool,
}

impl Curve {
    fn line(label: &str, points: Vec<(f64, f64)>) -> Self {
        Curve {
            label: label.into(),
            points,
            as_points: false,
        }
    }
    fn points(label: &str, points: Vec<(f64, f64)>) -> Self {
        Curve {
            label: label.into(),
            points,
            as_points: true,
        }
    }
}

/// An SVG line/point chart with a legend, axes fitted to the data.
fn chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: Vec<Curve>,
) -> anyhow::Result<()> {
    let all = curves
        .iter()
        .flat_map(|c| c.points.iter())
        .filter(|(x, y)| x.is_finite() && y.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in all {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !x0.is_finite() || !y0.is_finite() {
        // No data at all: an empty frame.
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    if x0 >= x1 {
        (x0, x1) = (x0 - 0.5, x1 + 0.5);
    }
    if y0 >= y1 {
        (y0, y1) = (y0 - 0.5, y1 + 0.5);
    }
    let pad = 0.05 * (y1 - y0);
    let root = SVGBackend::new(path, (900, 500)).into_drawing_area();
    let err = |e: &dyn std::fmt::Display| anyhow::anyhow!("drawing {}: {e}", path.display());
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut ch = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
        .map_err(|e| err(&e))?;
    ch.configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .draw()
        .map_err(|e| err(&e))?;
    for (k, c) in curves.into_iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        if c.as_points {
            ch.draw_series(c.points.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .map_err(|e| err(&e))?
                .label(c.label)
                .legend(move |(x, y)| Circle::new((x + 10, y), 3, color.filled()));
        } else {
            ch.draw_series(LineSeries::new(c.points, color.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(c.label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
    }
    ch.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// Wall seconds between two progress lines of a case that runs long.
const PROGRESS_EVERY_S: f64 = 300.0;

/// A line on stderr every so many seconds of wall time while a case runs (simulated time,
/// particles, ETA): a report's long cases run for hours in the background, and without it
/// their log says nothing until they end.
struct ProgressLines {
    every_s: f64,
    next_s: f64,
}

impl ProgressLines {
    fn every(every_s: f64) -> Self {
        ProgressLines {
            every_s,
            next_s: every_s,
        }
    }
}

impl floodsph_sph::Observer for ProgressLines {
    fn on_progress(&mut self, p: &floodsph_sph::Progress) -> std::ops::ControlFlow<()> {
        if p.wall_s >= self.next_s {
            self.next_s = p.wall_s + self.every_s;
            eprintln!("  {p}");
        }
        std::ops::ControlFlow::Continue(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_reads_back_as_written() {
        let record: RunRecord = serde_json::from_str(
            r#"{"file":"paper_m2_1d_100m.json","commit":"abc1234","started_utc":"2026-12-18T08:47:00.754Z",
            "threads":1,"load_average_before":"0.1 0.2 0.3","load_average_after":"0.4 0.5 0.6",
            "summary":{"status":"completed","simulated_s":40000.0,"wall_s":1.4,"steps":5691,
            "particles_max":167,"particles_final":162,"particles_lost":0,"particle_steps_per_s":6.5e5,
            "particle_spacing_m":100.0,"threads":1,"volume":{"initial_m3":45562.9,"inflow_m3":1e5,
            "outflow_m3":99939.9,"final_m3":45623.0,"error_pct":-3e-14,"boundaries":[]}},
            "gauges":[{"name":"x00050","kind":"point","samples":[{"t":40000.0,"depth":2.799,
            "level":19.399,"vx":0.8915,"vy":null,"discharge":null}]}]}"#,
        )
        .unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = record_path(dir.path(), &record.file);
        assert!(path.to_string_lossy().ends_with("paper_m2_1d_100m.json.gz"));
        write_record(&path, &record).unwrap();
        let back = read_record(&path).expect("the record reads back");
        assert_eq!(back.summary, record.summary);
        assert_eq!(back.gauges, record.gauges);
        assert_eq!((back.commit, back.threads), (record.commit, record.threads));
        // Not a record (a plain JSON file, say): None, and the case is run instead.
        std::fs::write(&path, b"{}").unwrap();
        assert!(read_record(&path).is_none());
    }
}
