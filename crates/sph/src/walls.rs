//! Closed walls: every edge of the domain that is not an open boundary.
//!
//! Walls do two jobs. Mirrored ghost particles complete the kernel of particles near a wall
//! (position reflected across the wall, normal velocity reversed, mass, density and smoothing
//! length copied; near a convex corner also the ghost of both walls). And no particle may end a
//! step outside the domain: a step that crosses a wall is reflected at it.
//!
//! In a domain with NODATA cells the walls also say what a kernel must not reach: the water
//! behind a wall thinner than a support, a ghost from behind its wall's line, and at a reflex
//! corner the farther wall's ghosts where the nearer wall's fill the block's corner
//! ([`Walls::blocks`], [`Mirror::seen_from`], [`Walls::also_imaged`]; for readings on the
//! corner's bisector, an equal share of each, [`Walls::image_share`]).

use floodsph_scenario::{Bed, Grid};

/// What the other walls at a reflex corner make of one wall's image, seen from a point: whether
/// a nearer wall's images fill the corner there, and how many walls as near do (listed before
/// the image's wall, and after it).
#[derive(Debug, Clone, Copy, Default)]
struct CornerView {
    nearer: bool,
    tied_before: u32,
    tied_after: u32,
}

/// An affine reflection `p -> m p + t` (a single mirror, or the composition of two at a corner).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mirror {
    /// Row-major 2 x 2 orthogonal matrix.
    pub m: [f64; 4],
    pub t: [f64; 2],
    /// What happens to a vector (velocity): `m` across a wall (the normal component reverses),
    /// the identity across an open boundary (the flow continues through it).
    pub v: [f64; 4],
    /// The fluid side of each wall mirrored across, as half-planes a x + b y + c >= 0 (an
    /// unused one is 0 x + 0 y + 1): only points there see the image. Across a wall thinner
    /// than a support, the image lands in the water on the wall's far side, which it must not
    /// reach.
    pub seen_from: [[f64; 3]; 2],
    /// The wall segment a single image mirrors across, where walls can hide (none otherwise,
    /// and for a corner's double image).
    pub wall: Option<u32>,
}

/// How far (m) behind a wall's line a point still counts as on its fluid side.
const SIDE_TOLERANCE_M: f64 = 1e-9;

fn compose(a: &[f64; 4], b: &[f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] + a[1] * b[2],
        a[0] * b[1] + a[1] * b[3],
        a[2] * b[0] + a[3] * b[2],
        a[2] * b[1] + a[3] * b[3],
    ]
}

impl Mirror {
    pub(crate) fn across(normal: [f64; 2], point: [f64; 2]) -> Mirror {
        let [nx, ny] = normal;
        let an = point[0] * nx + point[1] * ny;
        let m = [
            1.0 - 2.0 * nx * nx,
            -2.0 * nx * ny,
            -2.0 * nx * ny,
            1.0 - 2.0 * ny * ny,
        ];
        Mirror {
            m,
            t: [2.0 * an * nx, 2.0 * an * ny],
            v: m,
            seen_from: [[nx, ny, -an], [0.0, 0.0, 1.0]],
            wall: None,
        }
    }

    /// `self` after `first`.
    fn after(&self, first: &Mirror) -> Mirror {
        let a = &self.m;
        Mirror {
            m: compose(a, &first.m),
            t: [
                a[0] * first.t[0] + a[1] * first.t[1] + self.t[0],
                a[2] * first.t[0] + a[3] * first.t[1] + self.t[1],
            ],
            v: compose(&self.v, &first.v),
            seen_from: [first.seen_from[0], self.seen_from[0]],
            wall: None,
        }
    }

    /// Whether a point at (x, y) is on the fluid side of every wall this mirrors across (a
    /// hair's tolerance: a particle on the wall sees its image).
    #[inline]
    pub fn seen_from(&self, x: f64, y: f64) -> bool {
        self.seen_from
            .iter()
            .all(|&[a, b, c]| a * x + b * y + c >= -SIDE_TOLERANCE_M)
    }

    #[inline]
    pub fn point(&self, x: f64, y: f64) -> (f64, f64) {
        (
            self.m[0] * x + self.m[1] * y + self.t[0],
            self.m[2] * x + self.m[3] * y + self.t[1],
        )
    }

    /// The ghost's velocity for a source velocity (x, y).
    #[inline]
    pub fn vector(&self, x: f64, y: f64) -> (f64, f64) {
        (self.v[0] * x + self.v[1] * y, self.v[2] * x + self.v[3] * y)
    }

    /// A displacement of positions (x, y), such as a kernel's first moment, seen from the
    /// mirror: M (x, y), without the translation.
    #[inline]
    pub fn turn(&self, [x, y]: [f64; 2]) -> [f64; 2] {
        let m = &self.m;
        [m[0] * x + m[1] * y, m[2] * x + m[3] * y]
    }

    /// det M: −1 for a reflection (one wall), +1 for two (a corner). A curl seen from the
    /// mirror is the source's times this.
    #[inline]
    pub fn orientation(&self) -> f64 {
        let m = &self.m;
        m[0] * m[3] - m[1] * m[2]
    }

    /// A traceless symmetric tensor [[a, b], [b, −a]] of positions (a spin-2 quantity such as
    /// the shear correction's D) seen from the mirror: M D Mᵀ.
    #[inline]
    pub fn spin2(&self, [a, b]: [f64; 2]) -> [f64; 2] {
        let m = &self.m;
        // M D, then (M D) Mᵀ; only the first row is needed.
        let (p00, p01) = (m[0] * a + m[1] * b, m[0] * b - m[1] * a);
        [p00 * m[0] + p01 * m[1], p00 * m[2] + p01 * m[3]]
    }

    /// A velocity gradient G (row-major, G[a][b] = ∂v_a/∂x_b) seen from the mirror: V G Mᵀ.
    #[inline]
    pub fn gradient(&self, g: [f64; 4]) -> [f64; 4] {
        let m = &self.m;
        let mg = compose(&self.v, &g);
        [
            mg[0] * m[0] + mg[1] * m[1],
            mg[0] * m[2] + mg[1] * m[3],
            mg[2] * m[0] + mg[3] * m[1],
            mg[2] * m[2] + mg[3] * m[3],
        ]
    }
}

/// What an edge of the domain does to particles and ghosts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EdgeRule {
    /// Closed: ghosts reverse the normal velocity; a crossing step is reflected. (Outflow
    /// boundaries are walls drained by a sink.)
    Wall,
    /// Water enters here: ghosts continue the flow, a step back across it is reflected.
    Inflow,
    /// Free outflow: ghosts continue the flow, a particle that crosses leaves the domain.
    Transmissive,
    /// A stage boundary: as transmissive, with the ghosts' depth set by the stage.
    Level,
}

