//! [`prepare`]: loading the terrain and Manning fields, and the checks that need the domain.
//!
//! Choices made where SCENARIO.md is silent:
//! - Tolerance for "on the edge" and "inside": 1e-6 x the grid's cell size; for a plane or a
//!   profile, which have none, 1e-6 x the domain's largest side.
//! - A 2D boundary segment on a plane lies on one side of the rectangle (a straight segment
//!   across a corner would cut through the domain). On a grid, both ends lie on the domain's
//!   edge (the grid's outer edge, or an edge between a cell with data and a NODATA cell) and
//!   every point along the segment lies within a cell of that edge, so a staircase edge of a
//!   masked DEM may be spanned by one diagonal segment, but a segment through the interior is
//!   refused.
//! - 1D: each end of the channel takes at most one boundary.
//! - A line gauge has both ends in the domain's bounding rectangle and passes through at least
//!   one domain cell (it may reach over NODATA banks); a point gauge lies in a domain cell.
//! - An initial-water region must overlap the domain with a positive area (1D: length); on a
//!   grid, a box must overlap a domain cell and a polygon contain a vertex in a domain cell or a
//!   domain cell's centre.
//! - A Manning grid must give a value under the whole domain (every domain cell's centre of a
//!   grid terrain; every part of a plane).

use crate::ascii_grid::{parse_ascii_grid, read_ascii_grid_text};
use crate::model::*;
use crate::types::*;
use crate::{validate, FileAccess, ScenarioError};

type Check = Result<(), ScenarioError>;

fn fail<T>(path: impl Into<String>, message: impl Into<String>) -> Result<T, ScenarioError> {
    Err(ScenarioError::invalid(path, message))
}

/// Validate the scenario, load its terrain and Manning fields and check everything that
/// depends on the domain. `ascii_grid_file` paths are read as `files` allows.
pub fn prepare(scenario: &Scenario, files: FileAccess<'_>) -> Result<Prepared, ScenarioError> {
    // Cheap, and `prepare` may be given a scenario that did not come through `parse`.
    validate(scenario)?;
    let dims = scenario.dimensions;
    let bed = load_bed(&scenario.terrain, dims, files)?;
    let manning = load_manning(&scenario.manning, files)?;
    let domain = Domain::of(&bed);
    if let ManningField::Grid(m) = &manning {
        manning_covers(m, &domain)?;
    }
    check_boundaries(&scenario.boundaries, &domain)?;
    check_gauges(&scenario.gauges, &domain)?;
    check_initial_water(&scenario.initial_water, &domain)?;
    Ok(Prepared {
        scenario: scenario.clone(),
        bed,
        manning,
        output_interval_s: scenario
            .output
            .interval_s
            .unwrap_or(scenario.duration_s / 100.0),
        channel_width_m: if dims == 1 {
            scenario.channel.as_ref().map_or(1.0, |c| c.width_m)
        } else {
            1.0
        },
    })
}

fn from_inline(g: &InlineGrid) -> Grid {
    Grid {
        x0: g.x0,
        y0: g.y0,
        cell_size: g.cell_size,
        ncols: g.ncols,
        nrows: g.nrows,
        values: g.z.iter().map(|v| v.unwrap_or(f64::NAN)).collect(),
    }
}

fn grid_from_text(path: &str, text: &str) -> Result<Grid, ScenarioError> {
    parse_ascii_grid(text).or_else(|e| fail(path, e.to_string()))
}

fn grid_from_file(path: &str, name: &str, files: FileAccess<'_>) -> Result<Grid, ScenarioError> {
    let FileAccess::RelativeTo(dir) = files else {
        return fail(
            path,
            "ascii_grid_file is not accepted by the server; send the grid's text in ascii_grid",
        );
    };
    let file = dir.join(name);
    let text = read_ascii_grid_text(&file)
        .or_else(|e| fail(path, format!("cannot read {}: {e}", file.display())))?;
    parse_ascii_grid(&text).or_else(|e| fail(path, format!("{}: {e}", file.display())))
}

