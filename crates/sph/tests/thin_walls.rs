//! A wall of NODATA cells thinner than the kernel's support: a flood wall, a building's side.
//! Water on one side must neither push on the water on the other (two lakes at different
//! levels stay at rest) nor be read there (a dry basin behind the wall stays dry in the gauges
//! and the result grids), though the kernels of the particles next to the wall reach across it.

mod common;
use common::*;
use floodsph_sph::{run, NoObserver, Simulation};

/// A 20 x 6 m flat basin of 1 m cells, split at x = 10..11 m by a column of NODATA cells; water
/// at `left_level` from x = 0 to `left_end` (at most 10) and, if given, at `right_level` east of
/// the wall. 0.5 m spacing: the support (2 h = 1.2 m) is wider than the wall.
fn split_basin(
    left_end: f64,
    left_level: f64,
    right_level: Option<f64>,
    duration_s: f64,
) -> String {
    let (ncols, nrows) = (20, 6);
    let z: Vec<&str> = (0..nrows * ncols)
        .map(|k| if k % ncols == 10 { "null" } else { "0.0" })
        .collect();
    let right = right_level.map_or(String::new(), |level| {
        format!(r#", {{ "box": [11, 0, 20, 6], "level": {level} }}"#)
    });
    format!(
        r#"{{ "version": 1, "dimensions": 2, "duration_s": {duration_s},
        "terrain": {{ "grid": {{ "x0": 0, "y0": 0, "cell_size": 1, "ncols": {ncols}, "nrows": {nrows}, "z": [{}] }} }},
        "manning": 0.0,
        "initial_water": [ {{ "box": [0, 0, {left_end}, 6], "level": {left_level} }}{right} ],
        "output": {{ "interval_s": 1.0 }},
        "numerics": {{ "particle_spacing_m": 0.5 }} }}"#,
        z.join(",")
    )
}

/// Particles west and east of the wall, and the fastest speed.
fn census(sim: &Simulation) -> (usize, usize, f64) {
    let snapshot = sim.snapshot();
    let west = snapshot.iter().filter(|s| s.x < 10.0).count();
    let fastest = snapshot
        .iter()
        .map(|s| s.vx.hypot(s.vy))
        .fold(0.0, f64::max);
    (west, snapshot.len() - west, fastest)
}

#[test]
fn two_lakes_either_side_of_a_thin_wall_stay_at_rest() {
    // Before the walls hid what is behind them, the two lakes pushed on each other through the
    // wall: 0.5 m/s within 10 s, and each side's level off by tens of centimetres.
    let p = prepared(&split_basin(10.0, 1.0, Some(0.3), 10.0));
    let pool = pool(2);
    let mut sim = Simulation::from_scenario(&p, &pool).unwrap();
    let (west0, east0, _) = census(&sim);
    let (level_west0, level_east0) = (depth_at(&sim, 5.0, 3.0), depth_at(&sim, 15.0, 3.0));
    sim.advance_to(10.0, &pool).unwrap();
    let (west, east, fastest) = census(&sim);
    assert_eq!((west, east), (west0, east0), "particles crossed the wall");
    // A lake at rest on a flat bed is exact to round-off.
    assert!(fastest < 1e-9, "fastest particle {fastest} m/s");
    for (x, before) in [(5.0, level_west0), (15.0, level_east0)] {
        let after = depth_at(&sim, x, 3.0);
        assert!(
            (after - before).abs() < 1e-9,
            "depth at x = {x}: {before} -> {after}"
        );
    }
    // Next to the wall, each side reads its own lake (to the lattice's 0.4 % ripple), not a
    // mixture with the other.
    let (west_edge, east_edge) = (depth_at(&sim, 9.75, 3.0), depth_at(&sim, 11.25, 3.0));
    assert!(
        (west_edge - 1.0).abs() < 5e-3,
        "west of the wall {west_edge}"
    );
    assert!(
        (east_edge - 0.3).abs() < 5e-3 * 0.3,
        "east of the wall {east_edge}"
    );
}

#[test]
fn a_dry_basin_behind_a_thin_wall_reads_dry() {
    // Before, the ghosts of the water west of the wall, mirrored across it, landed east of it
    // and were read as water: 0.50 m east of the wall in the gauges and the maximum-depth grid
    // (1.0 m at a 1 m spacing), with no particle there.
    let p = prepared(&split_basin(10.0, 1.0, None, 5.0));
    let out = run(&p, &pool(2), &mut NoObserver).unwrap();
    let (depth, arrival, speed) = (&out.max_depth, &out.arrival_time, &out.max_velocity);
    for row in 0..depth.nrows {
        for col in 11..depth.ncols {
            let d = depth.at(col, row);
            assert_eq!(d, 0.0, "max depth at column {col}, row {row}");
            assert!(arrival.at(col, row).is_nan() && speed.at(col, row).is_nan());
        }
        // The lake itself reads its depth up to the wall.
        let next_to_wall = depth.at(9, row);
        assert!(
            (next_to_wall - 1.0).abs() < 5e-3,
            "row {row}: {next_to_wall}"
        );
    }
    assert!(out.summary.particles_final > 0);
}