/// The part of the domain's edge that an open boundary covers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpenEdge {
    /// 2D: the segment; 1D: `a[0]` is the end of the channel.
    pub a: [f64; 2],
    pub b: [f64; 2],
    pub boundary: u16,
    pub rule: EdgeRule,
}

/// A wall segment from `a` to `b` with the fluid on the side of `normal`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    a: [f64; 2],
    b: [f64; 2],
    normal: [f64; 2],
    rule: EdgeRule,
    boundary: u16,
}

impl Segment {
    fn length(&self) -> f64 {
        (self.b[0] - self.a[0]).hypot(self.b[1] - self.a[1])
    }
    /// Signed distance of p from the wall line (positive on the fluid side) and the position of
    /// its foot along the segment, as a fraction.
    fn project(&self, x: f64, y: f64) -> (f64, f64) {
        let d = (x - self.a[0]) * self.normal[0] + (y - self.a[1]) * self.normal[1];
        let (tx, ty) = (self.b[0] - self.a[0], self.b[1] - self.a[1]);
        let s = ((x - self.a[0]) * tx + (y - self.a[1]) * ty) / (tx * tx + ty * ty);
        (d, s)
    }
    /// Whether a foot at fraction `f` along the segment (see [`Self::project`]) lies on it, to
    /// a nanometre.
    fn foot_on(&self, f: f64) -> bool {
        let tol = 1e-9 / self.length().max(1e-300);
        (-tol..=1.0 + tol).contains(&f)
    }
}

/// The walls of a domain.
#[derive(Debug, Clone)]
pub enum Walls {
    /// A 1D channel from `xmin` to `xmax`; each end a wall or an open boundary.
    Channel {
        xmin: f64,
        xmax: f64,
        /// (rule, boundary) at xmin and at xmax.
        ends: [(EdgeRule, u16); 2],
    },
    /// Plan view: wall segments binned on a coarse grid for lookup.
    Plan(PlanWalls),
}

#[derive(Debug, Clone)]
pub struct PlanWalls {
    segments: Vec<Segment>,
    origin: [f64; 2],
    bin_size: f64,
    nx: usize,
    ny: usize,
    bin_start: Vec<u32>,
    bin_segments: Vec<u32>,
    /// Chebyshev distance, in bins, from each bin to the nearest bin holding a segment: a point
    /// in a bin at distance k is at least (k - 1) bins from every wall.
    clearance: Vec<u16>,
    /// Whether the edge can stand between two points of the domain (a DEM with NODATA cells:
    /// a thin wall, a reflex corner). A rectangle is convex: every line between two of its
    /// points stays inside, and every point is on the fluid side of every wall.
    hides: bool,
    /// How far behind each segment's line (within its extent) the domain resumes: the wall's
    /// thickness there; infinite where nothing lies behind it within [`THICKNESS_SCAN_CELLS`]
    /// cells (the DEM's outer edge, a wide block).
    thickness_m: Vec<f64>,
    /// The thinnest of them: no two points closer than this can have a wall between them.
    thinnest_m: f64,
}

/// How many cells behind a wall are searched for the domain resuming beyond it.
const THICKNESS_SCAN_CELLS: usize = 256;

/// How far behind the line of `s` (a grid edge, within its extent) the cells of `cells` resume.
fn wall_thickness(cells: &CellDomain, s: &Segment) -> f64 {
    let cs = cells.geometry().cell_size;
    let count = ((s.length() / cs).round() as usize).max(1);
    for k in 0..THICKNESS_SCAN_CELLS {
        let depth = (k as f64 + 0.5) * cs;
        let resumes = (0..count).any(|m| {
            let f = (m as f64 + 0.5) / count as f64;
            let x = s.a[0] + f * (s.b[0] - s.a[0]) - depth * s.normal[0];
            let y = s.a[1] + f * (s.b[1] - s.a[1]) - depth * s.normal[1];
            cells.contains(x, y)
        });
        if resumes {
            return k as f64 * cs;
        }
    }
    f64::INFINITY
}

/// What the domain is, for inside tests.
#[derive(Debug, Clone)]
pub enum Domain {
    Interval {
        xmin: f64,
        xmax: f64,
    },
    Rectangle {
        xmin: f64,
        ymin: f64,
        xmax: f64,
        ymax: f64,
    },
    Cells(CellDomain),
}

/// A DEM's domain: its cells and which of them are inside (not NODATA), one bit a cell. The
/// drift asks for every particle every step; the DEM's values (11.5 MB for EA test 2) stay out of
/// the caches, its 1.4e6 bits (180 KB) do not.
#[derive(Debug, Clone)]
pub struct CellDomain {
    /// The DEM's geometry, without its values.
    geometry: Grid,
    /// Bit r · ncols + c for the cell at column c, row r from the south.
    inside: Vec<u64>,
}

impl CellDomain {
    pub fn of(g: &Grid) -> CellDomain {
        let cells = g.ncols * g.nrows;
        let mut inside = vec![0u64; cells.div_ceil(64)];
        for r in 0..g.nrows {
            for c in 0..g.ncols {
                if !g.at(c, r).is_nan() {
                    let k = r * g.ncols + c;
                    inside[k / 64] |= 1 << (k % 64);
                }
            }
        }
        CellDomain {
            geometry: Grid {
                x0: g.x0,
                y0: g.y0,
                cell_size: g.cell_size,
                ncols: g.ncols,
                nrows: g.nrows,
                values: Vec::new(),
            },
            inside,
        }
    }

    /// Whether the cell at column c, row r from the south, lies on the grid and inside.
    #[inline]
    pub fn is_inside(&self, c: isize, r: isize) -> bool {
        let g = &self.geometry;
        if c < 0 || r < 0 || c as usize >= g.ncols || r as usize >= g.nrows {
            return false;
        }
        let k = r as usize * g.ncols + c as usize;
        (self.inside[k / 64] >> (k % 64)) & 1 == 1
    }

    /// As [`Grid::contains`] on the DEM: the same cell, the same answer.
    #[inline]
    pub fn contains(&self, x: f64, y: f64) -> bool {
        self.geometry
            .cell_of(x, y)
            .is_some_and(|(c, r)| self.is_inside(c as isize, r as isize))
    }

    pub fn geometry(&self) -> &Grid {
        &self.geometry
    }

    /// Whether some cell of the grid is outside the domain (NODATA).
    pub fn has_outside(&self) -> bool {
        let g = &self.geometry;
        let inside: usize = self.inside.iter().map(|w| w.count_ones() as usize).sum();
        inside < g.ncols * g.nrows
    }
}

impl Domain {
    pub fn of(bed: &Bed, dim: u8) -> Domain {
        match bed {
            Bed::Profile { x, .. } => Domain::Interval {
                xmin: x[0],
                xmax: x[x.len() - 1],
            },
            Bed::Plane { xmin, xmax, .. } if dim == 1 => Domain::Interval {
                xmin: *xmin,
                xmax: *xmax,
            },
            Bed::Plane {
                xmin,
                ymin,
                xmax,
                ymax,
                ..
            } => Domain::Rectangle {
                xmin: *xmin,
                ymin: *ymin,
                xmax: *xmax,
                ymax: *ymax,
            },
            Bed::Grid(g) if dim == 1 => Domain::Interval {
                xmin: g.x0,
                xmax: g.xmax(),
            },
            Bed::Grid(g) => Domain::Cells(CellDomain::of(g)),
        }
    }