fn load_bed(terrain: &Terrain, dims: u8, files: FileAccess<'_>) -> Result<Bed, ScenarioError> {
    let (path, grid) = match terrain {
        Terrain::Plane(p) => {
            // `validate` checked the extent's length for the dimension.
            let e = &p.extent;
            return Ok(match (dims, e.as_slice()) {
                (1, &[xmin, xmax]) => Bed::Plane {
                    xmin,
                    ymin: 0.0,
                    xmax,
                    ymax: 0.0,
                    z0: p.z0,
                    slope_x: p.slope_x,
                    slope_y: 0.0,
                },
                (_, &[xmin, ymin, xmax, ymax]) => Bed::Plane {
                    xmin,
                    ymin,
                    xmax,
                    ymax,
                    z0: p.z0,
                    slope_x: p.slope_x,
                    slope_y: p.slope_y,
                },
                _ => return fail("terrain.plane.extent", "has the wrong length"),
            });
        }
        Terrain::Profile(p) => {
            return Ok(Bed::Profile {
                x: p.x.clone(),
                z: p.z.clone(),
            })
        }
        Terrain::Grid(g) => return Ok(Bed::Grid(from_inline(g))),
        Terrain::AsciiGrid(text) => (
            "terrain.ascii_grid",
            grid_from_text("terrain.ascii_grid", text)?,
        ),
        Terrain::AsciiGridFile(name) => (
            "terrain.ascii_grid_file",
            grid_from_file("terrain.ascii_grid_file", name, files)?,
        ),
    };
    if grid.values.iter().all(|v| v.is_nan()) {
        return fail(path, "every cell is NODATA: the domain is empty");
    }
    Ok(Bed::Grid(grid))
}

fn load_manning(m: &Manning, files: FileAccess<'_>) -> Result<ManningField, ScenarioError> {
    let (path, grid) = match m {
        Manning::Uniform(n) => return Ok(ManningField::Uniform(*n)),
        Manning::Grid(ManningGrid::Grid(g)) => return Ok(ManningField::Grid(from_inline(g))),
        Manning::Grid(ManningGrid::AsciiGrid(text)) => (
            "manning.ascii_grid",
            grid_from_text("manning.ascii_grid", text)?,
        ),
        Manning::Grid(ManningGrid::AsciiGridFile(name)) => (
            "manning.ascii_grid_file",
            grid_from_file("manning.ascii_grid_file", name, files)?,
        ),
    };
    if let Some(i) = grid.values.iter().position(|&n| n < 0.0) {
        let (row, col) = (i / grid.ncols + 1, i % grid.ncols + 1);
        return fail(
            path,
            format!(
                "row {row}, value {col}: Manning's n must be >= 0, found {}",
                grid.values[i]
            ),
        );
    }
    Ok(ManningField::Grid(grid))
}

/// The domain, as the checks see it.
enum Domain<'a> {
    /// A plane (2D).
    Rect {
        xmin: f64,
        ymin: f64,
        xmax: f64,
        ymax: f64,
    },
    /// A grid's cells with data (2D).
    Cells(&'a Grid),
    /// A 1D channel.
    Line { xmin: f64, xmax: f64 },
}

impl<'a> Domain<'a> {
    fn of(bed: &'a Bed) -> Self {
        match bed {
            Bed::Grid(g) => Domain::Cells(g),
            Bed::Plane {
                xmin,
                ymin,
                xmax,
                ymax,
                ..
            } if ymin < ymax => Domain::Rect {
                xmin: *xmin,
                ymin: *ymin,
                xmax: *xmax,
                ymax: *ymax,
            },
            _ => {
                let (xmin, _, xmax, _) = bed.extent();
                Domain::Line { xmin, xmax }
            }
        }
    }

    fn tolerance(&self) -> f64 {
        1e-6 * match self {
            Domain::Rect {
                xmin,
                ymin,
                xmax,
                ymax,
            } => (xmax - xmin).max(ymax - ymin),
            Domain::Cells(g) => g.cell_size,
            Domain::Line { xmin, xmax } => xmax - xmin,
        }
    }

    /// `(xmin, ymin, xmax, ymax)`.
    fn bounds(&self) -> (f64, f64, f64, f64) {
        match self {
            Domain::Rect {
                xmin,
                ymin,
                xmax,
                ymax,
            } => (*xmin, *ymin, *xmax, *ymax),
            Domain::Cells(g) => g.extent(),
            Domain::Line { xmin, xmax } => (*xmin, 0.0, *xmax, 0.0),
        }
    }