#[test]
fn a_bore_against_a_thin_wall_stays_on_its_side() {
    // A dam break (1 m deep, x < 4 m) onto the dry bed west of the wall: the bore hits the
    // wall at about 2 s, runs up it and falls back. Its thin, fast sheets carry wide supports
    // (h grows as the water thins), so their kernels and their ghosts reach far across.
    let p = prepared(&split_basin(4.0, 1.0, None, 6.0));
    let pool = pool(2);
    let mut sim = Simulation::from_scenario(&p, &pool).unwrap();
    let volume = sim.volume_m3();
    assert_eq!(depth_at(&sim, 6.0, 3.0), 0.0, "dry ahead of the dam");
    for k in 1..=24 {
        sim.advance_to(0.25 * k as f64, &pool).unwrap();
        let (_, east, _) = census(&sim);
        assert_eq!(east, 0, "particles east of the wall at {} s", sim.time_s());
        assert_eq!(
            depth_at(&sim, 11.25, 3.0),
            0.0,
            "east of the wall at {} s",
            sim.time_s()
        );
    }
    assert!((sim.volume_m3() - volume).abs() <= 1e-12 * volume);
    let (_, _, fastest) = census(&sim);
    assert!(fastest.is_finite());
    let out = run(&p, &pool, &mut NoObserver).unwrap();
    for row in 0..out.max_depth.nrows {
        // The bore reached the wall.
        assert!(
            out.max_depth.at(9, row) > 0.1,
            "row {row}: {}",
            out.max_depth.at(9, row)
        );
        for col in 11..out.max_depth.ncols {
            assert_eq!(out.max_depth.at(col, row), 0.0, "column {col}, row {row}");
        }
    }
}

#[test]
fn a_staircase_wall_one_cell_thick_keeps_the_dry_side_dry() {
    // A diagonal levee drawn on the grid: in each row r (from the south) of a 20 x 20 m basin
    // of 1 m cells, the cells at columns r and r + 1 are NODATA. A lake fills the north-west
    // side up to the wall; the south-east side is dry. Before, the kernels reaching across
    // the steps read 66 of its 171 cells wet (0.90 m at most; at 1 m spacing 126 cells,
    // 2.8 m).
    let n = 20usize;
    let z: Vec<&str> = (0..n * n)
        .map(|k| {
            let (row_from_south, col) = (n - 1 - k / n, k % n);
            if col == row_from_south || col == row_from_south + 1 {
                "null"
            } else {
                "0.0"
            }
        })
        .collect();
    // The lake's outline follows the steps: x < r in row r.
    let mut outline = vec!["[0, 1]".to_string()];
    for r in 1..n {
        outline.push(format!("[{r}, {r}]"));
        outline.push(format!("[{r}, {}]", r + 1));
    }
    outline.push(format!("[0, {n}]"));
    let json = format!(
        r#"{{ "version": 1, "dimensions": 2, "duration_s": 10,
        "terrain": {{ "grid": {{ "x0": 0, "y0": 0, "cell_size": 1, "ncols": {n}, "nrows": {n}, "z": [{}] }} }},
        "manning": 0.0,
        "initial_water": [ {{ "polygon": [{}], "level": 1.0 }} ],
        "output": {{ "interval_s": 1.0 }},
        "numerics": {{ "particle_spacing_m": 0.5 }} }}"#,
        z.join(","),
        outline.join(",")
    );
    let p = prepared(&json);
    let wet_depth = p.scenario.output.wet_depth_m();
    let out = run(&p, &pool(2), &mut NoObserver).unwrap();
    let (depth, arrival) = (&out.max_depth, &out.arrival_time);
    let (mut dry_side, mut lake_side) = (0, 0);
    for row in 0..n {
        for col in 0..n {
            if col > row + 1 {
                dry_side += 1;
                let d = depth.at(col, row);
                assert!(d < wet_depth, "cell ({col}, {row}) reads {d} m");
                assert!(arrival.at(col, row).is_nan());
            } else if col < row {
                lake_side += 1;
                assert!(depth.at(col, row) > 0.9, "lake cell ({col}, {row})");
            }
        }
    }
    assert_eq!((dry_side, lake_side), (171, 190));
    assert_eq!(out.summary.particles_lost, 0);
}