    pub fn contains(&self, x: f64, y: f64) -> bool {
        match self {
            Domain::Interval { xmin, xmax } => x >= *xmin && x <= *xmax,
            Domain::Rectangle {
                xmin,
                ymin,
                xmax,
                ymax,
            } => x >= *xmin && x <= *xmax && y >= *ymin && y <= *ymax,
            Domain::Cells(g) => g.contains(x, y),
        }
    }

    /// (xmin, ymin, xmax, ymax); in 1D y is 0..0.
    pub fn bounds(&self) -> [f64; 4] {
        match self {
            Domain::Interval { xmin, xmax } => [*xmin, 0.0, *xmax, 0.0],
            Domain::Rectangle {
                xmin,
                ymin,
                xmax,
                ymax,
            } => [*xmin, *ymin, *xmax, *ymax],
            Domain::Cells(cells) => {
                let g = cells.geometry();
                [g.x0, g.y0, g.xmax(), g.ymax()]
            }
        }
    }
}

/// The end of a step after the walls had their say.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moved {
    pub x: f64,
    pub y: f64,
    pub vx: f64,
    pub vy: f64,
    /// The open boundary the particle left the domain through.
    pub exit: Option<u16>,
}

impl Moved {
    fn inside(x: f64, y: f64, vx: f64, vy: f64) -> Moved {
        Moved {
            x,
            y,
            vx,
            vy,
            exit: None,
        }
    }
    fn exit(x: f64, y: f64, vx: f64, vy: f64, boundary: u16) -> Moved {
        Moved {
            x,
            y,
            vx,
            vy,
            exit: Some(boundary),
        }
    }
}

/// Most ghosts one particle can need (two walls and their corner, with room to spare).
pub const MAX_GHOSTS_PER_PARTICLE: usize = 8;

impl Walls {
    /// The walls of `domain`, with the parts of its edge under `open` given their rules.
    pub fn of(domain: &Domain, typical_radius: f64, open: &[OpenEdge]) -> Walls {
        let segments = match domain {
            Domain::Interval { xmin, xmax } => {
                let mut ends = [(EdgeRule::Wall, 0u16); 2];
                for e in open {
                    let k = if (e.a[0] - xmin).abs() <= (e.a[0] - xmax).abs() {
                        0
                    } else {
                        1
                    };
                    ends[k] = (e.rule, e.boundary);
                }
                return Walls::Channel {
                    xmin: *xmin,
                    xmax: *xmax,
                    ends,
                };
            }
            Domain::Rectangle {
                xmin,
                ymin,
                xmax,
                ymax,
            } => vec![
                Segment {
                    a: [*xmin, *ymin],
                    b: [*xmax, *ymin],
                    normal: [0.0, 1.0],
                    rule: EdgeRule::Wall,
                    boundary: 0,
                },
                Segment {
                    a: [*xmax, *ymin],
                    b: [*xmax, *ymax],
                    normal: [-1.0, 0.0],
                    rule: EdgeRule::Wall,
                    boundary: 0,
                },
                Segment {
                    a: [*xmax, *ymax],
                    b: [*xmin, *ymax],
                    normal: [0.0, -1.0],
                    rule: EdgeRule::Wall,
                    boundary: 0,
                },
                Segment {
                    a: [*xmin, *ymax],
                    b: [*xmin, *ymin],
                    normal: [1.0, 0.0],
                    rule: EdgeRule::Wall,
                    boundary: 0,
                },
            ],
            Domain::Cells(cells) => grid_walls(cells),
        };
        let piece = match domain {
            Domain::Cells(cells) => cells.geometry().cell_size,
            _ => f64::INFINITY,
        };
        let hides = matches!(domain, Domain::Cells(cells) if cells.has_outside());
        let segments = split_open(segments, open, piece);
        let thickness_m: Vec<f64> = match domain {
            Domain::Cells(cells) if hides => {
                segments.iter().map(|s| wall_thickness(cells, s)).collect()
            }
            _ => vec![f64::INFINITY; segments.len()],
        };
        let thinnest_m = thickness_m.iter().cloned().fold(f64::INFINITY, f64::min);
        let [xmin, ymin, xmax, ymax] = domain.bounds();
        let extent = (xmax - xmin).max(ymax - ymin);
        let bin_size = typical_radius.max(extent / 1024.0).max(1e-9);
        let nx = ((xmax - xmin) / bin_size).ceil() as usize + 1;
        let ny = ((ymax - ymin) / bin_size).ceil() as usize + 1;
        let mut per_bin: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
        for (k, s) in segments.iter().enumerate() {
            let (x0, x1) = (s.a[0].min(s.b[0]), s.a[0].max(s.b[0]));
            let (y0, y1) = (s.a[1].min(s.b[1]), s.a[1].max(s.b[1]));
            let clampx = |v: f64| (((v - xmin) / bin_size).floor().max(0.0) as usize).min(nx - 1);
            let clampy = |v: f64| (((v - ymin) / bin_size).floor().max(0.0) as usize).min(ny - 1);
            for by in clampy(y0)..=clampy(y1) {
                for bx in clampx(x0)..=clampx(x1) {
                    per_bin[by * nx + bx].push(k as u32);
                }
            }
        }
        let mut bin_start = Vec::with_capacity(nx * ny + 1);
        let mut bin_segments = Vec::new();
        bin_start.push(0);
        for b in &per_bin {
            bin_segments.extend_from_slice(b);
            bin_start.push(bin_segments.len() as u32);
        }
        let clearance = chessboard_distance(nx, ny, |b| bin_start[b + 1] > bin_start[b]);
        Walls::Plan(PlanWalls {
            segments,
            origin: [xmin, ymin],
            bin_size,
            nx,
            ny,
            bin_start,
            bin_segments,
            clearance,
            hides,
            thickness_m,
            thinnest_m,
        })
    }

    /// Whether a wall can stand between two points of the domain; where not (a channel, a
    /// rectangle, a DEM without NODATA), [`Self::blocks`] is always false.
    pub fn can_hide(&self) -> bool {
        matches!(self, Walls::Plan(w) if w.hides)
    }

    /// Whether a wall stands between a and b (see `PlanWalls::blocks`): the two points then do
    /// not see each other, whatever their distance.
    pub fn blocks(&self, xa: f64, ya: f64, xb: f64, yb: f64) -> bool {
        match self {
            Walls::Plan(w) if w.hides => w.blocks(xa, ya, xb, yb),
            _ => false,
        }
    }