    fn in_bounds(&self, p: [f64; 2]) -> bool {
        let (xmin, ymin, xmax, ymax) = self.bounds();
        let tol = self.tolerance();
        p[0] >= xmin - tol && p[0] <= xmax + tol && p[1] >= ymin - tol && p[1] <= ymax + tol
    }

    /// Whether a 2D point lies in the domain (edges included, within the tolerance).
    fn contains(&self, p: [f64; 2]) -> bool {
        match self {
            Domain::Cells(g) => {
                let tol = self.tolerance();
                // Nudged, so a point on the edge of a domain cell counts whichever cell
                // `cell_of` picks.
                [(0.0, 0.0), (tol, 0.0), (-tol, 0.0), (0.0, tol), (0.0, -tol)]
                    .iter()
                    .any(|(dx, dy)| g.contains(p[0] + dx, p[1] + dy))
            }
            _ => self.in_bounds(p),
        }
    }

    fn describe(&self) -> String {
        let (xmin, ymin, xmax, ymax) = self.bounds();
        match self {
            Domain::Rect { .. } => format!("the rectangle x {xmin}..{xmax}, y {ymin}..{ymax}"),
            Domain::Cells(_) => {
                format!("the grid x {xmin}..{xmax}, y {ymin}..{ymax}, without its NODATA cells")
            }
            Domain::Line { .. } => format!("the channel x {xmin}..{xmax}"),
        }
    }
}

fn manning_covers(m: &Grid, domain: &Domain) -> Check {
    let defined = |x: f64, y: f64| {
        m.cell_of(x, y)
            .and_then(|(c, r)| m.get(c, r))
            .is_some_and(|n| !n.is_nan())
    };
    let uncovered = |x: f64, y: f64| {
        fail(
            "manning",
            format!("the Manning grid has no value at ({x}, {y}), inside the domain"),
        )
    };
    match domain {
        Domain::Cells(g) => {
            for row in 0..g.nrows {
                for col in 0..g.ncols {
                    let (x, y) = g.cell_centre(col, row);
                    if g.is_domain_cell(col as isize, row as isize) && !defined(x, y) {
                        return uncovered(x, y);
                    }
                }
            }
            Ok(())
        }
        Domain::Rect { .. } => {
            let (xmin, ymin, xmax, ymax) = domain.bounds();
            let tol = 1e-6 * m.cell_size;
            for (x, y) in [(xmin, ymin), (xmax, ymax)] {
                let (mx0, my0, mx1, my1) = m.extent();
                if x < mx0 - tol || x > mx1 + tol || y < my0 - tol || y > my1 + tol {
                    return uncovered(x, y);
                }
            }
            // Every Manning cell that overlaps the rectangle has a value.
            for row in 0..m.nrows {
                for col in 0..m.ncols {
                    let (cx, cy) = m.cell_centre(col, row);
                    let half = 0.5 * m.cell_size;
                    let overlaps = cx + half > xmin
                        && cx - half < xmax
                        && cy + half > ymin
                        && cy - half < ymax;
                    if overlaps && !m.is_domain_cell(col as isize, row as isize) {
                        return uncovered(cx.clamp(xmin, xmax), cy.clamp(ymin, ymax));
                    }
                }
            }
            Ok(())
        }
        // `validate` refuses Manning grids in 1D.
        Domain::Line { .. } => fail("manning", "a Manning grid is 2D only"),
    }
}

/// Sides of the rectangle the point lies on, as bits (W, E, S, N).
fn rect_sides(domain: &Domain, p: [f64; 2]) -> u8 {
    let (xmin, ymin, xmax, ymax) = domain.bounds();
    let tol = domain.tolerance();
    let along_y = p[1] >= ymin - tol && p[1] <= ymax + tol;
    let along_x = p[0] >= xmin - tol && p[0] <= xmax + tol;
    let mut sides = 0;
    if along_y && (p[0] - xmin).abs() <= tol {
        sides |= 1;
    }
    if along_y && (p[0] - xmax).abs() <= tol {
        sides |= 2;
    }
    if along_x && (p[1] - ymin).abs() <= tol {
        sides |= 4;
    }
    if along_x && (p[1] - ymax).abs() <= tol {
        sides |= 8;
    }
    sides
}

