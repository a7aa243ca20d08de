//! [`validate`]: the checks that need neither files nor the terrain's contents.

use crate::types::*;
use crate::ScenarioError;
use std::collections::HashMap;

/// `numerics.cfl` must lie in `(CFL_RANGE.0, CFL_RANGE.1]`.
pub const CFL_RANGE: (f64, f64) = (0.0, 1.0);
/// `numerics.smoothing_ratio` must lie in `[SMOOTHING_RATIO_RANGE.0, SMOOTHING_RATIO_RANGE.1]`:
/// below 1 a particle barely sees its neighbours; above 3 the kernel spans so many particles
/// that the run is slow and over-smoothed for no gain.
pub const SMOOTHING_RATIO_RANGE: (f64, f64) = (1.0, 3.0);

/// `numerics.lattice_shear_stiffness` must lie in this range: at the default CFL 0.4 the settled
/// lake over LeVeque's steep bump needs about 0.5 and the explicit step breaks at 0.7.
pub const LATTICE_SHEAR_STIFFNESS_RANGE: (f64, f64) = (0.0, 0.5);
/// At most this many output intervals in a run (`duration_s / output.interval_s`): guards
/// against a tiny interval filling the disk.
pub const MAX_OUTPUT_STEPS: f64 = 1e6;

type Check = Result<(), ScenarioError>;

fn fail(path: impl Into<String>, message: impl Into<String>) -> Check {
    Err(ScenarioError::invalid(path, message))
}

fn finite(path: &str, v: f64) -> Check {
    if v.is_finite() {
        Ok(())
    } else {
        fail(path, format!("must be a finite number, found {v}"))
    }
}

/// v finite and within [lo, hi]; `why` (empty, or " (...)") follows the range in the message.
fn within(path: &str, v: f64, (lo, hi): (f64, f64), why: &str) -> Check {
    finite(path, v)?;
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        fail(path, format!("must be in [{lo}, {hi}]{why}, found {v}"))
    }
}

fn positive(path: &str, v: f64) -> Check {
    finite(path, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        fail(path, format!("must be > 0, found {v}"))
    }
}

fn non_negative(path: &str, v: f64) -> Check {
    finite(path, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        fail(path, format!("must be >= 0, found {v}"))
    }
}

/// A rule for one value: `Err(message)` if it is refused.
type ValueRule = fn(f64) -> Result<(), String>;

fn any_finite(v: f64) -> Result<(), String> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!("must be a finite number, found {v}"))
    }
}

fn at_least_zero(v: f64) -> Result<(), String> {
    any_finite(v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(format!("must be >= 0, found {v}"))
    }
}

fn above_zero(v: f64) -> Result<(), String> {
    any_finite(v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(format!("must be > 0, found {v}"))
    }
}