    /// The distance within which no wall can stand between two points of the domain (the
    /// thinnest wall's thickness; infinite where none can).
    pub fn thinnest_m(&self) -> f64 {
        match self {
            Walls::Plan(w) if w.hides => w.thinnest_m,
            _ => f64::INFINITY,
        }
    }

    /// Whether an image of `mirror`'s wall at (gx, gy), seen from (x, y), lies where another
    /// wall's images fill the kernel too: behind that wall's line with its foot on it, while
    /// (x, y) is on that wall's fluid side. Where two walls meet at a reflex corner, a point
    /// in front of both would otherwise count the block's corner twice. The wall nearer the
    /// point fills it (on a tie, the one listed first): one wall's images, one lattice, over
    /// the whole corner (a seam between the two walls' images inside it, on the corner's
    /// bisector, left a lake at rest moving at 0.4 m/s).
    pub fn also_imaged(&self, mirror: &Mirror, x: f64, y: f64, gx: f64, gy: f64) -> bool {
        self.corner_view(mirror, x, y, gx, gy)
            .is_some_and(|v| v.nearer || v.tied_before > 0)
    }

    /// The share of that image's kernel a reading at (x, y) takes: 0 where a nearer wall's
    /// images fill the corner, 1 where none does, and on a tie (a point on the corner's
    /// bisector, as a grid cell's centre on the diagonal from a block's corner is) an equal
    /// share for each tying wall, so that a scene and its mirror image read alike. The
    /// particles keep one wall's images whole (see [`Self::also_imaged`]).
    pub fn image_share(&self, mirror: &Mirror, x: f64, y: f64, gx: f64, gy: f64) -> f64 {
        match self.corner_view(mirror, x, y, gx, gy) {
            Some(v) if v.nearer => 0.0,
            Some(v) => 1.0 / (1 + v.tied_before + v.tied_after) as f64,
            None => 1.0,
        }
    }

    fn corner_view(&self, mirror: &Mirror, x: f64, y: f64, gx: f64, gy: f64) -> Option<CornerView> {
        match self {
            Walls::Plan(w) if w.hides => mirror
                .wall
                .map(|wall| w.corner_view(wall as usize, x, y, gx, gy)),
            _ => None,
        }
    }

    /// Whether no part of the edge lies within `dist` of (x, y) (false when the walls cannot
    /// tell).
    pub fn far_from_walls(&self, x: f64, y: f64, dist: f64) -> bool {
        match self {
            Walls::Plan(w) => w.far_from_walls(x, y, dist),
            Walls::Channel { .. } => false,
        }
    }

    /// The mirrors that make ghosts of a particle at (x, y) for kernels reaching `radius`.
    /// Returns how many were written to `out`.
    ///
    /// Only walls make ghosts: the water beyond an open edge is its boundary's buffer or
    /// outfall.
    pub fn ghosts(
        &self,
        x: f64,
        y: f64,
        radius: f64,
        out: &mut [Mirror; MAX_GHOSTS_PER_PARTICLE],
    ) -> usize {
        match self {
            Walls::Channel { xmin, xmax, ends } => {
                let mut n = 0;
                for (k, (d, normal, at)) in [
                    (x - xmin, [1.0, 0.0], *xmin),
                    (xmax - x, [-1.0, 0.0], *xmax),
                ]
                .into_iter()
                .enumerate()
                {
                    if ends[k].0 == EdgeRule::Wall && d < radius {
                        out[n] = Mirror::across(normal, [at, 0.0]);
                        n += 1;
                    }
                }
                n
            }
            Walls::Plan(w) => w.ghosts(x, y, radius, out),
        }
    }

    /// Keep a step from `(x0, y0)` to `(x1, y1)` inside: a crossing of a wall is reflected at
    /// it together with the velocity's normal component; a crossing of a transmissive or level
    /// edge lets the particle leave (`exit`).
    pub fn constrain(&self, x0: f64, y0: f64, x1: f64, y1: f64, vx: f64, vy: f64) -> Moved {
        match self {
            Walls::Channel { xmin, xmax, ends } => {
                let (mut x, mut v) = (x1, vx);
                let leaves = |end: (EdgeRule, u16)| {
                    matches!(end.0, EdgeRule::Transmissive | EdgeRule::Level).then_some(end.1)
                };
                for _ in 0..4 {
                    if x < *xmin {
                        if let Some(b) = leaves(ends[0]) {
                            return Moved::exit(x, y1, vx, vy, b);
                        }
                        x = 2.0 * xmin - x;
                        v = v.abs();
                    } else if x > *xmax {
                        if let Some(b) = leaves(ends[1]) {
                            return Moved::exit(x, y1, vx, vy, b);
                        }
                        x = 2.0 * xmax - x;
                        v = -v.abs();
                    } else {
                        break;
                    }
                }
                if x < *xmin || x > *xmax {
                    Moved::inside(x0, y0, 0.0, vy)
                } else {
                    Moved::inside(x, y1, v, vy)
                }
            }
            Walls::Plan(w) => w.constrain(x0, y0, x1, y1, vx, vy),
        }
    }
}

impl PlanWalls {
    fn for_each_segment_near(&self, xa: f64, ya: f64, xb: f64, yb: f64, mut f: impl FnMut(usize)) {
        // Truncation of a non-negative value is its floor (and needs no libm call).
        let bx =
            |v: f64| (((v - self.origin[0]) / self.bin_size).max(0.0) as usize).min(self.nx - 1);
        let by =
            |v: f64| (((v - self.origin[1]) / self.bin_size).max(0.0) as usize).min(self.ny - 1);
        let (i0, i1) = (bx(xa.min(xb)), bx(xa.max(xb)));
        let (j0, j1) = (by(ya.min(yb)), by(ya.max(yb)));
        // A box over more bins than there are segments (a reach grown with thin water, in a
        // domain of few long walls): each segment once, its bounding box against the query's.
        if (i1 - i0 + 1) * (j1 - j0 + 1) > self.segments.len() {
            let (x_lo, x_hi, y_lo, y_hi) = (xa.min(xb), xa.max(xb), ya.min(yb), ya.max(yb));
            for (k, seg) in self.segments.iter().enumerate() {
                let (sx0, sx1) = (seg.a[0].min(seg.b[0]), seg.a[0].max(seg.b[0]));
                let (sy0, sy1) = (seg.a[1].min(seg.b[1]), seg.a[1].max(seg.b[1]));
                if sx0 <= x_hi && sx1 >= x_lo && sy0 <= y_hi && sy1 >= y_lo {
                    f(k);
                }
            }
            return;
        }
        // Segments may sit in several bins: report each once (lists are short).
        let mut seen = [u32::MAX; 32];
        let mut n_seen = 0;
        for j in j0..=j1 {
            for i in i0..=i1 {
                let b = j * self.nx + i;
                for &k in
                    &self.bin_segments[self.bin_start[b] as usize..self.bin_start[b + 1] as usize]
                {
                    if seen[..n_seen].contains(&k) {
                        continue;
                    }
                    if n_seen < seen.len() {
                        seen[n_seen] = k;
                        n_seen += 1;
                    }
                    f(k as usize);
                }
            }
        }
    }

