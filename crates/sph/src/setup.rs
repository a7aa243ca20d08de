//! From a prepared scenario to the initial particles: the particle spacing, the lattice, the
//! initial water regions.

use crate::bed::BedSurface;
use crate::sim::{Params, Seed, MAX_SMOOTHING_GROWTH, WATER_DENSITY};
use crate::walls::Domain;
use crate::SolverError;
use floodsph_scenario::{Bed, Boundary, Prepared, WaterRegion};

/// Particles the engine aims for when it chooses the spacing itself.
const DEFAULT_PARTICLES_2D: f64 = 20_000.0;
const DEFAULT_PARTICLES_1D: f64 = 1_000.0;

/// The initial particle lattice: spacings per axis (adjusted so that a whole number of
/// particles fits between the domain's bounds, which makes the ghosts continue the lattice
/// across the walls) and the lattice origin.
struct Lattice {
    dx: f64,
    dy: f64,
    x0: f64,
    y0: f64,
    nx: usize,
    ny: usize,
}

impl Lattice {
    fn new(domain: &Domain, dim: u8, spacing: f64) -> Lattice {
        let [xmin, ymin, xmax, ymax] = domain.bounds();
        let nx = (((xmax - xmin) / spacing).round() as usize).max(1);
        let dx = (xmax - xmin) / nx as f64;
        if dim == 1 {
            return Lattice {
                dx,
                dy: 1.0,
                x0: xmin,
                y0: 0.0,
                nx,
                ny: 1,
            };
        }
        let ny = (((ymax - ymin) / spacing).round() as usize).max(1);
        let dy = (ymax - ymin) / ny as f64;
        Lattice {
            dx,
            dy,
            x0: xmin,
            y0: ymin,
            nx,
            ny,
        }
    }

    fn point(&self, i: usize, j: usize, dim: u8) -> (f64, f64) {
        let x = self.x0 + (i as f64 + 0.5) * self.dx;
        let y = if dim == 1 {
            0.0
        } else {
            self.y0 + (j as f64 + 0.5) * self.dy
        };
        (x, y)
    }
}

fn inside_region(region: &WaterRegion, x: f64, y: f64, dim: u8) -> bool {
    if let Some(b) = &region.bbox {
        return if dim == 1 {
            x >= b[0] && x <= b[1]
        } else {
            x >= b[0] && x <= b[2] && y >= b[1] && y <= b[3]
        };
    }
    if let Some(poly) = &region.polygon {
        // Even–odd rule.
        let mut inside = false;
        let n = poly.len();
        for k in 0..n {
            let [xa, ya] = poly[k];
            let [xb, yb] = poly[(k + 1) % n];
            if (ya > y) != (yb > y) && x < xa + (y - ya) * (xb - xa) / (yb - ya) {
                inside = !inside;
            }
        }
        return inside;
    }
    false
}

/// Depth and velocity of the initial water at a point (later regions override earlier ones; a
/// `level` region applies only where the bed lies below it).
fn initial_water(regions: &[WaterRegion], bed_z: f64, x: f64, y: f64, dim: u8) -> (f64, [f64; 2]) {
    let mut state = (0.0, [0.0, 0.0]);
    for r in regions {
        if !inside_region(r, x, y, dim) {
            continue;
        }
        let depth = match (r.depth, r.level) {
            (Some(d), _) => d,
            (None, Some(level)) if level > bed_z => level - bed_z,
            _ => continue,
        };
        let v = r.velocity.as_deref().unwrap_or(&[]);
        state = (
            depth,
            [
                v.first().copied().unwrap_or(0.0),
                v.get(1).copied().unwrap_or(0.0),
            ],
        );
    }
    state
}

