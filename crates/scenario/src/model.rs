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

    /// The cell (col, row from south) containing the point, if the point lies on the grid.
    #[inline]
    pub fn cell_of(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let fx = (x - self.x0) / self.cell_size;
        let fy = (y - self.y0) / self.cell_size;
        if fx < 0.0 || fy < 0.0 {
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

/// Manning's n over the domain.
#[derive(Debug, Clone, PartialEq)]
pub enum ManningField {
    Uniform(f64),
    /// NaN cells take the nearest defined value's role of "outside": n = 0 there.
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