/// Checks that need no terrain: types, ranges, series, names. The first error is returned.
///
/// The rules (SCENARIO.md "Bad input", and where it is silent):
/// - `version` is 1; `dimensions` is 1 or 2; `duration_s` > 0.
/// - Terrain: 2D takes `grid`, `ascii_grid`, `ascii_grid_file` or `plane`; 1D takes `plane` or
///   `profile` only (a DEM row would be a `profile`: one bed form per dimension keeps the solver
///   simple). Grids: `cell_size` > 0, `ncols`, `nrows` >= 1, `z` has `ncols x nrows` values, not
///   all null. Plane: `extent` has 4 numbers (1D: 2), min < max; in 1D `slope_y` is 0. Profile:
///   >= 2 points, `x` strictly increasing, as many `z` as `x`.
/// - `channel` only in 1D, `width_m` > 0 (1D without `channel`: 1 m wide).
/// - `manning` >= 0; a Manning grid (values >= 0, null for "no value") is 2D only.
/// - Initial water: exactly one of `box`/`polygon` and one of `level`/`depth`; a box has 4
///   numbers (1D: 2) with min < max; a polygon (2D only) has >= 3 points and a non-zero area;
///   `depth` >= 0; `velocity` has 2 numbers (1D: 1).
/// - Boundaries: 2D needs `segment` (two distinct points) and no `x`; 1D needs `x` and no
///   `segment`. Series: >= 1 point, finite, times strictly increasing (negative times are
///   allowed), discharge >= 0, `velocity_m_s` > 0 (the inflow depth is Q / (v width)).
/// - Gauges: names non-empty and unique; a point gauge has `x` (and `y` in 2D, none in 1D), a
///   line gauge has `segment` (2D only, two distinct points), never both.
/// - Output: `interval_s` > 0 and at most [`MAX_OUTPUT_STEPS`] intervals in the run,
///   `wet_depth_m` >= 0, `extent_cell_size_m` > 0.
/// - Numerics: `particle_spacing_m` > 0, `cfl` in (0, 1], `smoothing_ratio` in [1, 3],
///   `min_friction_depth_m` > 0.
pub fn validate(scenario: &Scenario) -> Result<(), ScenarioError> {
    if scenario.version != 1 {
        return fail(
            "version",
            format!(
                "unsupported version {}; this engine reads version 1",
                scenario.version
            ),
        );
    }
    let dims = scenario.dimensions;
    if dims != 1 && dims != 2 {
        return fail("dimensions", format!("must be 1 or 2, found {dims}"));
    }
    positive("duration_s", scenario.duration_s)?;
    terrain(&scenario.terrain, dims)?;
    if let Some(channel) = &scenario.channel {
        if dims != 1 {
            return fail(
                "channel",
                "`channel` is for 1D scenarios (dimensions 1); a 2D scenario has none",
            );
        }
        positive("channel.width_m", channel.width_m)?;
    }
    manning(&scenario.manning, dims)?;
    for (i, region) in scenario.initial_water.iter().enumerate() {
        water_region(&format!("initial_water[{i}]"), region, dims)?;
    }
    for (i, b) in scenario.boundaries.iter().enumerate() {
        boundary(&format!("boundaries[{i}]"), b, dims)?;
    }
    gauges(&scenario.gauges, dims)?;
    output(&scenario.output, scenario.duration_s)?;
    numerics(&scenario.numerics)?;
    let n = &scenario.numerics;
    if n.lattice_shear_stiffness() != 0.0 && dims != 2 {
        return fail(
            "numerics.lattice_shear_stiffness",
            "is for 2D scenarios (a 1D lattice has no shear)".to_string(),
        );
    }
    if n.lattice_shear_correction() {
        // Its coefficient is fitted to the square lattice of the cubic spline at 1.2 spacings.
        let fitted = dims == 2
            && n.kernel() == KernelShape::CubicSpline
            && (n.smoothing_ratio() - 1.2).abs() < 1e-9;
        if !fitted {
            return fail(
                "numerics.lattice_shear_correction",
                "is for 2D scenarios with the cubic spline kernel at smoothing_ratio 1.2 \
                 (its coefficient is fitted to that lattice)"
                    .to_string(),
            );
        }
    }
    settling(scenario)
}

/// Settling damps the water toward rest in a closed domain: water moving, entering or leaving
/// at t = 0 would be lost to it or booked before the run.
fn settling(scenario: &Scenario) -> Check {
    let Some(s) = scenario.numerics.initial_settling_s else {
        return Ok(());
    };
    let path = "numerics.initial_settling_s";
    positive(path, s)?;
    if !scenario.boundaries.is_empty() {
        return fail(
            path,
            format!(
                "settles a lake in a closed domain; this scenario has {} open boundaries (remove them or this field)",
                scenario.boundaries.len()
            ),
        );
    }
    if let Some(i) = scenario.initial_water.iter().position(|w| {
        w.velocity
            .as_ref()
            .is_some_and(|v| v.iter().any(|&c| c != 0.0))
    }) {
        return fail(
            path,
            format!("settles water at rest; initial_water[{i}] has a velocity"),
        );
    }
    Ok(())
}

fn terrain(terrain: &Terrain, dims: u8) -> Check {
    match terrain {
        Terrain::Grid(_) | Terrain::AsciiGrid(_) | Terrain::AsciiGridFile(_) if dims == 1 => {
            let form = match terrain {
                Terrain::Grid(_) => "grid",
                Terrain::AsciiGrid(_) => "ascii_grid",
                _ => "ascii_grid_file",
            };
            fail(
                format!("terrain.{form}"),
                "a grid terrain is 2D only; a 1D scenario needs a `plane` or `profile`",
            )
        }
        Terrain::Profile(_) if dims == 2 => fail(
            "terrain.profile",
            "a profile is 1D only; a 2D scenario needs a `grid`, `ascii_grid`, `ascii_grid_file` or `plane`",
        ),
        Terrain::Grid(g) => {
            inline_grid("terrain.grid", g, any_finite)?;
            if g.z.iter().all(Option::is_none) {
                return fail("terrain.grid.z", "every cell is null: the domain is empty");
            }
            Ok(())
        }
        Terrain::AsciiGrid(_) => Ok(()),
        Terrain::AsciiGridFile(path) => file_name("terrain.ascii_grid_file", path),
        Terrain::Plane(p) => plane(p, dims),
        Terrain::Profile(p) => profile(p),
    }
}