    fn ghosts(
        &self,
        x: f64,
        y: f64,
        radius: f64,
        out: &mut [Mirror; MAX_GHOSTS_PER_PARTICLE],
    ) -> usize {
        // Far from every wall (most particles): no ghost, no segment lookup.
        let search = radius;
        let bx = (((x - self.origin[0]) / self.bin_size).max(0.0) as usize).min(self.nx - 1);
        let by = (((y - self.origin[1]) / self.bin_size).max(0.0) as usize).min(self.ny - 1);
        let clear = self.clearance[by * self.nx + bx];
        if clear >= 1 && (clear - 1) as f64 * self.bin_size >= search {
            return 0;
        }
        let mut walls = [0usize; 4];
        let mut n_walls = 0;
        self.for_each_segment_near(x - search, y - search, x + search, y + search, |k| {
            let s = &self.segments[k];
            let (d, f) = s.project(x, y);
            if s.rule == EdgeRule::Wall
                && d >= 0.0
                && d < radius
                && s.foot_on(f)
                && n_walls < walls.len()
            {
                // Collinear pieces of one wall (never merged across a corner) give one ghost.
                let dup = walls[..n_walls].iter().any(|&o| {
                    let so: &Segment = &self.segments[o];
                    so.normal == s.normal && (so.project(x, y).0 - d).abs() < 1e-12
                });
                if !dup {
                    walls[n_walls] = k;
                    n_walls += 1;
                }
            }
        });
        // In segment order, whichever way the segments were found.
        walls[..n_walls].sort_unstable();
        let mut n = 0;
        for &k in &walls[..n_walls] {
            let s = &self.segments[k];
            out[n] = Mirror::across(s.normal, s.a);
            if self.hides {
                out[n].wall = Some(k as u32);
            }
            n += 1;
        }
        // Corners: the ghost of the ghost for every pair of walls that are not parallel.
        for p in 0..n_walls {
            for q in p + 1..n_walls {
                let (sp, sq) = (&self.segments[walls[p]], &self.segments[walls[q]]);
                let cross = sp.normal[0] * sq.normal[1] - sp.normal[1] * sq.normal[0];
                if cross.abs() > 1e-9 && n < MAX_GHOSTS_PER_PARTICLE {
                    out[n] = out[q].after(&out[p]);
                    n += 1;
                }
            }
        }
        n
    }

    /// Whether a wall hides b from a or a from b: the one on a wall's fluid side, the other
    /// behind its line with its foot on the wall. Behind a wall thinner than the kernel's
    /// support, that is the water on the far side. A straight line through NODATA is not the
    /// test: at a reflex corner of the domain it would cut pairs of water particles on either
    /// side of the corner apart, the kernel's support would jump as a particle passes the
    /// corner, and a lake in an L-shaped basin would not stay at rest; a point behind a thick
    /// block's wall with its foot on that wall is inside the block, so no pair of particles
    /// is ever hidden there.
    fn blocks(&self, xa: f64, ya: f64, xb: f64, yb: f64) -> bool {
        let reach = ((xb - xa) * (xb - xa) + (yb - ya) * (yb - ya)).sqrt();
        // The hidden point lies beyond the wall's thickness: most pairs are closer than that.
        if reach <= self.thinnest_m {
            return false;
        }
        let hides = |(xa, ya): (f64, f64), (xb, yb): (f64, f64)| {
            let mut hidden = false;
            self.for_each_segment_near(xb - reach, yb - reach, xb + reach, yb + reach, |k| {
                if hidden {
                    return;
                }
                let s = &self.segments[k];
                let (da, _) = s.project(xa, ya);
                let (db, fb) = s.project(xb, yb);
                hidden = da >= -SIDE_TOLERANCE_M
                    && db < -SIDE_TOLERANCE_M
                    && -db > self.thickness_m[k]
                    && s.foot_on(fb);
            });
            hidden
        };
        hides((xa, ya), (xb, yb)) || hides((xb, yb), (xa, ya))
    }

    fn corner_view(&self, wall: usize, x: f64, y: f64, gx: f64, gy: f64) -> CornerView {
        let reach = ((gx - x) * (gx - x) + (gy - y) * (gy - y)).sqrt();
        let mine = &self.segments[wall];
        let mut view = CornerView::default();
        let (mine_d, _) = mine.project(x, y);
        self.for_each_segment_near(gx - reach, gy - reach, gx + reach, gy + reach, |k| {
            if view.nearer || k == wall {
                return;
            }
            let s = &self.segments[k];
            let cross = s.normal[0] * mine.normal[1] - s.normal[1] * mine.normal[0];
            if s.rule != EdgeRule::Wall || cross.abs() < 1e-9 {
                return;
            }
            let (d, _) = s.project(x, y);
            let (dg, fg) = s.project(gx, gy);
            let fills = d >= -SIDE_TOLERANCE_M && dg < -SIDE_TOLERANCE_M && s.foot_on(fg);
            if !fills || d > mine_d + 1e-12 {
                return;
            }
            if d < mine_d - 1e-12 {
                view.nearer = true;
            } else if k < wall {
                view.tied_before += 1;
            } else {
                view.tied_after += 1;
            }
        });
        view
    }

    /// Whether no wall segment lies within `dist` of (x, y), by the clearance map (false when
    /// the map cannot tell, or the point is off it).
    #[inline]
    fn far_from_walls(&self, x: f64, y: f64, dist: f64) -> bool {
        let fx = (x - self.origin[0]) / self.bin_size;
        let fy = (y - self.origin[1]) / self.bin_size;
        if !(fx >= 0.0 && fy >= 0.0 && fx < self.nx as f64 && fy < self.ny as f64) {
            return false;
        }
        let clear = self.clearance[fy as usize * self.nx + fx as usize];
        clear >= 1 && (clear - 1) as f64 * self.bin_size > dist
    }

