// Temporary diagnostics (not committed): dump particles near x ranges at times.
use floodsph_cases::load_scenario;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let p = load_scenario(std::path::Path::new(&a[1])).unwrap();
    let x0: f64 = a[2].parse().unwrap();
    let x1: f64 = a[3].parse().unwrap();
    let times: Vec<f64> = a[4].split(',').map(|s| s.parse().unwrap()).collect();
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    let mut sim = floodsph_sph::Simulation::from_scenario(&p, &pool).unwrap();
    for t in times {
        sim.advance_to(t, &pool).unwrap();
        let mut s: Vec<_> = sim
            .snapshot()
            .into_iter()
            .filter(|q| q.x >= x0 && q.x <= x1)
            .collect();
        s.sort_by(|a, b| a.x.partial_cmp(&b.x).unwrap());
        println!(
            "t={t} n={} in={:.3} out={:.3}",
            sim.particles(),
            sim.inflow_m3(),
            sim.outflow_m3()
        );
        for q in s.iter().take(40) {
            println!(
                "  id {:6} x {:10.3} y {:8.3} d {:8.4} vx {:8.4} vy {:8.4} m {:10.1} h {:8.2}",
                q.id, q.x, q.y, q.depth, q.vx, q.vy, q.mass, q.smoothing_length
            );
        }
    }
}
