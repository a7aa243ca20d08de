//! Bed elevation, gradient and Hessian at any point.
//!
//! A DEM is interpolated by a Catmull–Rom bicubic through the cell-centre values: C¹, exact for
//! quadratics, and its derivatives are those of the interpolant itself, at the cost of one
//! 4 x 4 table lookup. Nodes outside the domain (NaN) take the value of the nearest valid
//! node of the stencil's centre cell, so walls do not pull the bed towards a sentinel.
//!
//! Precomputed per cell: whether its whole 4 x 4 stencil lies on the grid and inside the domain
//! (one byte per cell). Such cells, nearly all of a DEM, take a fast path that indexes the
//! values directly, with no clamping, NaN tests or nearest-valid search. Per-cell bicubic
//! coefficients were not stored: 16 f64 per cell would be 185 MB for the 1201 x 1201 EA test 2
//! DEM, against 11.5 MB for its values, and the lookup is already a few tens of ns (measured in
//! the `timing` test below).

use floodsph_scenario::{Bed, Grid};

/// Elevation with first and second derivatives.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BedSample {
    pub z: f64,
    pub dz_dx: f64,
    pub dz_dy: f64,
    pub d2z_dx2: f64,
    pub d2z_dxdy: f64,
    pub d2z_dy2: f64,
}

/// The bed surface of a scenario.
#[derive(Debug, Clone)]
pub struct BedSurface {
    bed: Bed,
    /// Grid beds: per stencil anchor (i, j) (node column, node row from south, row-major from
    /// the south), whether nodes i-1..=i+2 x j-1..=j+2 all exist and are valid.
    full_stencil: Vec<bool>,
    /// Profile beds whose points are evenly spaced: the first x and 1 / spacing, from which a
    /// lookup finds its segment directly (the 1D lakes' 801-point profiles took 12 % of their
    /// runs in the binary search).
    profile_grid: Option<(f64, f64)>,
}

/// Catmull–Rom weights for the value alone at fraction t in [0, 1).
#[inline]
fn catmull_rom_value(t: f64) -> [f64; 4] {
    let t2 = t * t;
    let t3 = t2 * t;
    [
        0.5 * (-t3 + 2.0 * t2 - t),
        0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
        0.5 * (-3.0 * t3 + 4.0 * t2 + t),
        0.5 * (t3 - t2),
    ]
}

/// Catmull–Rom weights for value, first and second derivative at fraction t in [0, 1).
#[inline]
fn catmull_rom(t: f64) -> ([f64; 4], [f64; 4], [f64; 4]) {
    let t2 = t * t;
    let w = catmull_rom_value(t);
    let d = [
        0.5 * (-3.0 * t2 + 4.0 * t - 1.0),
        0.5 * (9.0 * t2 - 10.0 * t),
        0.5 * (-9.0 * t2 + 8.0 * t + 1.0),
        0.5 * (3.0 * t2 - 2.0 * t),
    ];
    let dd = [
        0.5 * (-6.0 * t + 4.0),
        0.5 * (18.0 * t - 10.0),
        0.5 * (-18.0 * t + 8.0),
        0.5 * (6.0 * t - 2.0),
    ];
    (w, d, dd)
}

impl BedSurface {
    pub fn new(bed: &Bed) -> Self {
        let full_stencil = match bed {
            Bed::Grid(g) => full_stencils(g),
            _ => Vec::new(),
        };
        let profile_grid = match bed {
            Bed::Profile { x, .. } if x.len() >= 2 => {
                let step = (x[x.len() - 1] - x[0]) / (x.len() - 1) as f64;
                let even = x
                    .windows(2)
                    .all(|w| ((w[1] - w[0]) - step).abs() <= 1e-9 * step.abs());
                (even && step > 0.0).then(|| (x[0], 1.0 / step))
            }
            _ => None,
        };
        BedSurface {
            bed: bed.clone(),
            full_stencil,
            profile_grid,
        }
    }

    /// Whether the bed is one plane (every departure from its slopes is zero).
    pub fn is_plane(&self) -> bool {
        matches!(self.bed, Bed::Plane { .. })
    }

    /// The bed at (x, y); in 1D y is ignored.
    pub fn sample(&self, x: f64, y: f64) -> BedSample {
        match &self.bed {
            Bed::Plane {
                xmin,
                ymin,
                z0,
                slope_x,
                slope_y,
                ..
            } => BedSample {
                z: z0 + slope_x * (x - xmin) + slope_y * (y - ymin),
                dz_dx: *slope_x,
                dz_dy: *slope_y,
                ..Default::default()
            },
            Bed::Profile { x: xs, z: zs } => profile(xs, zs, x, self.profile_grid),
            Bed::Grid(g) => grid(g, &self.full_stencil, x, y),
        }
    }