fn file_name(path: &str, name: &str) -> Check {
    if name.trim().is_empty() {
        return fail(path, "must name a file");
    }
    Ok(())
}

fn inline_grid(path: &str, g: &InlineGrid, rule: ValueRule) -> Check {
    finite(&format!("{path}.x0"), g.x0)?;
    finite(&format!("{path}.y0"), g.y0)?;
    positive(&format!("{path}.cell_size"), g.cell_size)?;
    if g.ncols == 0 {
        return fail(format!("{path}.ncols"), "must be at least 1");
    }
    if g.nrows == 0 {
        return fail(format!("{path}.nrows"), "must be at least 1");
    }
    let expected = g.ncols.checked_mul(g.nrows);
    if expected != Some(g.z.len()) {
        return fail(
            format!("{path}.z"),
            format!(
                "expected ncols x nrows = {} x {} values, found {}",
                g.ncols,
                g.nrows,
                g.z.len()
            ),
        );
    }
    for (i, v) in g.z.iter().enumerate() {
        if let Some(v) = v {
            rule(*v).or_else(|m| fail(format!("{path}.z[{i}]"), m))?;
        }
    }
    Ok(())
}

/// A `[xmin, ymin, xmax, ymax]` (1D: `[xmin, xmax]`) rectangle.
fn rectangle(path: &str, values: &[f64], dims: u8) -> Check {
    let expected = if dims == 1 {
        "2 numbers [xmin, xmax]"
    } else {
        "4 numbers [xmin, ymin, xmax, ymax]"
    };
    if values.len() != 2 * dims as usize {
        return fail(path, format!("expected {expected}, found {}", values.len()));
    }
    for (i, v) in values.iter().enumerate() {
        finite(&format!("{path}[{i}]"), *v)?;
    }
    let half = dims as usize;
    for (axis, name) in ["x", "y"].iter().enumerate().take(half) {
        let (lo, hi) = (values[axis], values[axis + half]);
        if lo >= hi {
            return fail(path, format!("{name}min ({lo}) must be < {name}max ({hi})"));
        }
    }
    Ok(())
}

fn plane(p: &Plane, dims: u8) -> Check {
    rectangle("terrain.plane.extent", &p.extent, dims)?;
    finite("terrain.plane.z0", p.z0)?;
    finite("terrain.plane.slope_x", p.slope_x)?;
    finite("terrain.plane.slope_y", p.slope_y)?;
    if dims == 1 && p.slope_y != 0.0 {
        return fail(
            "terrain.plane.slope_y",
            "must be 0 (or absent) in 1D, where y is ignored",
        );
    }
    Ok(())
}

fn profile(p: &Profile) -> Check {
    if p.x.len() < 2 {
        return fail(
            "terrain.profile.x",
            format!("needs at least 2 points, found {}", p.x.len()),
        );
    }
    if p.z.len() != p.x.len() {
        return fail(
            "terrain.profile.z",
            format!("has {} values, but x has {}", p.z.len(), p.x.len()),
        );
    }
    for (i, x) in p.x.iter().enumerate() {
        finite(&format!("terrain.profile.x[{i}]"), *x)?;
        if let Some(prev) = i.checked_sub(1).and_then(|j| p.x.get(j)) {
            if x <= prev {
                return fail(
                    format!("terrain.profile.x[{i}]"),
                    format!("x must increase ({x} after {prev})"),
                );
            }
        }
    }
    for (i, z) in p.z.iter().enumerate() {
        finite(&format!("terrain.profile.z[{i}]"), *z)?;
    }
    Ok(())
}

fn manning(m: &Manning, dims: u8) -> Check {
    match m {
        Manning::Uniform(n) => non_negative("manning", *n),
        Manning::Grid(_) if dims == 1 => fail(
            "manning",
            "a Manning grid is 2D only; in 1D give one number",
        ),
        Manning::Grid(ManningGrid::Grid(g)) => inline_grid("manning.grid", g, at_least_zero),
        Manning::Grid(ManningGrid::AsciiGrid(_)) => Ok(()),
        Manning::Grid(ManningGrid::AsciiGridFile(name)) => {
            file_name("manning.ascii_grid_file", name)
        }
    }
}

