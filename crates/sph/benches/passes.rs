//! Criterion benchmarks of the passes of one step on a 2D wet dam break (the case of
//! `floodsph bench`): neighbour search, density, velocity gradients, forces.
//!
//! `cargo bench -p floodsph-sph --bench passes` (add `-- --quick` for a short run). Each pass
//! runs on the state left by a few real steps, on a one-thread pool (per-core cost); the
//! density pass then starts from converged densities, so it measures the gather of the pairs
//! and one or two Newton–Raphson sweeps.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use floodsph_scenario::{parse, prepare, FileAccess};
use floodsph_sph::Simulation;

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

fn passes(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let scenario = parse(&dam_break(20_000)).unwrap();
    let prepared = prepare(&scenario, FileAccess::Denied).unwrap();
    let mut sim = Simulation::from_scenario(&prepared, &pool).unwrap();
    for _ in 0..5 {
        let dt = pool.install(|| sim.stable_dt());
        pool.install(|| sim.step(dt));
    }
    let n = sim.particles() as u64;
    let mut group = c.benchmark_group("dam_break_20k_1_thread");
    group.throughput(Throughput::Elements(n));
    group.sample_size(20);
    group.bench_function("neighbours", |b| {
        b.iter(|| pool.install(|| sim.bench_pass(floodsph_sph::Pass::Neighbours)))
    });
    group.bench_function("density", |b| {
        b.iter(|| pool.install(|| sim.bench_pass(floodsph_sph::Pass::Density)))
    });
    group.bench_function("velocity_gradients", |b| {
        b.iter(|| pool.install(|| sim.bench_pass(floodsph_sph::Pass::VelocityGradients)))
    });
    group.bench_function("forces", |b| {
        b.iter(|| pool.install(|| sim.bench_pass(floodsph_sph::Pass::Forces)))
    });
    group.bench_function("step", |b| {
        b.iter(|| {
            let dt = pool.install(|| sim.stable_dt());
            pool.install(|| sim.step(dt))
        })
    });
    group.finish();
}

criterion_group!(benches, passes);
criterion_main!(benches);