    /// Elevation only: on a grid's full stencils without the derivatives' sums (60 % of the
    /// instructions; the force pass asks once per particle and step), the same bits as
    /// `sample`.
    pub fn z(&self, x: f64, y: f64) -> f64 {
        if let Bed::Grid(g) = &self.bed {
            let (i, j, tx, ty) = stencil_anchor(g, x, y).1;
            if self.full_stencil.get(j * g.ncols + i) == Some(&true) {
                return grid_fast_z(g, i, j, tx, ty);
            }
        }
        self.sample(x, y).z
    }
}

fn profile(xs: &[f64], zs: &[f64], x: f64, grid: Option<(f64, f64)>) -> BedSample {
    let n = xs.len();
    if n == 1 {
        return BedSample {
            z: zs[0],
            ..Default::default()
        };
    }
    // Index of the segment containing x (clamped to the ends: constant slope beyond).
    let k = match grid {
        Some((x0, per_step)) => {
            // Guessed from the even spacing, then moved to the segment with xs[k] <= x <
            // xs[k + 1] (or an end): the segment the search below finds, whatever the rounding.
            let guess = ((x - x0) * per_step).max(0.0) as usize;
            let mut k = guess.min(n - 2);
            while k > 0 && xs[k] > x {
                k -= 1;
            }
            while k < n - 2 && xs[k + 1] <= x {
                k += 1;
            }
            k
        }
        None => xs.partition_point(|&xi| xi <= x).clamp(1, n - 1) - 1,
    };
    let slope = (zs[k + 1] - zs[k]) / (xs[k + 1] - xs[k]);
    BedSample {
        z: zs[k] + slope * (x - xs[k]),
        dz_dx: slope,
        ..Default::default()
    }
}

/// For every stencil anchor, whether its 4 x 4 nodes exist and are valid (separably: four
/// valid in a row, then four such rows).
fn full_stencils(g: &Grid) -> Vec<bool> {
    let (nc, nr) = (g.ncols, g.nrows);
    if nc < 4 || nr < 4 || g.values.len() != nc * nr {
        return Vec::new();
    }
    // along[j * nc + i]: nodes i-1..=i+2 of row j (from south) valid.
    let mut along = vec![false; nc * nr];
    for j in 0..nr {
        let row = &g.values[(nr - 1 - j) * nc..][..nc];
        for i in 1..nc - 2 {
            along[j * nc + i] = row[i - 1..=i + 2].iter().all(|z| !z.is_nan());
        }
    }
    let mut full = vec![false; nc * nr];
    for j in 1..nr - 2 {
        for i in 1..nc - 2 {
            full[j * nc + i] = (j - 1..=j + 2).all(|jj| along[jj * nc + i]);
        }
    }
    full
}

/// The bicubic through a full 4 x 4 stencil anchored at node (i, j), read straight from the
/// values (rows north first).
#[inline]
fn grid_fast(g: &Grid, i: usize, j: usize, tx: f64, ty: f64) -> BedSample {
    bicubic(tx, ty, g.cell_size, |b| *stencil_row(g, i, j, b))
}

/// Row b (from the south) of the full 4 x 4 stencil anchored at node (i, j): nodes i-1..=i+2
/// of node row j + b - 1 from the south.
#[inline]
fn stencil_row(g: &Grid, i: usize, j: usize, b: usize) -> &[f64; 4] {
    let start = (g.nrows - j - b) * g.ncols + i - 1;
    g.values[start..start + 4]
        .try_into()
        .expect("a slice of four")
}

/// The Catmull-Rom bicubic at (tx, ty) within a 4 x 4 stencil whose rows (from the south,
/// each west to east) `row(b)` gives, with its first and second derivatives. The fast and the
/// general path both come here: the same operations in the same order, so the same bits.
#[inline]
fn bicubic(tx: f64, ty: f64, cs: f64, row: impl Fn(usize) -> [f64; 4]) -> BedSample {
    let (wx, dx, ddx) = catmull_rom(tx);
    let (wy, dy, ddy) = catmull_rom(ty);
    let mut out = BedSample::default();
    for b in 0..4 {
        // Interpolate each row of the stencil along x first.
        let row = row(b);
        let (mut f, mut fx, mut fxx) = (0.0, 0.0, 0.0);
        for a in 0..4 {
            f += wx[a] * row[a];
            fx += dx[a] * row[a];
            fxx += ddx[a] * row[a];
        }
        out.z += wy[b] * f;
        out.dz_dx += wy[b] * fx;
        out.d2z_dx2 += wy[b] * fxx;
        out.dz_dy += dy[b] * f;
        out.d2z_dy2 += ddy[b] * f;
        out.d2z_dxdy += dy[b] * fx;
    }
    out.dz_dx /= cs;
    out.dz_dy /= cs;
    out.d2z_dx2 /= cs * cs;
    out.d2z_dy2 /= cs * cs;
    out.d2z_dxdy /= cs * cs;
    out
}