/// Index ranges of the cells touching coordinate `f` (in cells): both neighbours if `f` is on
/// a grid line, else the one cell containing it. Second value: whether it is on a line.
fn touching(f: f64, tol: f64) -> (isize, isize, bool) {
    let nearest = f.round();
    if (f - nearest).abs() <= tol {
        (nearest as isize - 1, nearest as isize, true)
    } else {
        let c = f.floor() as isize;
        (c, c, false)
    }
}

/// Whether the point lies on the grid domain's edge: on a grid line, with a domain cell on one
/// side and a non-domain cell (NODATA or off the grid) on the other.
fn on_grid_edge(g: &Grid, p: [f64; 2]) -> bool {
    let fx = (p[0] - g.x0) / g.cell_size;
    let fy = (p[1] - g.y0) / g.cell_size;
    // Far off the grid (this also keeps the index arithmetic below from overflowing).
    if !(fx >= -1.0 && fy >= -1.0 && fx <= g.ncols as f64 + 1.0 && fy <= g.nrows as f64 + 1.0) {
        return false;
    }
    let (c0, c1, on_x_line) = touching(fx, 1e-6);
    let (r0, r1, on_y_line) = touching(fy, 1e-6);
    if !(on_x_line || on_y_line) {
        return false;
    }
    let (mut inside, mut outside) = (false, false);
    for c in c0..=c1 {
        for r in r0..=r1 {
            if g.is_domain_cell(c, r) {
                inside = true;
            } else {
                outside = true;
            }
        }
    }
    inside && outside
}

/// Whether the point is within a cell of the grid domain's edge: the 3x3 cells around it hold
/// both domain and non-domain cells.
fn near_grid_edge(g: &Grid, p: [f64; 2]) -> bool {
    let c = ((p[0] - g.x0) / g.cell_size).floor();
    let r = ((p[1] - g.y0) / g.cell_size).floor();
    if !(c >= -2.0 && r >= -2.0 && c <= g.ncols as f64 + 2.0 && r <= g.nrows as f64 + 2.0) {
        return false;
    }
    let (c, r) = (c as isize, r as isize);
    let (mut inside, mut outside) = (false, false);
    for dc in -1..=1 {
        for dr in -1..=1 {
            if g.is_domain_cell(c + dc, r + dr) {
                inside = true;
            } else {
                outside = true;
            }
        }
    }
    inside && outside
}

/// Points along a segment at most `step` apart, ends included (at most about a million).
fn samples(s: &[[f64; 2]; 2], step: f64) -> impl Iterator<Item = [f64; 2]> {
    let [a, b] = *s;
    let length = (b[0] - a[0]).hypot(b[1] - a[1]);
    let n = (length / step).ceil().clamp(1.0, 1e6) as usize;
    (0..=n).map(move |i| {
        let t = i as f64 / n as f64;
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    })
}

fn fmt_point(p: [f64; 2]) -> String {
    format!("({}, {})", p[0], p[1])
}

