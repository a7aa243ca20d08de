//! The maximum inundation extent as GeoJSON.
//!
//! The extent is the union of the wet cells, traced along cell edges: every edge between a wet
//! cell and a non-wet cell (or the grid edge) is walked with the wet cell on its left, so outer
//! rings come out counter-clockwise and holes clockwise (RFC 7946 right-hand rule) with no
//! orientation pass. Wet cells are connected only through a shared edge, so cells touching at a
//! corner are separate polygons. Where a polygon's boundary touches itself at such a corner (a dry
//! pocket meeting the outside, or two holes, only at a point), the traced ring is split there into
//! simple rings that touch at that point: an outer ring and a hole, or two holes.
//!
//! Everything is computed on integer cell-corner indices and turned into metres only when
//! written, so coordinates are exactly `x0 + i * cell_size`.

use floodsph_scenario::Grid;
use serde_json::{json, Value};

/// A FeatureCollection with one MultiPolygon feature: the union of the cells whose maximum depth
/// exceeded `wet_depth_m` (strictly; NaN cells never do), property `wet_area_m2`.
///
/// Polygons are ordered by their south-westernmost cell (rows from the south, then columns from
/// the west); each ring starts at its south-westernmost corner. A grid whose `values` do not hold
/// exactly `ncols x nrows` cells is malformed (loading a scenario rejects it) and gives the empty
/// extent rather than a guess.
pub fn extent_geojson(max_depth: &Grid, wet_depth_m: f64) -> Value {
    let mask = WetMask::new(max_depth, wet_depth_m);
    let wet_area_m2 = mask.wet_count as f64 * max_depth.cell_size * max_depth.cell_size;

    let cell_size = max_depth.cell_size;
    let point = |&corner: &Corner| {
        let (i, j) = mask.corner_indices(corner);
        Value::Array(vec![
            Value::from(max_depth.x0 + i as f64 * cell_size),
            Value::from(max_depth.y0 + j as f64 * cell_size),
        ])
    };
    let ring_json = |ring: &Ring| {
        let mut points: Vec<Value> = Vec::with_capacity(ring.len() + 1);
        points.extend(ring.iter().map(point));
        points.extend(ring.first().map(point));
        Value::Array(points)
    };
    let coordinates: Vec<Value> = trace_polygons(&mask)
        .iter()
        .map(|polygon| {
            let rings = std::iter::once(&polygon.outer).chain(&polygon.holes);
            Value::Array(rings.map(ring_json).collect())
        })
        .collect();

    let mut extent = json!({
        "type": "FeatureCollection",
        "features": [{
            "type": "Feature",
            "properties": { "wet_area_m2": wet_area_m2 },
            "geometry": { "type": "MultiPolygon", "coordinates": [] }
        }]
    });
    // Put in afterwards: `json!` would deep-copy the (possibly huge) coordinates.
    if let Some(slot) = extent.pointer_mut("/features/0/geometry/coordinates") {
        *slot = Value::Array(coordinates);
    }
    extent
}

/// A cell corner, as the index `j * stride + i` of corner (i, j) (column, row from south; in
/// 0..=ncols x 0..=nrows). With the mask's one-cell border that is also the index of the cell
/// whose north-east corner it is, which makes corners cheap to get from edges.
type Corner = usize;

/// A closed ring as its corners, without the closing repeat.
type Ring = Vec<Corner>;

/// Which cells are wet, with a border of dry cells all round so that neighbours are never off
/// the mask. Cell (col, row from south) is at `(row + 1) * stride + col + 1`.
struct WetMask {
    /// ncols + 2.
    stride: usize,
    wet: Vec<bool>,
    wet_count: usize,
}

impl WetMask {
    fn new(grid: &Grid, wet_depth_m: f64) -> Self {
        let (ncols, nrows) = (grid.ncols, grid.nrows);
        // Also catches ncols == 0, which `chunks_exact` below must not get.
        if ncols.checked_mul(nrows) != Some(grid.values.len()) || grid.values.is_empty() {
            return WetMask {
                stride: 2,
                wet: Vec::new(),
                wet_count: 0,
            };
        }
        let stride = ncols + 2;
        let mut wet = Vec::with_capacity(stride * (nrows + 2));
        wet.resize(stride, false);
        // `values` has the northernmost row first; the mask the southernmost.
        for row_from_north in grid.values.chunks_exact(ncols).rev() {
            wet.push(false);
            // `>` is false for NaN: cells outside the domain are never wet.
            wet.extend(row_from_north.iter().map(|depth| *depth > wet_depth_m));
            wet.push(false);
        }
        wet.resize(stride * (nrows + 2), false);
        let wet_count = wet.iter().filter(|w| **w).count();
        WetMask {
            stride,
            wet,
            wet_count,
        }
    }