/// Node coordinates (u, v) of (x, y), clamped to the grid (node (i, j) is the centre of cell
/// (col i, row-from-south j)), and the stencil's anchor node (i, j) with the fractions within.
#[inline]
fn stencil_anchor(g: &Grid, x: f64, y: f64) -> ((f64, f64), (usize, usize, f64, f64)) {
    let cs = g.cell_size;
    let u = ((x - g.x0) / cs - 0.5).clamp(0.0, (g.ncols - 1) as f64);
    let v = ((y - g.y0) / cs - 0.5).clamp(0.0, (g.nrows - 1) as f64);
    // u, v >= 0 (or NaN, which both forms take to 0): truncation is the floor, without the
    // call `f64::floor` is on x86-64 without SSE4.1.
    let i = (u as usize).min(g.ncols.saturating_sub(2));
    let j = (v as usize).min(g.nrows.saturating_sub(2));
    ((u, v), (i, j, u - i as f64, v - j as f64))
}

/// [`grid_fast`]'s elevation alone: the same sums for z in the same order.
#[inline]
fn grid_fast_z(g: &Grid, i: usize, j: usize, tx: f64, ty: f64) -> f64 {
    let (wx, wy) = (catmull_rom_value(tx), catmull_rom_value(ty));
    let mut z = 0.0;
    for (b, wy) in wy.iter().enumerate() {
        let row = stencil_row(g, i, j, b);
        let mut f = 0.0;
        for a in 0..4 {
            f += wx[a] * row[a];
        }
        z += wy * f;
    }
    z
}

fn grid(g: &Grid, full_stencil: &[bool], x: f64, y: f64) -> BedSample {
    let cs = g.cell_size;
    let ((u, v), (i, j, tx, ty)) = stencil_anchor(g, x, y);
    if full_stencil.get(j * g.ncols + i) == Some(&true) {
        return grid_fast(g, i, j, tx, ty);
    }
    let centre = nearest_valid(
        g,
        (u.round() as usize).min(g.ncols - 1),
        (v.round() as usize).min(g.nrows - 1),
    );
    let node = |ii: isize, jj: isize| -> f64 {
        let c = ii.clamp(0, g.ncols as isize - 1) as usize;
        let r = jj.clamp(0, g.nrows as isize - 1) as usize;
        let z = g.at(c, r);
        if z.is_nan() {
            centre
        } else {
            z
        }
    };
    if g.ncols == 1 || g.nrows == 1 {
        // A single row or column: interpolate along the other axis only.
        let along_x = g.nrows == 1;
        let t = if along_x { tx } else { ty };
        let (w, d, dd) = catmull_rom(t);
        let mut s = [0.0; 3];
        for k in 0..4 {
            let z = if along_x {
                node(i as isize + k as isize - 1, 0)
            } else {
                node(0, j as isize + k as isize - 1)
            };
            s[0] += w[k] * z;
            s[1] += d[k] * z;
            s[2] += dd[k] * z;
        }
        if g.ncols == 1 && g.nrows == 1 {
            return BedSample {
                z: centre,
                ..Default::default()
            };
        }
        return if along_x {
            BedSample {
                z: s[0],
                dz_dx: s[1] / cs,
                d2z_dx2: s[2] / (cs * cs),
                ..Default::default()
            }
        } else {
            BedSample {
                z: s[0],
                dz_dy: s[1] / cs,
                d2z_dy2: s[2] / (cs * cs),
                ..Default::default()
            }
        };
    }
    bicubic(tx, ty, cs, |b| {
        let mut row = [0.0; 4];
        for (a, r) in row.iter_mut().enumerate() {
            *r = node(i as isize + a as isize - 1, j as isize + b as isize - 1);
        }
        row
    })
}