fn check_boundaries(boundaries: &[Boundary], domain: &Domain) -> Check {
    let mut ends_taken: [Option<usize>; 2] = [None, None];
    for (i, b) in boundaries.iter().enumerate() {
        let path = format!("boundaries[{i}]");
        match domain {
            Domain::Line { xmin, xmax } => {
                let Some(x) = b.x() else {
                    return fail(path, "a 1D boundary needs `x`");
                };
                let tol = domain.tolerance();
                let end = if (x - xmin).abs() <= tol {
                    0
                } else if (x - xmax).abs() <= tol {
                    1
                } else {
                    return fail(
                        format!("{path}.x"),
                        format!("x = {x} is not an end of the channel ({xmin} or {xmax})"),
                    );
                };
                if let Some(first) = ends_taken[end].replace(i) {
                    return fail(
                        format!("{path}.x"),
                        format!(
                            "the channel end x = {x} already has a boundary (boundaries[{first}])"
                        ),
                    );
                }
            }
            Domain::Rect { .. } | Domain::Cells(_) => {
                let Some(s) = b.segment() else {
                    return fail(path, "a 2D boundary needs `segment`");
                };
                for (j, &p) in s.iter().enumerate() {
                    let on_edge = match domain {
                        Domain::Cells(g) => on_grid_edge(g, p),
                        _ => rect_sides(domain, p) != 0,
                    };
                    if !on_edge {
                        return fail(
                            format!("{path}.segment[{j}]"),
                            format!(
                                "end {} is not on the domain's edge ({})",
                                fmt_point(p),
                                domain.describe()
                            ),
                        );
                    }
                }
                let along_edge = match domain {
                    Domain::Cells(g) => {
                        samples(s, 0.5 * g.cell_size).find(|&p| !near_grid_edge(g, p))
                    }
                    _ if rect_sides(domain, s[0]) & rect_sides(domain, s[1]) == 0 => {
                        Some([0.5 * (s[0][0] + s[1][0]), 0.5 * (s[0][1] + s[1][1])])
                    }
                    _ => None,
                };
                if let Some(p) = along_edge {
                    return fail(
                        format!("{path}.segment"),
                        format!(
                            "the segment from {} to {} crosses the domain's interior at {}: a boundary must follow the domain's edge ({})",
                            fmt_point(s[0]),
                            fmt_point(s[1]),
                            fmt_point(p),
                            domain.describe()
                        ),
                    );
                }
            }
        }
    }
    Ok(())
}

fn check_gauges(gauges: &[Gauge], domain: &Domain) -> Check {
    for (i, g) in gauges.iter().enumerate() {
        let outside = |what: String| {
            fail(
                format!("gauges[{i}]"),
                format!(
                    "gauge {} {what} is outside the domain ({})",
                    g.name,
                    domain.describe()
                ),
            )
        };
        match (domain, &g.segment, g.x) {
            (Domain::Line { xmin, xmax }, _, Some(x)) => {
                let tol = domain.tolerance();
                if !(x >= xmin - tol && x <= xmax + tol) {
                    return outside(format!("at x = {x}"));
                }
            }
            (_, Some(s), _) => {
                let inside = s.iter().all(|&p| domain.in_bounds(p))
                    && match domain {
                        Domain::Cells(grid) => {
                            samples(s, 0.25 * grid.cell_size).any(|p| domain.contains(p))
                        }
                        _ => true,
                    };
                if !inside {
                    return outside(format!("from {} to {}", fmt_point(s[0]), fmt_point(s[1])));
                }
            }
            (_, None, Some(x)) => {
                let p = [x, g.y.unwrap_or(0.0)];
                if !domain.contains(p) {
                    return outside(format!("at {}", fmt_point(p)));
                }
            }
            // `validate` ensures a point gauge has `x`.
            (_, None, None) => return fail(format!("gauges[{i}]"), "a gauge needs `x`"),
        }
    }
    Ok(())
}

fn check_initial_water(regions: &[WaterRegion], domain: &Domain) -> Check {
    for (i, r) in regions.iter().enumerate() {
        let (field, covers) = match (&r.bbox, &r.polygon) {
            (Some(b), _) => ("box", box_covers(b, domain)),
            (None, Some(poly)) => ("polygon", polygon_covers(poly, domain)),
            (None, None) => ("", true),
        };
        if !covers {
            return fail(
                format!("initial_water[{i}].{field}"),
                format!(
                    "the region covers no part of the domain ({})",
                    domain.describe()
                ),
            );
        }
    }
    Ok(())
}

fn box_covers(b: &[f64], domain: &Domain) -> bool {
    let (xmin, ymin, xmax, ymax) = domain.bounds();
    match (domain, b) {
        (Domain::Line { .. }, &[bx0, bx1]) => bx0.max(xmin) < bx1.min(xmax),
        (Domain::Rect { .. }, &[bx0, by0, bx1, by1]) => {
            bx0.max(xmin) < bx1.min(xmax) && by0.max(ymin) < by1.min(ymax)
        }
        (Domain::Cells(g), &[bx0, by0, bx1, by1]) => {
            // Cells overlapping the box with a positive area.
            let cs = g.cell_size;
            let c0 = ((bx0 - g.x0) / cs).floor().max(0.0);
            let c1 = ((bx1 - g.x0) / cs).ceil().min(g.ncols as f64);
            let r0 = ((by0 - g.y0) / cs).floor().max(0.0);
            let r1 = ((by1 - g.y0) / cs).ceil().min(g.nrows as f64);
            if !(c0 < c1 && r0 < r1) {
                return false;
            }
            let (c0, c1, r0, r1) = (c0 as usize, c1 as usize, r0 as usize, r1 as usize);
            (r0..r1).any(|r| (c0..c1).any(|c| g.is_domain_cell(c as isize, r as isize)))
        }
        _ => false,
    }
}