fn point(path: &str, p: &[f64; 2]) -> Check {
    finite(&format!("{path}[0]"), p[0])?;
    finite(&format!("{path}[1]"), p[1])
}

fn segment(path: &str, s: &[[f64; 2]; 2]) -> Check {
    point(&format!("{path}[0]"), &s[0])?;
    point(&format!("{path}[1]"), &s[1])?;
    if s[0] == s[1] {
        return fail(path, "the two ends are the same point");
    }
    Ok(())
}

/// Twice the signed area of a polygon (shoelace).
fn doubled_area(points: &[[f64; 2]]) -> f64 {
    let n = points.len();
    (0..n)
        .map(|i| {
            let (a, b) = (points[i], points[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum()
}

fn water_region(path: &str, r: &WaterRegion, dims: u8) -> Check {
    match (&r.bbox, &r.polygon) {
        (None, None) => return fail(path, "a region needs `box` or `polygon`"),
        (Some(_), Some(_)) => {
            return fail(path, "a region has either `box` or `polygon`, not both")
        }
        (Some(b), None) => rectangle(&format!("{path}.box"), b, dims)?,
        (None, Some(poly)) => {
            let ppath = format!("{path}.polygon");
            if dims == 1 {
                return fail(
                    ppath,
                    "a polygon is 2D only; in 1D give `box`: [xmin, xmax]",
                );
            }
            if poly.len() < 3 {
                return fail(
                    ppath,
                    format!("needs at least 3 points, found {}", poly.len()),
                );
            }
            for (i, p) in poly.iter().enumerate() {
                point(&format!("{ppath}[{i}]"), p)?;
            }
            if doubled_area(poly) == 0.0 {
                return fail(ppath, "has zero area");
            }
        }
    }
    match (r.level, r.depth) {
        (None, None) => return fail(path, "a region needs `level` or `depth`"),
        (Some(_), Some(_)) => {
            return fail(path, "a region has either `level` or `depth`, not both")
        }
        (Some(level), None) => finite(&format!("{path}.level"), level)?,
        (None, Some(depth)) => non_negative(&format!("{path}.depth"), depth)?,
    }
    if let Some(v) = &r.velocity {
        let vpath = format!("{path}.velocity");
        let expected = if dims == 1 {
            "1 number [vx]"
        } else {
            "2 numbers [vx, vy]"
        };
        if v.len() != dims as usize {
            return fail(vpath, format!("expected {expected}, found {}", v.len()));
        }
        for (i, c) in v.iter().enumerate() {
            finite(&format!("{vpath}[{i}]"), *c)?;
        }
    }
    Ok(())
}

/// A time series: at least one point, finite times strictly increasing, values by `rule`.
fn series(path: &str, what: &str, s: &[[f64; 2]], rule: ValueRule) -> Check {
    if s.is_empty() {
        return fail(path, "needs at least one point [t, value]");
    }
    let mut prev: Option<f64> = None;
    for (i, &[t, v]) in s.iter().enumerate() {
        let ipath = format!("{path}[{i}]");
        if !t.is_finite() {
            return fail(ipath, format!("time must be a finite number, found {t}"));
        }
        if let Some(p) = prev {
            if t <= p {
                return fail(ipath, format!("time must increase ({t} after {p})"));
            }
        }
        rule(v).or_else(|m| fail(&ipath, format!("{what} {m}")))?;
        prev = Some(t);
    }
    Ok(())
}

fn boundary(path: &str, b: &Boundary, dims: u8) -> Check {
    match (dims, b.segment(), b.x()) {
        (2, None, _) => return fail(path, "a 2D boundary needs `segment`: [[x0, y0], [x1, y1]]"),
        (2, Some(_), Some(_)) => {
            return fail(
                format!("{path}.x"),
                "`x` is for 1D boundaries; a 2D boundary has `segment` only",
            )
        }
        (2, Some(s), None) => segment(&format!("{path}.segment"), s)?,
        (_, _, None) => return fail(path, "a 1D boundary needs `x`, an end of the channel"),
        (_, Some(_), Some(_)) => {
            return fail(
                format!("{path}.segment"),
                "`segment` is for 2D boundaries; a 1D boundary has `x` only",
            )
        }
        (_, None, Some(x)) => finite(&format!("{path}.x"), x)?,
    }
    match b {
        Boundary::Inflow {
            discharge,
            velocity_m_s,
            ..
        } => {
            series(
                &format!("{path}.discharge"),
                "discharge",
                discharge,
                at_least_zero,
            )?;
            let vpath = format!("{path}.velocity_m_s");
            match velocity_m_s {
                None => Ok(()),
                Some(ValueOrSeries::Constant(v)) => positive(&vpath, *v),
                Some(ValueOrSeries::Series(s)) => series(&vpath, "velocity", s, above_zero),
            }
        }
        Boundary::Outflow { discharge, .. } => series(
            &format!("{path}.discharge"),
            "discharge",
            discharge,
            at_least_zero,
        ),
        Boundary::Level { level, .. } => {
            series(&format!("{path}.level"), "level", level, any_finite)
        }
        Boundary::Free { .. } => Ok(()),
    }
}

fn gauges(gauges: &[Gauge], dims: u8) -> Check {
    let mut seen: HashMap<&str, usize> = HashMap::new();
    for (i, g) in gauges.iter().enumerate() {
        let path = format!("gauges[{i}]");
        if g.name.trim().is_empty() {
            return fail(format!("{path}.name"), "must not be empty");
        }
        if let Some(first) = seen.insert(&g.name, i) {
            return fail(
                format!("{path}.name"),
                format!("gauge name `{}` is already used by gauges[{first}]", g.name),
            );
        }
        match (&g.segment, g.x, g.y) {
            (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
                return fail(
                    &path,
                    "a gauge is either a point (`x`, `y`) or a line (`segment`), not both",
                )
            }
            (Some(s), None, None) => {
                if dims == 1 {
                    return fail(format!("{path}.segment"), "line gauges are 2D only");
                }
                segment(&format!("{path}.segment"), s)?;
            }
            (None, None, _) => {
                let needs = if dims == 1 {
                    "a point gauge needs `x`"
                } else {
                    "a gauge needs `x` and `y` (a point) or `segment` (a line)"
                };
                return fail(&path, needs);
            }
            (None, Some(x), y) => {
                finite(&format!("{path}.x"), x)?;
                match (dims, y) {
                    (1, Some(_)) => {
                        return fail(format!("{path}.y"), "a 1D gauge has `x` only; omit `y`")
                    }
                    (2, None) => return fail(&path, "a 2D point gauge needs `y`"),
                    (_, Some(y)) => finite(&format!("{path}.y"), y)?,
                    _ => {}
                }
            }
        }
    }
    Ok(())
}

fn output(o: &Output, duration_s: f64) -> Check {
    if let Some(interval) = o.interval_s {
        positive("output.interval_s", interval)?;
        let steps = duration_s / interval;
        if steps > MAX_OUTPUT_STEPS {
            return fail(
                "output.interval_s",
                format!(
                    "gives {steps:.0} output times over the run; at most {MAX_OUTPUT_STEPS:.0}"
                ),
            );
        }
    }
    if let Some(d) = o.wet_depth_m {
        non_negative("output.wet_depth_m", d)?;
    }
    if let Some(c) = o.extent_cell_size_m {
        positive("output.extent_cell_size_m", c)?;
    }
    Ok(())
}

fn numerics(n: &Numerics) -> Check {
    if let Some(s) = n.particle_spacing_m {
        positive("numerics.particle_spacing_m", s)?;
    }
    if let Some(c) = n.cfl {
        finite("numerics.cfl", c)?;
        if !(c > CFL_RANGE.0 && c <= CFL_RANGE.1) {
            return fail(
                "numerics.cfl",
                format!("must be in ({}, {}], found {c}", CFL_RANGE.0, CFL_RANGE.1),
            );
        }
    }
    if let Some(r) = n.smoothing_ratio {
        within("numerics.smoothing_ratio", r, SMOOTHING_RATIO_RANGE, "")?;
    }
    if let Some(d) = n.min_friction_depth_m {
        positive("numerics.min_friction_depth_m", d)?;
    }
    if let Some(c) = n.lattice_shear_stiffness {
        within(
            "numerics.lattice_shear_stiffness",
            c,
            LATTICE_SHEAR_STIFFNESS_RANGE,
            " (above about 0.6 the explicit step is unstable at the default CFL)",
        )?;
    }
    if let Some(steady) = &n.stop_when_steady {
        positive("numerics.stop_when_steady.tolerance", steady.tolerance)?;
        if let Some(w) = steady.window_s {
            positive("numerics.stop_when_steady.window_s", w)?;
        }
    }
    Ok(())
}