/// The value at node (c, r), or if that is outside the domain the nearest valid one in a
/// growing square around it.
fn nearest_valid(g: &Grid, c: usize, r: usize) -> f64 {
    let z = g.at(c, r);
    if !z.is_nan() {
        return z;
    }
    for radius in 1..=4isize {
        for dj in -radius..=radius {
            for di in -radius..=radius {
                let (cc, rr) = (c as isize + di, r as isize + dj);
                if cc >= 0 && rr >= 0 && (cc as usize) < g.ncols && (rr as usize) < g.nrows {
                    let z = g.at(cc as usize, rr as usize);
                    if !z.is_nan() {
                        return z;
                    }
                }
            }
        }
    }
    0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_of(f: impl Fn(f64, f64) -> f64, n: usize, cs: f64) -> Grid {
        let mut values = Vec::with_capacity(n * n);
        for row in (0..n).rev() {
            for col in 0..n {
                values.push(f((col as f64 + 0.5) * cs, (row as f64 + 0.5) * cs));
            }
        }
        Grid {
            x0: 0.0,
            y0: 0.0,
            cell_size: cs,
            ncols: n,
            nrows: n,
            values,
        }
    }

    #[test]
    fn bicubic_is_exact_for_quadratics() {
        let f =
            |x: f64, y: f64| 1.0 + 0.3 * x - 0.2 * y + 0.05 * x * x - 0.02 * x * y + 0.01 * y * y;
        let bed = BedSurface::new(&Bed::Grid(grid_of(f, 20, 0.5)));
        for (x, y) in [(3.1, 4.7), (5.0, 5.0), (2.26, 7.9)] {
            let s = bed.sample(x, y);
            assert!((s.z - f(x, y)).abs() < 1e-12);
            assert!((s.dz_dx - (0.3 + 0.1 * x - 0.02 * y)).abs() < 1e-12);
            assert!((s.dz_dy - (-0.2 - 0.02 * x + 0.02 * y)).abs() < 1e-12);
            assert!((s.d2z_dx2 - 0.1).abs() < 1e-9);
            assert!((s.d2z_dy2 - 0.02).abs() < 1e-9);
            assert!((s.d2z_dxdy + 0.02).abs() < 1e-9);
        }
    }

    #[test]
    fn fast_paths_give_the_same_bits_as_the_general_one() {
        // A bumpy DEM with NODATA cells inside and along an edge.
        let mut g = grid_of(|x, y| (0.7 * x).sin() * (0.4 * y).cos() + 0.1 * x, 17, 0.5);
        for (c, r) in [(5usize, 5usize), (6, 5), (12, 9), (0, 3), (16, 16)] {
            g.values[(16 - r) * 17 + c] = f64::NAN;
        }
        let bed = BedSurface::new(&Bed::Grid(g.clone()));
        let fast = bed.full_stencil.iter().filter(|&&f| f).count();
        assert!(fast > 100 && fast < 17 * 17, "{fast} fast anchors");
        let mut state = 12345u64;
        for _ in 0..20_000 {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let (a, b) = (
                (state >> 40) as f64 / (1u64 << 24) as f64,
                (state >> 16 & 0xffffff) as f64 / (1u64 << 24) as f64,
            );
            let (x, y) = (-0.3 + a * 9.1, -0.3 + b * 9.1);
            assert_eq!(bed.sample(x, y), grid(&g, &[], x, y), "at ({x}, {y})");
            // The elevation alone (its own fast path) is the sample's elevation, bit for bit.
            assert_eq!(
                bed.z(x, y).to_bits(),
                bed.sample(x, y).z.to_bits(),
                "z at ({x}, {y})"
            );
        }
    }

    /// An evenly spaced profile's direct segment lookup picks the segment the binary search
    /// picks, at the points themselves, between them, beyond both ends and at NaN.
    #[test]
    fn even_profile_lookup_gives_the_same_bits_as_the_search() {
        let xs: Vec<f64> = (0..801).map(|k| -0.3 + k as f64 * 0.00125).collect();
        let zs: Vec<f64> = xs.iter().map(|&x| (7.0 * x).sin()).collect();
        let bed = BedSurface::new(&Bed::Profile {
            x: xs.clone(),
            z: zs.clone(),
        });
        assert!(bed.profile_grid.is_some());
        let mut probes: Vec<f64> = xs.clone();
        probes.extend(xs.iter().map(|x| x + 0.0004));
        probes.extend(xs.iter().map(|x| x - 1e-15));
        probes.extend([-5.0, -0.3000001, 0.7, 0.70000001, 9.0, f64::NAN]);
        for x in probes {
            let (fast, searched) = (bed.sample(x, 0.0), profile(&xs, &zs, x, None));
            assert_eq!(fast.z.to_bits(), searched.z.to_bits(), "z at {x}");
            assert_eq!(
                fast.dz_dx.to_bits(),
                searched.dz_dx.to_bits(),
                "slope at {x}"
            );
        }
        let uneven = BedSurface::new(&Bed::Profile {
            x: vec![0.0, 1.0, 3.0],
            z: vec![0.0, 1.0, 0.0],
        });
        assert!(uneven.profile_grid.is_none());
    }

    #[test]
    fn profile_is_piecewise_linear() {
        let bed = BedSurface::new(&Bed::Profile {
            x: vec![0.0, 1.0, 3.0],
            z: vec![0.0, 1.0, 0.0],
        });
        assert_eq!(bed.z(0.5, 0.0), 0.5);
        assert_eq!(bed.sample(2.0, 0.0).dz_dx, -0.5);
        assert_eq!(bed.z(2.0, 0.0), 0.5);
    }
}

