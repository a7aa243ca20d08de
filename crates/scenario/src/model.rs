//! The resolved scenario the solver consumes: terrain and Manning fields loaded into grids,
//! defaults applied. Built by [`crate::prepare`].

use crate::types::Scenario;

/// A raster on a regular grid: `values` row-major, first row the northernmost (as in an ESRI
/// ASCII grid); `NaN` marks a cell outside the domain. `x0, y0` is the lower-left corner of the
/// lower-left cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub x0: f64,
    pub y0: f64,
    pub cell_size: f64,
    pub ncols: usize,
    pub nrows: usize,
    pub values: Vec<f64>,
}

impl Grid {
    /// Value at column `col` (west to east) and row `row_from_south` (south to north).
    #[inline]
    pub fn at(&self, col: usize, row_from_south: usize) -> f64 {
        self.values[(self.nrows - 1 - row_from_south) * self.ncols + col]
    }

    /// Value at column `col` and row `row_from_south`, `None` off the grid.
    #[inline]
    pub fn get(&self, col: usize, row_from_south: usize) -> Option<f64> {
        if col >= self.ncols || row_from_south >= self.nrows {
            return None;
        }
        self.values
            .get((self.nrows - 1 - row_from_south) * self.ncols + col)
            .copied()
    }

    /// Whether the cell (signed indices: off the grid is outside) is inside the domain.
    #[inline]
    pub fn is_domain_cell(&self, col: isize, row_from_south: isize) -> bool {
        col >= 0
            && row_from_south >= 0
            && self
                .get(col as usize, row_from_south as usize)
                .is_some_and(|v| !v.is_nan())
    }

    /// Centre of the cell (col, row from south).
    #[inline]
    pub fn cell_centre(&self, col: usize, row_from_south: usize) -> (f64, f64) {
        (
            self.x0 + (col as f64 + 0.5) * self.cell_size,
            self.y0 + (row_from_south as f64 + 0.5) * self.cell_size,
        )
    }

    /// The cell (col, row from south) containing the point, if the point lies on the grid.
    #[inline]
    pub fn cell_of(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let fx = (x - self.x0) / self.cell_size;
        let fy = (y - self.y0) / self.cell_size;
        // Written so that NaN coordinates are off the grid too.
        if !(fx >= 0.0 && fy >= 0.0) {
            return None;
        }
        let (c, r) = (fx as usize, fy as usize);
        // A point on the far edge belongs to the last cell.
        let c = if c == self.ncols && fx == self.ncols as f64 {
            c - 1
        } else {
            c
        };
        let r = if r == self.nrows && fy == self.nrows as f64 {
            r - 1
        } else {
            r
        };
        (c < self.ncols && r < self.nrows).then_some((c, r))
    }

    /// Whether the point lies in a cell that is inside the domain.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        self.cell_of(x, y)
            .is_some_and(|(c, r)| !self.at(c, r).is_nan())
    }

    pub fn xmax(&self) -> f64 {
        self.x0 + self.cell_size * self.ncols as f64
    }

    pub fn ymax(&self) -> f64 {
        self.y0 + self.cell_size * self.nrows as f64
    }

    /// `(xmin, ymin, xmax, ymax)` of the whole grid, NODATA cells included.
    pub fn extent(&self) -> (f64, f64, f64, f64) {
        (self.x0, self.y0, self.xmax(), self.ymax())
    }

    /// Number of cells inside the domain (not NaN).
    pub fn domain_cell_count(&self) -> usize {
        self.values.iter().filter(|v| !v.is_nan()).count()
    }
}

/// Bed elevation.
#[derive(Debug, Clone, PartialEq)]
pub enum Bed {
    /// A DEM; cell values sit at cell centres. NaN cells are outside the domain.
    Grid(Grid),
    /// z = z0 + slope_x (x - xmin) + slope_y (y - ymin) on the extent (1D: ymin = ymax = 0).
    Plane {
        xmin: f64,
        ymin: f64,
        xmax: f64,
        ymax: f64,
        z0: f64,
        slope_x: f64,
        slope_y: f64,
    },
    /// 1D only: piecewise-linear bed, x strictly increasing.
    Profile { x: Vec<f64>, z: Vec<f64> },
}