    fn constrain(&self, x0: f64, y0: f64, x1: f64, y1: f64, vx: f64, vy: f64) -> Moved {
        // A step shorter than the start's distance to every wall crosses none (most steps):
        // the answer the search below gives, without looking segments up.
        let length = ((x1 - x0) * (x1 - x0) + (y1 - y0) * (y1 - y0)).sqrt();
        if self.far_from_walls(x0, y0, length) {
            return Moved::inside(x1, y1, vx, vy);
        }
        let (mut sx, mut sy) = (x0, y0);
        let (mut ex, mut ey) = (x1, y1);
        let (mut ux, mut uy) = (vx, vy);
        let mut last: Option<usize> = None;
        for _ in 0..4 {
            // The first wall the path (sx, sy) -> (ex, ey) crosses from the fluid side.
            let mut first: Option<(f64, usize)> = None;
            self.for_each_segment_near(sx, sy, ex, ey, |k| {
                if Some(k) == last {
                    return;
                }
                let s = &self.segments[k];
                let (d0, _) = s.project(sx, sy);
                let (d1, _) = s.project(ex, ey);
                if d0 >= 0.0 && d1 < 0.0 {
                    let frac = d0 / (d0 - d1);
                    let (px, py) = (sx + frac * (ex - sx), sy + frac * (ey - sy));
                    let (_, f) = s.project(px, py);
                    if (0.0..=1.0).contains(&f) && first.is_none_or(|(g, _)| frac < g) {
                        first = Some((frac, k));
                    }
                }
            });
            let Some((frac, k)) = first else {
                return Moved::inside(ex, ey, ux, uy);
            };
            let s = &self.segments[k];
            if matches!(s.rule, EdgeRule::Transmissive | EdgeRule::Level) {
                return Moved::exit(ex, ey, ux, uy, s.boundary);
            }
            let (px, py) = (sx + frac * (ex - sx), sy + frac * (ey - sy));
            let (d1, _) = s.project(ex, ey);
            ex -= 2.0 * d1 * s.normal[0];
            ey -= 2.0 * d1 * s.normal[1];
            let vn = ux * s.normal[0] + uy * s.normal[1];
            if vn < 0.0 {
                ux -= 2.0 * vn * s.normal[0];
                uy -= 2.0 * vn * s.normal[1];
            }
            sx = px;
            sy = py;
            last = Some(k);
        }
        // Still crossing after several reflections (a needle of a domain): stay put.
        Moved::inside(x0, y0, 0.0, 0.0)
    }
}

/// Split the wall segments where open boundaries cover them, giving those pieces the
/// boundary's rule. A piece is covered when it lies on the boundary's segment (collinear
/// within a tolerance), or, for a boundary drawn diagonally across a staircase of grid cells,
/// when its cell-long pieces lie within a cell of it.
fn split_open(segments: Vec<Segment>, open: &[OpenEdge], cell: f64) -> Vec<Segment> {
    if open.is_empty() {
        return segments;
    }
    let mut out = Vec::with_capacity(segments.len() + 2 * open.len());
    for s in segments {
        let len = s.length();
        // Cut points as fractions of s, with the rule after each cut.
        let pieces = if cell.is_finite() {
            ((len / cell).round() as usize).max(1)
        } else {
            1
        };
        let mut cuts: Vec<(f64, EdgeRule, u16)> = Vec::new();
        let rule_at = |f: f64| -> (EdgeRule, u16) {
            let p = [
                s.a[0] + f * (s.b[0] - s.a[0]),
                s.a[1] + f * (s.b[1] - s.a[1]),
            ];
            for e in open {
                let tol = if cell.is_finite() {
                    cell
                } else {
                    1e-9 * len.max(1.0)
                };
                if distance_to_segment(p, e.a, e.b) <= tol {
                    return (e.rule, e.boundary);
                }
            }
            (EdgeRule::Wall, 0)
        };
        // Exact cuts where a collinear boundary's ends project onto s.
        let mut fractions: Vec<f64> = vec![0.0];
        for e in open {
            let collinear = [e.a, e.b].iter().all(|p| {
                let (d, _) = s.project(p[0], p[1]);
                d.abs() <= 1e-9 * len.max(1.0)
            });
            if collinear {
                for p in [e.a, e.b] {
                    let (_, f) = s.project(p[0], p[1]);
                    if f > 0.0 && f < 1.0 {
                        fractions.push(f);
                    }
                }
            }
        }
        for k in 1..pieces {
            fractions.push(k as f64 / pieces as f64);
        }
        fractions.sort_by(f64::total_cmp);
        fractions.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        fractions.push(1.0);
        for w in fractions.windows(2) {
            let (rule, boundary) = rule_at(0.5 * (w[0] + w[1]));
            match cuts.last() {
                Some(&(_, r, b)) if r == rule && b == boundary => {}
                _ => cuts.push((w[0], rule, boundary)),
            }
        }
        for (k, &(f0, rule, boundary)) in cuts.iter().enumerate() {
            let f1 = cuts.get(k + 1).map_or(1.0, |c| c.0);
            let at = |f: f64| {
                [
                    s.a[0] + f * (s.b[0] - s.a[0]),
                    s.a[1] + f * (s.b[1] - s.a[1]),
                ]
            };
            out.push(Segment {
                a: at(f0),
                b: at(f1),
                normal: s.normal,
                rule,
                boundary,
            });
        }
    }
    out
}