/// Timings for BENCHMARKS-style figures, run by hand (never asserted):
/// `cargo test --release -p floodsph-sph --lib bed::timing -- --ignored --nocapture`.
#[cfg(test)]
mod timing {
    use super::*;
    use std::time::Instant;

    fn median(mut v: Vec<f64>) -> f64 {
        v.sort_by(|a, b| a.total_cmp(b));
        v[v.len() / 2]
    }

    #[test]
    #[ignore = "timing, run by hand"]
    fn ea_test2_dem_load_and_one_lookup_per_cell() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../data/ea/test2/test2DEM.asc.gz");
        let (mut read, mut parse, mut new, mut lookups, mut scattered) =
            (vec![], vec![], vec![], vec![], vec![]);
        let mut general = vec![];
        let mut checksum = 0.0;
        for _ in 0..5 {
            let t = Instant::now();
            let text = floodsph_scenario::read_ascii_grid_text(&path).unwrap();
            read.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let g = floodsph_scenario::parse_ascii_grid(&text).unwrap();
            parse.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let bed = BedSurface::new(&Bed::Grid(g.clone()));
            new.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            for row in 0..g.nrows {
                for col in 0..g.ncols {
                    let (x, y) = (
                        g.x0 + (col as f64 + 0.3) * g.cell_size,
                        g.y0 + (row as f64 + 0.6) * g.cell_size,
                    );
                    let s = bed.sample(x, y);
                    checksum += s.z + s.dz_dx + s.d2z_dxdy;
                }
            }
            lookups.push(t.elapsed().as_secs_f64());
            // The same through the general path (what every lookup cost before the per-cell
            // flags).
            let t = Instant::now();
            for row in 0..g.nrows {
                for col in 0..g.ncols {
                    let (x, y) = (
                        g.x0 + (col as f64 + 0.3) * g.cell_size,
                        g.y0 + (row as f64 + 0.6) * g.cell_size,
                    );
                    let s = grid(&g, &[], x, y);
                    checksum += s.z + s.dz_dx + s.d2z_dxdy;
                }
            }
            general.push(t.elapsed().as_secs_f64());
            // The same number of lookups at scattered points (a particle's order after
            // reordering is along cells, so this is the pessimistic case for the cache).
            let (w, h) = (g.ncols as f64 * g.cell_size, g.nrows as f64 * g.cell_size);
            let mut state = 0x9e3779b97f4a7c15u64;
            let t = Instant::now();
            for _ in 0..g.ncols * g.nrows {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                let (a, b) = (
                    (state >> 11) as f64 / (1u64 << 53) as f64,
                    (state & 0xffff) as f64 / 65536.0,
                );
                let s = bed.sample(g.x0 + a * w, g.y0 + b * h);
                checksum += s.z;
            }
            scattered.push(t.elapsed().as_secs_f64());
        }
        let cells = 1201.0 * 1201.0;
        println!(
            "test2DEM (1201 x 1201), medians of 5: gunzip + read {:.3} s, parse {:.3} s, \
             BedSurface::new {:.4} s, one lookup per cell {:.3} s ({:.1} ns each; general path \
             {:.1} ns), scattered {:.3} s ({:.1} ns each) [checksum {checksum:.3e}]",
            median(read),
            median(parse),
            median(new),
            median(lookups.clone()),
            median(lookups) / cells * 1e9,
            median(general) / cells * 1e9,
            median(scattered.clone()),
            median(scattered) / cells * 1e9,
        );
    }
}