    /// The cell one step from `cell` in `dir`; `cell` must not be on the border.
    #[inline]
    fn neighbour(&self, cell: usize, dir: Dir) -> usize {
        match dir {
            Dir::East => cell + 1,
            Dir::North => cell + self.stride,
            Dir::West => cell - 1,
            Dir::South => cell - self.stride,
        }
    }

    /// (column, row from south) of a corner.
    fn corner_indices(&self, corner: Corner) -> (usize, usize) {
        (corner % self.stride, corner / self.stride)
    }
}

/// A direction of travel along a cell edge, in counter-clockwise order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Dir {
    East = 0,
    North = 1,
    West = 2,
    South = 3,
}

impl Dir {
    const ALL: [Dir; 4] = [Dir::East, Dir::North, Dir::West, Dir::South];

    fn left(self) -> Dir {
        Dir::ALL[(self as usize + 1) % 4]
    }

    fn right(self) -> Dir {
        Dir::ALL[(self as usize + 3) % 4]
    }

    fn bit(self) -> u8 {
        1 << self as u8
    }
}

/// A boundary edge: the wet cell on its left and the direction it is walked in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Edge {
    cell: usize,
    dir: Dir,
}

impl Edge {
    /// The corner the edge leads to.
    fn end(self, mask: &WetMask) -> Corner {
        // Cell index = its north-east corner (see `Corner`).
        match self.dir {
            Dir::East => self.cell - mask.stride,
            Dir::North => self.cell,
            Dir::West => self.cell - 1,
            Dir::South => self.cell - mask.stride - 1,
        }
    }

    /// The boundary edge that follows this one, keeping the wet side on the left.
    #[inline]
    fn next(self, mask: &WetMask) -> Edge {
        let ahead_left = mask.neighbour(self.cell, self.dir);
        if !mask.wet[ahead_left] {
            // Around the corner of this cell. Also taken at a pinch (the cell ahead-right wet):
            // that is what keeps diagonal neighbours apart.
            return Edge {
                cell: self.cell,
                dir: self.dir.left(),
            };
        }
        let ahead_right = mask.neighbour(ahead_left, self.dir.right());
        if mask.wet[ahead_right] {
            Edge {
                cell: ahead_right,
                dir: self.dir.right(),
            }
        } else {
            Edge {
                cell: ahead_left,
                dir: self.dir,
            }
        }
    }
}

/// One polygon of the MultiPolygon: an outer ring (counter-clockwise) and its holes (clockwise).
#[derive(Default)]
struct PolygonRings {
    outer: Ring,
    holes: Vec<Ring>,
}

/// The polygons of the wet area, one per edge-connected group of wet cells, in the order of
/// their first cell (rows from the south, columns from the west).
fn trace_polygons(mask: &WetMask) -> Vec<PolygonRings> {
    let (group, group_count) = label_groups(mask);
    let mut polygons: Vec<PolygonRings> =
        (0..group_count).map(|_| PolygonRings::default()).collect();

    let mut untraced = boundary_edges(mask);
    // Per corner: its index in the walk being split, or `NOT_IN_WALK`.
    let mut position_in_walk = vec![NOT_IN_WALK; mask.wet.len()];
    let mut corners: Vec<Corner> = Vec::new();
    for cell in 0..untraced.len() {
        while untraced[cell] != 0 {
            let dir = Dir::ALL[untraced[cell].trailing_zeros() as usize];
            trace_ring(mask, &mut untraced, Edge { cell, dir }, &mut corners);
            // A traced ring never leaves the edge-connected group of its cells.
            let polygon = &mut polygons[group[cell]];
            for ring in split_into_simple_rings(&corners, &mut position_in_walk) {
                if is_counter_clockwise(mask, &ring) {
                    polygon.outer = ring;
                } else {
                    polygon.holes.push(ring);
                }
            }
        }
    }
    // Every group has exactly one counter-clockwise ring; this only guards the output.
    polygons.retain(|p| !p.outer.is_empty());
    polygons
}