impl Bed {
    /// `(xmin, ymin, xmax, ymax)` of the domain's bounding rectangle (a grid's whole extent,
    /// NODATA margins included; 1D: ymin = ymax = 0).
    pub fn extent(&self) -> (f64, f64, f64, f64) {
        match self {
            Bed::Grid(g) => g.extent(),
            Bed::Plane {
                xmin,
                ymin,
                xmax,
                ymax,
                ..
            } => (*xmin, *ymin, *xmax, *ymax),
            Bed::Profile { x, .. } => (
                x.first().copied().unwrap_or(0.0),
                0.0,
                x.last().copied().unwrap_or(0.0),
                0.0,
            ),
        }
    }

    /// The grid's cell size (a plane or profile has none).
    pub fn cell_size(&self) -> Option<f64> {
        match self {
            Bed::Grid(g) => Some(g.cell_size),
            _ => None,
        }
    }

    /// Whether the point lies in the domain (edges included). 1D beds ignore `y`.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        match self {
            Bed::Grid(g) => g.contains(x, y),
            Bed::Plane {
                xmin,
                ymin,
                xmax,
                ymax,
                ..
            } => {
                let in_y = (ymin == ymax) || (*ymin <= y && y <= *ymax);
                *xmin <= x && x <= *xmax && in_y
            }
            Bed::Profile { .. } => {
                let (xmin, _, xmax, _) = self.extent();
                xmin <= x && x <= xmax
            }
        }
    }

    /// Bed elevation at a point, `None` outside the domain. A grid gives the value of the cell
    /// containing the point (piecewise constant; the solver may interpolate as it likes); a
    /// profile is linear between its points; 1D beds ignore `y`.
    pub fn elevation(&self, x: f64, y: f64) -> Option<f64> {
        if !self.contains(x, y) {
            return None;
        }
        match self {
            Bed::Grid(g) => g.cell_of(x, y).and_then(|(c, r)| g.get(c, r)),
            Bed::Plane {
                xmin,
                ymin,
                ymax,
                z0,
                slope_x,
                slope_y,
                ..
            } => {
                let dy = if ymin == ymax { 0.0 } else { y - ymin };
                Some(z0 + slope_x * (x - xmin) + slope_y * dy)
            }
            Bed::Profile { x: xs, z } => {
                let i = xs
                    .partition_point(|&xi| xi <= x)
                    .clamp(1, xs.len().max(2) - 1);
                let (x0, x1) = (*xs.get(i - 1)?, *xs.get(i)?);
                let (z0, z1) = (*z.get(i - 1)?, *z.get(i)?);
                Some(z0 + (z1 - z0) * (x - x0) / (x1 - x0))
            }
        }
    }
}

/// Manning's n over the domain.
#[derive(Debug, Clone, PartialEq)]
pub enum ManningField {
    Uniform(f64),
    /// A grid of its own. [`crate::prepare`] checks that it has a value under every part of the
    /// domain; off the grid or in a NaN cell, [`ManningField::at`] gives 0.
    Grid(Grid),
}

impl ManningField {
    /// n at a point (the value of the cell containing it; 0 off the grid or in a NaN cell).
    pub fn at(&self, x: f64, y: f64) -> f64 {
        match self {
            ManningField::Uniform(n) => *n,
            ManningField::Grid(g) => g
                .cell_of(x, y)
                .map(|(c, r)| g.at(c, r))
                .filter(|n| !n.is_nan())
                .unwrap_or(0.0),
        }
    }
}

/// A validated scenario with its fields loaded and defaults applied.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The document as given (after validation).
    pub scenario: Scenario,
    pub bed: Bed,
    pub manning: ManningField,
    /// Output interval with its default applied.
    pub output_interval_s: f64,
    /// 1D only: the channel width (default 1 m); 2D: 1.
    pub channel_width_m: f64,
}