/// Even-odd rule.
fn point_in_polygon(p: [f64; 2], poly: &[[f64; 2]]) -> bool {
    let mut inside = false;
    let mut j = poly.len().wrapping_sub(1);
    for (i, &a) in poly.iter().enumerate() {
        let Some(&b) = poly.get(j) else { break };
        if (a[1] > p[1]) != (b[1] > p[1])
            && p[0] < (b[0] - a[0]) * (p[1] - a[1]) / (b[1] - a[1]) + a[0]
        {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Sutherland-Hodgman: the polygon clipped to the rectangle; its area tells the overlap.
fn clipped_area(poly: &[[f64; 2]], (xmin, ymin, xmax, ymax): (f64, f64, f64, f64)) -> f64 {
    // Each half-plane as (axis, bound, keep values >= bound).
    let planes = [
        (0, xmin, true),
        (0, xmax, false),
        (1, ymin, true),
        (1, ymax, false),
    ];
    let mut points = poly.to_vec();
    for (axis, bound, keep_above) in planes {
        let inside = |p: &[f64; 2]| {
            if keep_above {
                p[axis] >= bound
            } else {
                p[axis] <= bound
            }
        };
        let mut out = Vec::with_capacity(points.len() + 4);
        for (k, &cur) in points.iter().enumerate() {
            let prev = points[(k + points.len() - 1) % points.len()];
            let cross = || {
                let t = (bound - prev[axis]) / (cur[axis] - prev[axis]);
                [
                    prev[0] + t * (cur[0] - prev[0]),
                    prev[1] + t * (cur[1] - prev[1]),
                ]
            };
            match (inside(&prev), inside(&cur)) {
                (true, true) => out.push(cur),
                (true, false) => out.push(cross()),
                (false, true) => {
                    out.push(cross());
                    out.push(cur);
                }
                (false, false) => {}
            }
        }
        points = out;
        if points.is_empty() {
            return 0.0;
        }
    }
    let n = points.len();
    0.5 * (0..n)
        .map(|i| {
            let (a, b) = (points[i], points[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        .abs()
}

fn polygon_covers(poly: &[[f64; 2]], domain: &Domain) -> bool {
    match domain {
        Domain::Rect { .. } => clipped_area(poly, domain.bounds()) > 0.0,
        Domain::Cells(g) => {
            if poly.iter().any(|&p| g.contains(p[0], p[1])) {
                return true;
            }
            // Domain cells whose centre lies in the polygon, within its bounding box.
            let (mut bx0, mut by0, mut bx1, mut by1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
            for p in poly {
                bx0 = bx0.min(p[0]);
                by0 = by0.min(p[1]);
                bx1 = bx1.max(p[0]);
                by1 = by1.max(p[1]);
            }
            let cs = g.cell_size;
            let c0 = ((bx0 - g.x0) / cs).floor().max(0.0) as usize;
            let c1 = ((bx1 - g.x0) / cs).ceil().clamp(0.0, g.ncols as f64) as usize;
            let r0 = ((by0 - g.y0) / cs).floor().max(0.0) as usize;
            let r1 = ((by1 - g.y0) / cs).ceil().clamp(0.0, g.nrows as f64) as usize;
            (r0..r1).any(|r| {
                (c0..c1).any(|c| {
                    let (x, y) = g.cell_centre(c, r);
                    g.is_domain_cell(c as isize, r as isize) && point_in_polygon([x, y], poly)
                })
            })
        }
        // `validate` refuses polygons in 1D.
        Domain::Line { .. } => false,
    }
}