fn distance_to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (tx, ty) = (b[0] - a[0], b[1] - a[1]);
    let len2 = tx * tx + ty * ty;
    let f = if len2 > 0.0 {
        (((p[0] - a[0]) * tx + (p[1] - a[1]) * ty) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((p[0] - a[0] - f * tx).powi(2) + (p[1] - a[1] - f * ty).powi(2)).sqrt()
}

/// Chessboard (Chebyshev) distance transform of a grid of bins from the `occupied` ones, by
/// the two-pass chamfer with unit weights (exact for this metric), saturating at u16::MAX.
fn chessboard_distance(nx: usize, ny: usize, occupied: impl Fn(usize) -> bool) -> Vec<u16> {
    let mut d: Vec<u16> = (0..nx * ny)
        .map(|b| if occupied(b) { 0 } else { u16::MAX })
        .collect();
    let at = |d: &Vec<u16>, i: isize, j: isize| -> u16 {
        if i < 0 || j < 0 || i >= nx as isize || j >= ny as isize {
            u16::MAX
        } else {
            d[j as usize * nx + i as usize]
        }
    };
    for j in 0..ny as isize {
        for i in 0..nx as isize {
            let m = [(-1, 0), (-1, -1), (0, -1), (1, -1)]
                .iter()
                .map(|&(di, dj)| at(&d, i + di, j + dj))
                .min()
                .unwrap_or(u16::MAX);
            let b = j as usize * nx + i as usize;
            d[b] = d[b].min(m.saturating_add(1));
        }
    }
    for j in (0..ny as isize).rev() {
        for i in (0..nx as isize).rev() {
            let m = [(1, 0), (1, 1), (0, 1), (-1, 1)]
                .iter()
                .map(|&(di, dj)| at(&d, i + di, j + dj))
                .min()
                .unwrap_or(u16::MAX);
            let b = j as usize * nx + i as usize;
            d[b] = d[b].min(m.saturating_add(1));
        }
    }
    d
}

/// Wall segments along the edges between cells inside the domain and cells outside it (or the
/// grid's edge), merged into maximal straight runs. Normals point into the fluid.
fn grid_walls(cells: &CellDomain) -> Vec<Segment> {
    let inside = |c: isize, r: isize| cells.is_inside(c, r);
    let g = cells.geometry();
    let cs = g.cell_size;
    let mut segments = Vec::new();
    // Horizontal edges at y = y0 + r cs, between row r-1 (below) and row r (above).
    for r in 0..=g.nrows as isize {
        for (below_inside, normal) in [(false, [0.0, 1.0]), (true, [0.0, -1.0])] {
            let mut run: Option<isize> = None;
            for c in 0..=g.ncols as isize {
                let wall = c < g.ncols as isize
                    && inside(c, r - 1) == below_inside
                    && inside(c, r) != below_inside;
                match (wall, run) {
                    (true, None) => run = Some(c),
                    (false, Some(c0)) => {
                        let y = g.y0 + r as f64 * cs;
                        let (xa, xb) = (g.x0 + c0 as f64 * cs, g.x0 + c as f64 * cs);
                        // Orientation does not matter for the tests used; keep a before b in x.
                        segments.push(Segment {
                            a: [xa, y],
                            b: [xb, y],
                            normal,
                            rule: EdgeRule::Wall,
                            boundary: 0,
                        });
                        run = None;
                    }
                    _ => {}
                }
            }
        }
    }
    // Vertical edges at x = x0 + c cs, between column c-1 (west) and column c (east).
    for c in 0..=g.ncols as isize {
        for (west_inside, normal) in [(false, [1.0, 0.0]), (true, [-1.0, 0.0])] {
            let mut run: Option<isize> = None;
            for r in 0..=g.nrows as isize {
                let wall = r < g.nrows as isize
                    && inside(c - 1, r) == west_inside
                    && inside(c, r) != west_inside;
                match (wall, run) {
                    (true, None) => run = Some(r),
                    (false, Some(r0)) => {
                        let x = g.x0 + c as f64 * cs;
                        let (ya, yb) = (g.y0 + r0 as f64 * cs, g.y0 + r as f64 * cs);
                        segments.push(Segment {
                            a: [x, ya],
                            b: [x, yb],
                            normal,
                            rule: EdgeRule::Wall,
                            boundary: 0,
                        });
                        run = None;
                    }
                    _ => {}
                }
            }
        }
    }
    segments
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect() -> Walls {
        Walls::of(
            &Domain::Rectangle {
                xmin: 0.0,
                ymin: 0.0,
                xmax: 10.0,
                ymax: 5.0,
            },
            1.0,
            &[],
        )
    }

    #[test]
    fn corner_particle_gets_three_ghosts() {
        let mut out = [Mirror::across([1.0, 0.0], [0.0, 0.0]); MAX_GHOSTS_PER_PARTICLE];
        let n = rect().ghosts(0.3, 0.4, 1.0, &mut out);
        assert_eq!(n, 3);
        let mut pts: Vec<(f64, f64)> = out[..n].iter().map(|m| m.point(0.3, 0.4)).collect();
        pts.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let close =
            |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12;
        assert!(
            close(pts[0], (-0.3, -0.4)) && close(pts[1], (-0.3, 0.4)) && close(pts[2], (0.3, -0.4)),
            "{pts:?}"
        );
        assert_eq!(rect().ghosts(5.0, 2.5, 1.0, &mut out), 0);
    }

    #[test]
    fn crossing_step_is_reflected() {
        let m = rect().constrain(9.9, 2.0, 10.3, 2.1, 4.0, 1.0);
        assert!((m.x - 9.7).abs() < 1e-12 && (m.y - 2.1).abs() < 1e-12);
        assert_eq!((m.vx, m.vy, m.exit), (-4.0, 1.0, None));
        // Through a corner: both components reflect.
        let m = rect().constrain(9.9, 4.9, 10.2, 5.3, 3.0, 4.0);
        assert!(m.x <= 10.0 && m.y <= 5.0, "{m:?}");
    }

    #[test]
    fn grid_walls_surround_nodata() {
        // 3 x 3 cells, the centre one outside the domain.
        let mut values = vec![1.0; 9];
        values[4] = f64::NAN;
        let g = Grid {
            x0: 0.0,
            y0: 0.0,
            cell_size: 1.0,
            ncols: 3,
            nrows: 3,
            values,
        };
        let segs = grid_walls(&CellDomain::of(&g));
        // Outer boundary: 4 straight walls; the hole: 4 walls.
        assert_eq!(segs.len(), 8, "{segs:?}");
        let w = Walls::of(&Domain::Cells(CellDomain::of(&g)), 1.0, &[]);
        let m = w.constrain(0.5, 1.5, 1.2, 1.5, 1.0, 0.0);
        assert!((m.x - 0.8).abs() < 1e-12 && m.y == 1.5);
    }

    #[test]
    fn open_edges_split_the_walls_and_let_particles_leave() {
        // A free boundary on the east side from y = 1 to y = 3, an inflow on the west side.
        let open = [
            OpenEdge {
                a: [10.0, 1.0],
                b: [10.0, 3.0],
                boundary: 0,
                rule: EdgeRule::Transmissive,
            },
            OpenEdge {
                a: [0.0, 0.0],
                b: [0.0, 5.0],
                boundary: 1,
                rule: EdgeRule::Inflow,
            },
        ];
        let domain = Domain::Rectangle {
            xmin: 0.0,
            ymin: 0.0,
            xmax: 10.0,
            ymax: 5.0,
        };
        let w = Walls::of(&domain, 1.0, &open);
        // Through the free part: leaves.
        let m = w.constrain(9.9, 2.0, 10.3, 2.1, 4.0, 1.0);
        assert_eq!(m.exit, Some(0));
        // Through the wall above it: reflected.
        let m = w.constrain(9.9, 4.0, 10.3, 4.1, 4.0, 1.0);
        assert_eq!(m.exit, None);
        assert!(m.x < 10.0);
        // Back through the inflow: reflected.
        let m = w.constrain(0.1, 2.0, -0.2, 2.0, -3.0, 0.0);
        assert!(m.exit.is_none() && m.x > 0.0 && m.vx > 0.0);
        // Ghosts: none across the free edge (its outfall stands there); across a wall the
        // normal velocity reverses.
        let mut out = [Mirror::across([1.0, 0.0], [0.0, 0.0]); MAX_GHOSTS_PER_PARTICLE];
        assert_eq!(w.ghosts(9.8, 2.0, 1.0, &mut out), 0);
        let n = w.ghosts(9.8, 4.5, 1.0, &mut out);
        assert_eq!(n, 3);
        assert_eq!(out[0].vector(1.0, 0.5).0, -1.0);
    }

    #[test]
    fn chessboard_distance_is_exact() {
        let (nx, ny) = (7, 5);
        let occupied = |b: usize| b == 3 || b == 5 * 7 - 1;
        let d = chessboard_distance(nx, ny, occupied);
        for j in 0..ny {
            for i in 0..nx {
                let want = [(3usize, 0usize), (6, 4)]
                    .iter()
                    .map(|&(a, b)| i.abs_diff(a).max(j.abs_diff(b)))
                    .min()
                    .unwrap();
                assert_eq!(d[j * nx + i] as usize, want, "bin ({i}, {j})");
            }
        }
    }

    #[test]
    fn ghosts_far_from_walls_match_a_full_search() {
        // The clearance shortcut gives the same mirrors as looking every wall up.
        let w = rect();
        let Walls::Plan(p) = &w else { unreachable!() };
        let mut out = [Mirror::across([1.0, 0.0], [0.0, 0.0]); MAX_GHOSTS_PER_PARTICLE];
        for k in 0..400 {
            let (x, y) = (0.025 * k as f64, 0.0125 * k as f64);
            for radius in [0.3, 1.0, 2.2] {
                let n = w.ghosts(x, y, radius, &mut out);
                let near = p
                    .segments
                    .iter()
                    .filter(|s| {
                        let (d, _) = s.project(x, y);
                        d >= 0.0 && d < radius
                    })
                    .count();
                let corners = if near == 2 { 1 } else { 0 };
                assert_eq!(n, near + corners, "({x}, {y}) radius {radius}");
            }
        }
    }

    #[test]
    fn segment_lookup_reports_every_segment_near_a_box() {
        // A 20 x 12 grid with scattered NODATA cells (many short walls); boxes from a fraction
        // of a bin to wider than the domain, so both the binned lookup and the direct scan of
        // the segments answer.
        let (ncols, nrows) = (20usize, 12usize);
        let w = walls_of_cells(ncols, nrows, |col, row| {
            ((nrows - 1 - row) * ncols + col) * 7 % 11 == 3
        });
        let Walls::Plan(p) = &w else { unreachable!() };
        assert!(p.segments.len() > 40, "{}", p.segments.len());
        let (mut binned, mut direct) = (0, 0);
        for k in 0..300 {
            let (x, y) = (0.07 * k as f64, 0.041 * k as f64);
            for half in [0.2, 1.0, 3.0, 8.0, 30.0] {
                let (xa, ya, xb, yb) = (x - half, y - half, x + half, y + half);
                let mut seen = vec![0u32; p.segments.len()];
                p.for_each_segment_near(xa, ya, xb, yb, |s| seen[s] += 1);
                let reported: usize = seen.iter().map(|&c| c as usize).sum();
                let mut near = 0;
                for (s, seg) in p.segments.iter().enumerate() {
                    let hits = seg.a[0].min(seg.b[0]) <= xb
                        && seg.a[0].max(seg.b[0]) >= xa
                        && seg.a[1].min(seg.b[1]) <= yb
                        && seg.a[1].max(seg.b[1]) >= ya;
                    if hits {
                        near += 1;
                        assert!(
                            seen[s] >= 1,
                            "segment {s} missed, box half {half} at ({x}, {y})"
                        );
                    }
                }
                // The direct scan reports exactly the segments near the box; the bins may
                // add others (and repeat some past their 32-entry memory: callers tolerate it).
                if reported == near && seen.iter().all(|&c| c <= 1) {
                    direct += 1;
                } else {
                    binned += 1;
                }
            }
        }
        assert!(
            binned > 100 && direct > 100,
            "{binned} binned, {direct} direct"
        );
    }

    #[test]
    fn mirrored_gradient() {
        let m = Mirror::across([1.0, 0.0], [0.0, 0.0]);
        // v = (a x + b y, c x + d y) mirrored in x: v'(x, y) = (-v_x(-x, y), v_y(-x, y)).
        assert_eq!(m.gradient([1.0, 2.0, 3.0, 4.0]), [1.0, -2.0, -3.0, 4.0]);
    }

    /// Walls on a grid of 1 m cells, `nodata(col, row)` (row 0 the southernmost) outside.
    fn walls_of_cells(ncols: usize, nrows: usize, nodata: impl Fn(usize, usize) -> bool) -> Walls {
        let mut values = vec![1.0; ncols * nrows];
        for row in 0..nrows {
            for col in 0..ncols {
                if nodata(col, row) {
                    // Storage rows run from the north.
                    values[(nrows - 1 - row) * ncols + col] = f64::NAN;
                }
            }
        }
        let g = Grid {
            x0: 0.0,
            y0: 0.0,
            cell_size: 1.0,
            ncols,
            nrows,
            values,
        };
        Walls::of(&Domain::Cells(CellDomain::of(&g)), 1.0, &[])
    }

    #[test]
    fn a_thin_wall_hides_what_is_behind_it_and_a_reflex_corner_hides_nothing() {
        // A wall one cell thick at x = 10..11, y = 0..6 of a 20 x 10 basin: water at y > 6
        // passes round its end.
        let thin = walls_of_cells(20, 10, |c, r| c == 10 && r < 6);
        assert!(thin.can_hide());
        for (a, b, hidden) in [
            ((9.5, 3.0), (11.5, 3.0), true),
            ((9.8, 0.2), (11.2, 1.0), true),
            // Round the wall's end: in sight of each other.
            ((9.5, 6.5), (11.5, 6.5), false),
            // Both on one side.
            ((8.0, 3.0), (9.9, 5.0), false),
            ((11.1, 3.0), (12.0, 1.0), false),
        ] {
            assert_eq!(thin.blocks(a.0, a.1, b.0, b.1), hidden, "{a:?} -> {b:?}");
            assert_eq!(thin.blocks(b.0, b.1, a.0, a.1), hidden, "{b:?} -> {a:?}");
        }
        // A thick NODATA block in the south-west quadrant: every pair of points in the water
        // sees the other, even where the line between them cuts the block's corner.
        let ell = walls_of_cells(20, 20, |c, r| c < 10 && r < 10);
        for (a, b) in [
            ((10.5, 9.0), (9.0, 10.5)),
            ((10.2, 8.9), (9.3, 10.1)),
            ((10.5, 5.0), (11.0, 9.5)),
        ] {
            assert!(!ell.blocks(a.0, a.1, b.0, b.1), "{a:?} -> {b:?}");
            assert!(!ell.blocks(b.0, b.1, a.0, a.1), "{b:?} -> {a:?}");
        }
        // A rectangle cannot hide.
        assert!(!rect().can_hide());
        assert!(!walls_of_cells(4, 4, |_, _| false).can_hide());
    }

    #[test]
    fn an_image_is_seen_only_from_its_walls_fluid_side() {
        // The wall x = 10 with the water west of it (normal -x), and a corner's double image.
        let west = Mirror::across([-1.0, 0.0], [10.0, 0.0]);
        assert_eq!(west.point(9.0, 3.0), (11.0, 3.0));
        assert!(west.seen_from(9.5, 3.0) && west.seen_from(10.0, -50.0));
        assert!(!west.seen_from(10.5, 3.0));
        let south = Mirror::across([0.0, 1.0], [0.0, 0.0]);
        let corner = west.after(&south);
        assert!(corner.seen_from(9.0, 1.0));
        assert!(!corner.seen_from(9.0, -1.0) && !corner.seen_from(11.0, 1.0));
    }
}
