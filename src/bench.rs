//! `floodsph bench`: solver throughput on a 2D dam break, with 1 and 2 threads.
//!
//! Each configuration runs a fixed number of steps several times; the median wall time gives the
//! particle-steps per second. Peak memory is the process's high-water mark (VmHWM) divided by the
//! particles, so run it alone (it counts everything the process holds).

use anyhow::Context;
use floodsph_scenario::{prepare, FileAccess};
use floodsph_sph::Simulation;
use std::time::Instant;

/// A square basin, 100 m a side, half at 1 m and half at 0.5 m depth (a wet dam break).
fn dam_break(particles: usize) -> String {
    let side = 100.0;
    let spacing = side / (particles as f64).sqrt();
    format!(
        r#"{{ "version": 1, "dimensions": 2, "duration_s": 1000,
        "terrain": {{ "plane": {{ "extent": [0, 0, {side}, {side}], "z0": 0 }} }},
        "manning": 0.02,
        "initial_water": [ {{ "box": [0, 0, 50, {side}], "depth": 1.0 }}, {{ "box": [50, 0, {side}, {side}], "depth": 0.5 }} ],
        "numerics": {{ "particle_spacing_m": {spacing} }} }}"#
    )
}

fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

pub fn run(quick: bool) -> anyhow::Result<()> {
    let (particles, steps, repeats) = if quick {
        (20_000, 20, 3)
    } else {
        (100_000, 40, 5)
    };
    let scenario = floodsph_scenario::parse(&dam_break(particles)).context("bench scenario")?;
    let prepared = prepare(&scenario, FileAccess::Denied).context("bench scenario")?;
    println!("| threads | particles | steps | median wall (s) | particle-steps/s | peak memory / particle (B) |");
    println!("|---|---|---|---|---|---|");
    let mut rates = Vec::new();
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        let mut walls = Vec::new();
        let mut n = 0;
        for _ in 0..repeats {
            let mut sim = Simulation::from_scenario(&prepared, &pool)?;
            n = sim.particles();
            let started = Instant::now();
            for _ in 0..steps {
                let dt = pool.install(|| sim.stable_dt());
                pool.install(|| sim.step(dt));
            }
            walls.push(started.elapsed().as_secs_f64());
        }
        walls.sort_by(f64::total_cmp);
        let median = walls[walls.len() / 2];
        let rate = (n * steps) as f64 / median;
        rates.push(rate);
        let memory = peak_rss_bytes().map_or("?".into(), |b| format!("{:.0}", b as f64 / n as f64));
        println!("| {threads} | {n} | {steps} | {median:.3} | {rate:.3e} | {memory} |");
    }
    println!("\nspeed-up 1 -> 2 threads: {:.2}x", rates[1] / rates[0]);
    Ok(())
}