const NOT_IN_WALK: usize = usize::MAX;
const NO_GROUP: usize = usize::MAX;

/// Labels each wet cell with its edge-connected group, numbered in cell order; other cells get
/// `NO_GROUP`. Returns the labels and the number of groups.
fn label_groups(mask: &WetMask) -> (Vec<usize>, usize) {
    // Union-find in one raster pass; a set's root is always its first cell, so the second pass
    // meets every root before the rest of its set.
    let mut parent: Vec<usize> = (0..mask.wet.len()).collect();
    fn root(parent: &mut [usize], mut cell: usize) -> usize {
        while parent[cell] != cell {
            parent[cell] = parent[parent[cell]];
            cell = parent[cell];
        }
        cell
    }
    for cell in 0..mask.wet.len() {
        if !mask.wet[cell] {
            continue;
        }
        for earlier in [
            mask.neighbour(cell, Dir::West),
            mask.neighbour(cell, Dir::South),
        ] {
            if mask.wet[earlier] {
                let (a, b) = (root(&mut parent, cell), root(&mut parent, earlier));
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let mut group = vec![NO_GROUP; mask.wet.len()];
    let mut count = 0;
    for cell in 0..mask.wet.len() {
        if mask.wet[cell] {
            let first = root(&mut parent, cell);
            group[cell] = if first == cell {
                count += 1;
                count - 1
            } else {
                group[first]
            };
        }
    }
    (group, count)
}

/// Per cell, a bit per direction (`Dir::bit`) for each of its edges that is on the boundary.
fn boundary_edges(mask: &WetMask) -> Vec<u8> {
    let mut edges = vec![0u8; mask.wet.len()];
    for (cell, bits) in edges.iter_mut().enumerate() {
        if !mask.wet[cell] {
            continue;
        }
        for dir in Dir::ALL {
            // Walked in `dir` with this cell on the left, the edge has this neighbour on its
            // right.
            if !mask.wet[mask.neighbour(cell, dir.right())] {
                *bits |= dir.bit();
            }
        }
    }
    edges
}

/// Walks the ring through `start`, marking its edges traced, and puts its corners (where the
/// direction changes, so collinear vertices are merged) into `corners`, in walking order.
fn trace_ring(mask: &WetMask, untraced: &mut [u8], start: Edge, corners: &mut Vec<Corner>) {
    corners.clear();
    let mut edge = start;
    loop {
        untraced[edge.cell] &= !edge.dir.bit();
        // Each boundary edge has exactly one successor and one predecessor, so this comes
        // back to `start`.
        let next = edge.next(mask);
        if next.dir != edge.dir {
            corners.push(edge.end(mask));
        }
        if next == start {
            break;
        }
        edge = next;
    }
}

/// Splits a closed walk that may visit a corner twice (at a pinch, where it touches itself) into
/// simple rings, each starting at its south-westernmost corner. `position_in_walk` must be all
/// `NOT_IN_WALK` and is left so.
fn split_into_simple_rings(corners: &[Corner], position_in_walk: &mut [usize]) -> Vec<Ring> {
    let mut rings = Vec::new();
    let mut open: Ring = Vec::with_capacity(corners.len());
    for &corner in corners {
        let first_visit = position_in_walk[corner];
        if first_visit == NOT_IN_WALK {
            position_in_walk[corner] = open.len();
            open.push(corner);
        } else {
            // Back at a corner already on the walk: the part since then is a closed loop.
            let mut ring = open.split_off(first_visit);
            for &later in &ring[1..] {
                position_in_walk[later] = NOT_IN_WALK;
            }
            open.push(corner);
            start_at_south_west(&mut ring);
            rings.push(ring);
        }
    }
    for &corner in &open {
        position_in_walk[corner] = NOT_IN_WALK;
    }
    start_at_south_west(&mut open);
    rings.push(open);
    rings
}

/// Rotates the ring to start at its southernmost corner, the westernmost of those; corner
/// indices order that way.
fn start_at_south_west(ring: &mut Ring) {
    if let Some((first, _)) = ring.iter().enumerate().min_by_key(|(_, &c)| c) {
        ring.rotate_left(first);
    }
}

/// Whether a simple ring that starts at its south-westernmost corner runs counter-clockwise:
/// from that corner it then heads east (clockwise ones head north).
fn is_counter_clockwise(mask: &WetMask, ring: &[Corner]) -> bool {
    // An eastward step adds less than a row to the corner index; a northward one a whole row.
    ring.len() > 1 && ring[1] - ring[0] < mask.stride
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grid from a picture, first line northernmost: `#` wet (depth 1), `.` dry (depth 0),
    /// `n` outside the domain (NaN). Unit cells from the origin.
    fn picture(lines: &[&str]) -> Grid {
        let ncols = lines.first().map_or(0, |l| l.len());
        let values = lines
            .iter()
            .flat_map(|l| l.chars())
            .map(|ch| match ch {
                '#' => 1.0,
                '.' => 0.0,
                'n' => f64::NAN,
                other => panic!("unknown cell {other:?}"),
            })
            .collect();
        Grid {
            x0: 0.0,
            y0: 0.0,
            cell_size: 1.0,
            ncols,
            nrows: lines.len(),
            values,
        }
    }

    type Point = (f64, f64);

    /// The MultiPolygon's coordinates as polygons of rings of points.
    fn polygons(extent: &Value) -> Vec<Vec<Vec<Point>>> {
        let feature = &extent["features"][0];
        assert_eq!(extent["type"], "FeatureCollection");
        assert_eq!(extent["features"].as_array().unwrap().len(), 1);
        assert_eq!(feature["type"], "Feature");
        assert_eq!(feature["geometry"]["type"], "MultiPolygon");
        let array = |v: &Value| v.as_array().unwrap().clone();
        array(&feature["geometry"]["coordinates"])
            .iter()
            .map(|polygon| {
                array(polygon)
                    .iter()
                    .map(|ring| {
                        array(ring)
                            .iter()
                            .map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
                            .collect()
                    })
                    .collect()
            })
            .collect()
    }

    fn wet_area(extent: &Value) -> f64 {
        extent["features"][0]["properties"]["wet_area_m2"]
            .as_f64()
            .unwrap()
    }

    /// A closed ring from its corners.
    fn ring(corners: &[(f64, f64)]) -> Vec<Point> {
        let mut ring = corners.to_vec();
        ring.push(corners[0]);
        ring
    }

    /// Shoelace area, taken relative to the first vertex so that large map coordinates do not
    /// cancel away the digits that matter.
    fn signed_area(ring: &[Point]) -> f64 {
        let (x0, y0) = ring[0];
        ring.windows(2)
            .map(|w| (w[0].0 - x0) * (w[1].1 - y0) - (w[1].0 - x0) * (w[0].1 - y0))
            .sum::<f64>()
            / 2.0
    }

    /// Even-odd ray casting; `p` must not lie on the ring.
    fn inside_ring(p: Point, ring: &[Point]) -> bool {
        let mut inside = false;
        for w in ring.windows(2) {
            let ((x1, y1), (x2, y2)) = (w[0], w[1]);
            if (y1 > p.1) != (y2 > p.1) && p.0 < x1 + (p.1 - y1) * (x2 - x1) / (y2 - y1) {
                inside = !inside;
            }
        }
        inside
    }

    fn inside_polygon(p: Point, polygon: &[Vec<Point>]) -> bool {
        inside_ring(p, &polygon[0]) && !polygon[1..].iter().any(|hole| inside_ring(p, hole))
    }

    /// Checks the invariants every extent must satisfy against the grid it was made from.
    fn check_invariants(grid: &Grid, wet_depth_m: f64, extent: &Value) {
        let polygons = polygons(extent);
        let cs = grid.cell_size;
        let wet = |col: usize, row: usize| grid.at(col, row) > wet_depth_m;
        let wet_cells = (0..grid.ncols)
            .flat_map(|c| (0..grid.nrows).map(move |r| (c, r)))
            .filter(|&(c, r)| wet(c, r))
            .count();
        assert_eq!(wet_area(extent), wet_cells as f64 * cs * cs);

        let mut area = 0.0;
        for polygon in &polygons {
            assert!(!polygon.is_empty());
            for (k, ring) in polygon.iter().enumerate() {
                // (c) closed, at least 4 corners, outer counter-clockwise, holes clockwise.
                assert!(ring.len() >= 5, "{ring:?}");
                assert_eq!(ring.first(), ring.last(), "not closed: {ring:?}");
                let a = signed_area(ring);
                if k == 0 {
                    assert!(a > 0.0, "outer ring not counter-clockwise: {ring:?}");
                } else {
                    assert!(a < 0.0, "hole not clockwise: {ring:?}");
                }
                area += a;
                // (d) no repeated vertex but the closing one.
                let corners = &ring[..ring.len() - 1];
                for (i, p) in corners.iter().enumerate() {
                    assert!(!corners[i + 1..].contains(p), "{p:?} repeats in {ring:?}");
                }
                // Axis-parallel edges, and every vertex a real corner (collinear ones merged).
                let n = corners.len();
                for i in 0..n {
                    let (a, b, c) = (corners[i], corners[(i + 1) % n], corners[(i + 2) % n]);
                    assert!(a.0 == b.0 || a.1 == b.1, "diagonal edge in {ring:?}");
                    assert!(
                        !((a.0 == b.0 && b.0 == c.0) || (a.1 == b.1 && b.1 == c.1)),
                        "collinear {b:?} in {ring:?}"
                    );
                }
                // Vertices are cell corners, computed exactly.
                for &(x, y) in corners {
                    let (i, j) = ((x - grid.x0) / cs, (y - grid.y0) / cs);
                    let (i, j) = (i.round(), j.round());
                    assert_eq!((x, y), (grid.x0 + i * cs, grid.y0 + j * cs));
                }
            }
        }
        // (a) outer minus holes sums to the wet area.
        let expected = wet_area(extent);
        assert!(
            (area - expected).abs() <= 1e-6 * expected.max(cs * cs),
            "area {area} != {expected}"
        );
        // (b) each cell centre is in exactly one polygon if wet, in none if not.
        for c in 0..grid.ncols {
            for r in 0..grid.nrows {
                let centre = (
                    grid.x0 + (c as f64 + 0.5) * cs,
                    grid.y0 + (r as f64 + 0.5) * cs,
                );
                let containing = polygons
                    .iter()
                    .filter(|p| inside_polygon(centre, p))
                    .count();
                assert_eq!(containing, usize::from(wet(c, r)), "cell ({c}, {r})");
            }
        }
    }

    fn extent_of(lines: &[&str]) -> (Grid, Value) {
        let grid = picture(lines);
        let extent = extent_geojson(&grid, 0.5);
        check_invariants(&grid, 0.5, &extent);
        (grid, extent)
    }

    #[test]
    fn single_cell() {
        let (_, extent) = extent_of(&["...", ".#.", "..."]);
        assert_eq!(
            extent,
            json!({
                "type": "FeatureCollection",
                "features": [{
                    "type": "Feature",
                    "properties": { "wet_area_m2": 1.0 },
                    "geometry": {
                        "type": "MultiPolygon",
                        "coordinates": [[[[1.0, 1.0], [2.0, 1.0], [2.0, 2.0], [1.0, 2.0], [1.0, 1.0]]]]
                    }
                }]
            })
        );
    }

    #[test]
    fn strip_is_four_corners() {
        let (_, extent) = extent_of(&["##########"]);
        assert_eq!(
            polygons(&extent),
            [[ring(&[(0.0, 0.0), (10.0, 0.0), (10.0, 1.0), (0.0, 1.0)])]]
        );
        assert_eq!(wet_area(&extent), 10.0);
        let (_, extent) = extent_of(&["#", "#", "#", "#"]);
        assert_eq!(
            polygons(&extent),
            [[ring(&[(0.0, 0.0), (1.0, 0.0), (1.0, 4.0), (0.0, 4.0)])]]
        );
    }

    #[test]
    fn l_shape() {
        let (_, extent) = extent_of(&["#..", "#..", "###"]);
        assert_eq!(
            polygons(&extent),
            [[ring(&[
                (0.0, 0.0),
                (3.0, 0.0),
                (3.0, 1.0),
                (1.0, 1.0),
                (1.0, 3.0),
                (0.0, 3.0)
            ])]]
        );
        assert_eq!(wet_area(&extent), 5.0);
    }

    #[test]
    fn ring_of_cells_has_a_hole() {
        let (_, extent) = extent_of(&["###", "#.#", "###"]);
        assert_eq!(
            polygons(&extent),
            [[
                ring(&[(0.0, 0.0), (3.0, 0.0), (3.0, 3.0), (0.0, 3.0)]),
                ring(&[(1.0, 1.0), (1.0, 2.0), (2.0, 2.0), (2.0, 1.0)]),
            ]]
        );
        assert_eq!(wet_area(&extent), 8.0);
    }

    #[test]
    fn island_in_a_hole_is_a_new_polygon() {
        let (_, extent) = extent_of(&[
            "#######", //
            "#.....#", //
            "#.###.#", //
            "#.#.#.#", //
            "#.###.#", //
            "#.....#", //
            "#######",
        ]);
        assert_eq!(
            polygons(&extent),
            [
                vec![
                    ring(&[(0.0, 0.0), (7.0, 0.0), (7.0, 7.0), (0.0, 7.0)]),
                    ring(&[(1.0, 1.0), (1.0, 6.0), (6.0, 6.0), (6.0, 1.0)]),
                ],
                vec![
                    ring(&[(2.0, 2.0), (5.0, 2.0), (5.0, 5.0), (2.0, 5.0)]),
                    ring(&[(3.0, 3.0), (3.0, 4.0), (4.0, 4.0), (4.0, 3.0)]),
                ],
            ]
        );
        assert_eq!(wet_area(&extent), 24.0 + 8.0);

        // Land, lake, island, pond, islet: five levels.
        let (_, extent) = extent_of(&[
            "#########",
            "#.......#",
            "#.#####.#",
            "#.#...#.#",
            "#.#.#.#.#",
            "#.#...#.#",
            "#.#####.#",
            "#.......#",
            "#########",
        ]);
        let polygons = polygons(&extent);
        let shape: Vec<usize> = polygons.iter().map(Vec::len).collect();
        assert_eq!(shape, [2, 2, 1]);
        assert_eq!(
            polygons[2],
            [ring(&[(4.0, 4.0), (5.0, 4.0), (5.0, 5.0), (4.0, 5.0)])]
        );
    }

    #[test]
    fn diagonal_neighbours_are_separate_polygons() {
        for lines in [["#.", ".#"], [".#", "#."]] {
            let (_, extent) = extent_of(&lines);
            let polygons = polygons(&extent);
            assert_eq!(polygons.len(), 2, "{lines:?}");
            assert!(polygons.iter().all(|p| p.len() == 1 && p[0].len() == 5));
        }
        let (_, extent) = extent_of(&["#.", ".#"]);
        assert_eq!(
            polygons(&extent),
            [
                [ring(&[(1.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0)])],
                [ring(&[(0.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)])],
            ]
        );
        // A checkerboard: every cell its own square.
        let (_, extent) = extent_of(&["#.#.", ".#.#", "#.#.", ".#.#"]);
        assert_eq!(polygons(&extent).len(), 8);
    }

    #[test]
    fn pocket_touching_the_outside_at_a_corner_is_a_hole() {
        // The dry pocket meets the outside only at the corner (1, 3): a hole touching the outer
        // ring at that point, both rings simple.
        let (_, extent) = extent_of(&[".###", "#..#", "#..#", "####"]);
        assert_eq!(
            polygons(&extent),
            [[
                ring(&[
                    (0.0, 0.0),
                    (4.0, 0.0),
                    (4.0, 4.0),
                    (1.0, 4.0),
                    (1.0, 3.0),
                    (0.0, 3.0)
                ]),
                ring(&[(1.0, 1.0), (1.0, 3.0), (3.0, 3.0), (3.0, 1.0)]),
            ]]
        );
        // Two holes touching each other at a corner.
        let (_, extent) = extent_of(&["####", "#.##", "##.#", "####"]);
        let polygons = polygons(&extent);
        assert_eq!(polygons.len(), 1);
        assert_eq!(polygons[0].len(), 3);
    }

    #[test]
    fn nan_cells_are_never_wet() {
        let (_, extent) = extent_of(&["nnn", "n#n", "nnn"]);
        assert_eq!(polygons(&extent).len(), 1);
        assert_eq!(wet_area(&extent), 1.0);
        // Whatever the threshold.
        let grid = picture(&["n"]);
        for wet_depth_m in [f64::NEG_INFINITY, -1.0, f64::NAN] {
            let extent = extent_geojson(&grid, wet_depth_m);
            assert_eq!(polygons(&extent).len(), 0);
            assert_eq!(wet_area(&extent), 0.0);
        }
    }

    #[test]
    fn threshold_is_strict() {
        let grid = Grid {
            x0: 0.0,
            y0: 0.0,
            cell_size: 1.0,
            ncols: 3,
            nrows: 1,
            values: vec![0.1, 0.1000001, 0.0999999],
        };
        let extent = extent_geojson(&grid, 0.1);
        check_invariants(&grid, 0.1, &extent);
        assert_eq!(
            polygons(&extent),
            [[ring(&[(1.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0)])]]
        );
        assert_eq!(wet_area(&extent), 1.0);
    }

    #[test]
    fn no_wet_cell_gives_empty_coordinates() {
        let (_, extent) = extent_of(&["...", "..."]);
        assert_eq!(extent["features"][0]["geometry"]["coordinates"], json!([]));
        assert_eq!(wet_area(&extent), 0.0);
    }

    #[test]
    fn degenerate_grids_do_not_panic() {
        let grid = |ncols, nrows, values: Vec<f64>| Grid {
            x0: 0.0,
            y0: 0.0,
            cell_size: 1.0,
            ncols,
            nrows,
            values,
        };
        for g in [
            grid(0, 0, vec![]),
            grid(0, 5, vec![]),
            grid(5, 0, vec![]),
            // Malformed: values not ncols x nrows.
            grid(2, 2, vec![1.0]),
            grid(1, 1, vec![1.0, 1.0]),
            grid(usize::MAX, 3, vec![1.0]),
        ] {
            let extent = extent_geojson(&g, 0.5);
            assert_eq!(polygons(&extent).len(), 0);
            assert_eq!(wet_area(&extent), 0.0);
        }
    }

    #[test]
    fn coordinates_are_exact_in_metres() {
        let mut grid = picture(&["##.", "#..", "..."]);
        grid.x0 = 512_345.7;
        grid.y0 = 6_123_456.3;
        grid.cell_size = 0.1;
        let extent = extent_geojson(&grid, 0.5);
        check_invariants(&grid, 0.5, &extent);
        let p = |i: f64, j: f64| (grid.x0 + i * 0.1, grid.y0 + j * 0.1);
        assert_eq!(
            polygons(&extent),
            [[ring(&[
                p(0.0, 1.0),
                p(1.0, 1.0),
                p(1.0, 2.0),
                p(2.0, 2.0),
                p(2.0, 3.0),
                p(0.0, 3.0)
            ])]]
        );
        assert_eq!(wet_area(&extent), 3.0 * 0.1 * 0.1);
    }

    /// splitmix64: deterministic and good enough to make test grids.
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        }

        fn below(&mut self, n: u64) -> usize {
            (self.next() % n) as usize
        }

        fn unit(&mut self) -> f64 {
            (self.next() >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn random_grids_keep_the_invariants() {
        let mut rng = Rng(0x5eed_f100d);
        for _ in 0..4000 {
            let (ncols, nrows) = (rng.below(10), rng.below(10));
            let wet_fraction = rng.unit();
            let nan_fraction = if rng.below(3) == 0 { 0.2 } else { 0.0 };
            let values = (0..ncols * nrows)
                .map(|_| {
                    if rng.unit() < nan_fraction {
                        f64::NAN
                    } else if rng.unit() < wet_fraction {
                        1.0
                    } else {
                        // Dry, including exactly at the threshold.
                        [0.0, 0.5][rng.below(2)]
                    }
                })
                .collect();
            let grid = Grid {
                x0: [0.0, -3.0, 1000.5][rng.below(3)],
                y0: [0.0, 7.0, -250.25][rng.below(3)],
                cell_size: [1.0, 0.5, 2.0, 30.0][rng.below(4)],
                ncols,
                nrows,
                values,
            };
            let extent = extent_geojson(&grid, 0.5);
            check_invariants(&grid, 0.5, &extent);
        }
    }

    #[test]
    fn large_grid_keeps_the_invariants() {
        let mut rng = Rng(42);
        let n = 1201;
        let grid = Grid {
            x0: 0.0,
            y0: 0.0,
            cell_size: 1.0,
            ncols: n,
            nrows: n,
            values: (0..n * n).map(|_| rng.below(2) as f64).collect(),
        };
        let extent = extent_geojson(&grid, 0.5);
        let polygons = polygons(&extent);
        let area: f64 = polygons.iter().flatten().map(|r| signed_area(r)).sum();
        assert_eq!(area, wet_area(&extent));
        assert!(polygons
            .iter()
            .enumerate()
            .all(|(k, p)| signed_area(&p[0]) > 0.0
                && p[1..].iter().all(|h| signed_area(h) < 0.0)
                && p.iter().all(|r| r.first() == r.last())
                || panic!("polygon {k}")));
    }
}