/// The spacing: the scenario's, or one that puts about 20,000 particles (1D: 1,000) in the
/// initial water, not finer than half the DEM's cell size.
pub(crate) fn choose_spacing(prepared: &Prepared) -> Result<f64, SolverError> {
    if let Some(s) = prepared.scenario.numerics.particle_spacing_m {
        return Ok(s);
    }
    let dim = prepared.scenario.dimensions;
    let domain = Domain::of(&prepared.bed, dim);
    let [xmin, ymin, xmax, ymax] = domain.bounds();
    let bed = BedSurface::new(&prepared.bed);
    // Measure the wet area on a fine probe lattice.
    let probe = if dim == 1 {
        (xmax - xmin) / 4000.0
    } else {
        ((xmax - xmin) * (ymax - ymin)).sqrt() / 400.0
    };
    let lattice = Lattice::new(&domain, dim, probe);
    let mut wet = 0usize;
    for j in 0..lattice.ny {
        for i in 0..lattice.nx {
            let (x, y) = lattice.point(i, j, dim);
            if domain.contains(x, y)
                && initial_water(&prepared.scenario.initial_water, bed.z(x, y), x, y, dim).0 > 0.0
            {
                wet += 1;
            }
        }
    }
    let water_can_enter = prepared
        .scenario
        .boundaries
        .iter()
        .any(|b| matches!(b, Boundary::Inflow { .. } | Boundary::Level { .. }));
    if wet == 0 && !water_can_enter {
        return Err(SolverError::Setup(
            "the scenario has no initial water and no inflow: nothing to simulate".into(),
        ));
    }
    // A dry start that fills from its boundaries: the particles aim at the whole domain.
    let wet = if wet == 0 {
        lattice.nx * lattice.ny
    } else {
        wet
    };
    let cell = lattice.dx * lattice.dy;
    let spacing = if dim == 1 {
        wet as f64 * lattice.dx / DEFAULT_PARTICLES_1D
    } else {
        (wet as f64 * cell / DEFAULT_PARTICLES_2D).sqrt()
    };
    let dem_floor = match &prepared.bed {
        Bed::Grid(g) => 0.5 * g.cell_size,
        _ => 0.0,
    };
    Ok(spacing.max(dem_floor))
}

pub(crate) fn params(prepared: &Prepared, spacing: f64) -> Params {
    let s = &prepared.scenario;
    let dim = s.dimensions;
    let width = prepared.channel_width_m;
    Params {
        dim,
        density_per_depth: if dim == 1 {
            WATER_DENSITY * width
        } else {
            WATER_DENSITY
        },
        channel_width_m: width,
        cfl: s.numerics.cfl(),
        smoothing_ratio: s.numerics.smoothing_ratio(),
        min_friction_depth_m: s.numerics.min_friction_depth_m(),
        stabilization: s.numerics.stabilization(),
        kernel: s.numerics.kernel(),
        spacing_m: spacing,
        max_smoothing_length: MAX_SMOOTHING_GROWTH * s.numerics.smoothing_ratio() * spacing,
        shear_correction: if dim == 2 && s.numerics.lattice_shear_correction() {
            crate::sim::SHEAR_CORRECTION
        } else {
            0.0
        },
        shear_stiffness: if dim == 2 {
            s.numerics.lattice_shear_stiffness()
        } else {
            0.0
        },
    }
}

/// Particles on the lattice wherever there is initial water, mass ρw d ΔxΔy (1D: ρw w d Δx).
pub(crate) fn seed(prepared: &Prepared, params: &Params) -> Seed {
    let dim = params.dim;
    let domain = Domain::of(&prepared.bed, dim);
    let bed = BedSurface::new(&prepared.bed);
    let lattice = Lattice::new(&domain, dim, params.spacing_m);
    let regions = &prepared.scenario.initial_water;
    let mut seed = Seed {
        x: Vec::new(),
        y: Vec::new(),
        vx: Vec::new(),
        vy: Vec::new(),
        mass: Vec::new(),
        density: Vec::new(),
    };
    let cell = if dim == 1 {
        lattice.dx
    } else {
        lattice.dx * lattice.dy
    };
    for j in 0..lattice.ny {
        for i in 0..lattice.nx {
            let (x, y) = lattice.point(i, j, dim);
            if !domain.contains(x, y) {
                continue;
            }
            let (depth, v) = initial_water(regions, bed.z(x, y), x, y, dim);
            if depth <= 0.0 {
                continue;
            }
            seed.x.push(x);
            seed.y.push(y);
            seed.vx.push(v[0]);
            seed.vy.push(if dim == 1 { 0.0 } else { v[1] });
            seed.mass.push(params.density_per_depth * depth * cell);
            seed.density.push(params.density_per_depth * depth);
        }
    }
    seed
}
