//! The Environment Agency benchmark data shipped in `data/ea` (see its README): the files are
//! the published ones, and the reader gets them right (test2's DEM read from its `.gz`, test3's
//! with CRLF line ends and a lower-case `nodata_value`).

use floodsph_scenario::{parse_ascii_grid, prepare, read_ascii_grid_text, Bed, FileAccess};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

fn data(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/ea")
        .join(path)
}

fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The analytic surface of test 2 (data/ea/README.md), at a node.
fn test2_surface(x: f64, y: f64) -> f64 {
    use std::f64::consts::PI;
    let sx = (PI * x / 500.0).sin().powi(2);
    let sy = (PI * y / 500.0).sin().powi(2);
    8.7918 + 0.0006666 * y - 0.0005 * x + 8e-6 * (252.0 - y).max(0.0).powi(2)
        - 0.125 * sx
        - 0.125 * sy
        - 0.375 * sx * sy
}

/// The files hold values to 4 decimals: half a unit of the last place, plus f64 rounding.
const FOUR_DECIMALS: f64 = 0.5e-4 + 1e-9;

#[test]
fn small_files_are_the_published_ones() {
    for (file, sha) in [
        (
            "test2/Test2_BC.csv",
            "533033b11da4356efbf94c4518667a9e2fa9ce80f6f6142b64f4d230908b4b44",
        ),
        (
            "test2/Test2output.csv",
            "8ead735333d9e563851b4f669ff1afd43770ff206aeff1a6ea75032939ea5861",
        ),
        (
            "test3/test3DEM.asc",
            "da13f216f2d81c036e2cead67baf67f65e6a063f0b60db6f1295b991c762c9a8",
        ),
        (
            "test3/Test3BC.csv",
            "d3923341418fdcfc60163d4e2ef69e2f12d8cc702f5d15dc4a04f7e6a10d336f",
        ),
    ] {
        let bytes = std::fs::read(data(file)).unwrap();
        assert_eq!(sha256_hex(&bytes), sha, "{file}");
    }
}

#[test]
fn test2_dem_decompressed_is_the_published_file_and_matches_the_surface() {
    let text = read_ascii_grid_text(&data("test2/test2DEM.asc.gz")).unwrap();
    assert_eq!(text.len(), 9_965_074);
    assert_eq!(
        sha256_hex(text.as_bytes()),
        "92d85335a20c1b0dfeccc92d49df1bded32e5244be10a4a81a353d42d255f473"
    );
    let start = std::time::Instant::now();
    let g = parse_ascii_grid(&text).unwrap();
    eprintln!("test2DEM.asc (1201 x 1201) parsed in {:?}", start.elapsed());
    assert_eq!(
        (g.ncols, g.nrows, g.x0, g.y0, g.cell_size),
        (1201, 1201, -200.0, -200.0, 2.0)
    );
    assert!(g.values.iter().all(|v| v.is_finite()), "no NODATA cell");
    // Values sit at the nodes x = -200 + 2i, y = -200 + 2j (the README).
    let node = |x: f64, y: f64| {
        let (i, j) = (((x + 200.0) / 2.0) as usize, ((y + 200.0) / 2.0) as usize);
        g.at(i, j)
    };
    // The bed at the 16 output points as the README gives it (id = 4 x column + row + 1).
    let beds = [
        8.2085, 8.5418, 8.8750, 9.2083, 7.9585, 8.2918, 8.6250, 8.9583, 7.7085, 8.0418, 8.3750,
        8.7083, 7.4585, 7.7918, 8.1250, 8.4583,
    ];
    for (k, bed) in beds.iter().enumerate() {
        let (x, y) = (
            250.0 + 500.0 * (k / 4) as f64,
            250.0 + 500.0 * (k % 4) as f64,
        );
        assert_eq!(node(x, y), *bed, "point {} at ({x}, {y})", k + 1);
    }
    // The formula at a spread of nodes over the modelled square (some south of y = 252, where
    // the extra term acts), its corners and its centre.
    let mut checked = 0;
    for x in (0..=2000).step_by(58).chain([0, 1000, 2000]) {
        for y in (0..=2000).step_by(46).chain([0, 1000, 2000]) {
            let (x, y) = (x as f64, y as f64);
            let (got, want) = (node(x, y), test2_surface(x, y));
            assert!(
                (got - want).abs() <= FOUR_DECIMALS,
                "({x}, {y}): file {got}, formula {want}"
            );
            checked += 1;
        }
    }
    assert!(checked > 1500, "{checked}");
}

#[test]
fn test3_dem_crlf_lower_case_nodata_and_profile() {
    let raw = std::fs::read_to_string(data("test3/test3DEM.asc")).unwrap();
    assert!(raw.contains("\r\n") && raw.contains("nodata_value -999"));
    let g = parse_ascii_grid(&raw).unwrap();
    assert_eq!(
        (g.ncols, g.nrows, g.x0, g.y0, g.cell_size),
        (186, 71, -50.0, -20.0, 2.0)
    );
    assert!(g.values.iter().all(|v| v.is_finite()), "no NODATA cell");
    // A prismatic channel: every row is the first.
    let first = &g.values[..g.ncols];
    for row in g.values.chunks(g.ncols) {
        assert_eq!(row, first);
    }
    let centre = |i: usize| g.x0 + (i as f64 + 0.5) * g.cell_size;
    // The 1:200 ramp z = 10.4876 - 0.005 x (cell centres) down towards trough 1: exact from the
    // west end (x = -49) to x = 143, where the trough's rounding begins.
    let mut on_ramp = 0;
    for (i, &z) in first.iter().enumerate() {
        if centre(i) > 143.0 {
            break;
        }
        let want = 10.4876 - 0.005 * centre(i);
        assert!(
            (z - want).abs() <= FOUR_DECIMALS,
            "x = {}: {z} vs {want}",
            centre(i)
        );
        on_ramp += 1;
    }
    assert_eq!(on_ramp, 97);
    assert!((first[97] - (10.4876 - 0.005 * centre(97))).abs() > 1e-4);
    let at = |x: f64| first[((x - g.x0) / g.cell_size) as usize];
    let range = |a: f64, b: f64| {
        (0..g.ncols)
            .filter(move |&i| (a..=b).contains(&centre(i)))
            .map(|i| first[i])
    };
    // Trough 1 (bottom 9.7502 at x = 150), the crest (9.9998 at x = 200), trough 2 (9.7502 at
    // x = 250), the rise to 10.7226 at x = 321 (the last column's centre).
    assert_eq!(range(100.0, 175.0).fold(f64::INFINITY, f64::min), 9.7502);
    assert_eq!((at(149.5), at(150.5)), (9.7502, 9.7502));
    assert_eq!(
        range(160.0, 240.0).fold(f64::NEG_INFINITY, f64::max),
        9.9998
    );
    assert_eq!((at(199.5), at(200.5)), (9.9998, 9.9998));
    assert_eq!(range(225.0, 275.0).fold(f64::INFINITY, f64::min), 9.7502);
    assert_eq!(at(249.5), 9.7502);
    assert_eq!(centre(g.ncols - 1), 321.0);
    assert_eq!(first[g.ncols - 1], 10.7226);
}

#[test]
fn a_scenario_reads_the_gzipped_dem_as_a_file() {
    let scenario = floodsph_scenario::parse(
        r#"{ "version": 1, "dimensions": 2, "duration_s": 1,
             "terrain": { "ascii_grid_file": "test2/test2DEM.asc.gz" }, "manning": 0.03 }"#,
    )
    .unwrap();
    let p = prepare(&scenario, FileAccess::RelativeTo(&data(""))).unwrap();
    let Bed::Grid(g) = &p.bed else {
        panic!("not a grid bed")
    };
    assert_eq!((g.ncols, g.nrows, g.x0, g.y0), (1201, 1201, -200.0, -200.0));
    assert_eq!(g.at(225, 225), 8.2085);
}

#[test]
fn gzip_files_by_name_and_a_clear_error_when_corrupt() {
    use std::io::Write;
    let dir = std::env::temp_dir().join(format!("floodsph-gz-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let grid = "ncols 2\r\nnrows 1\r\nxllcenter 1\r\nyllcenter 1\r\ncellsize 2\r\n1 2\r\n";
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    enc.write_all(grid.as_bytes()).unwrap();
    let gz = enc.finish().unwrap();
    std::fs::write(dir.join("upper.ASC.GZ"), &gz).unwrap();
    assert_eq!(
        read_ascii_grid_text(&dir.join("upper.ASC.GZ")).unwrap(),
        grid
    );
    // Without the extension the bytes are taken as text (and are not UTF-8 here).
    std::fs::write(dir.join("plain.asc"), &gz).unwrap();
    assert!(read_ascii_grid_text(&dir.join("plain.asc")).is_err());

    std::fs::write(dir.join("truncated.asc.gz"), &gz[..gz.len() / 2]).unwrap();
    std::fs::write(dir.join("garbage.asc.gz"), grid).unwrap();
    for (name, what) in [
        ("truncated.asc.gz", "gzip: "),
        ("garbage.asc.gz", "gzip: "),
        ("absent.asc.gz", "cannot read"),
    ] {
        let scenario = floodsph_scenario::parse(&format!(
            r#"{{ "version": 1, "dimensions": 2, "duration_s": 1,
                 "terrain": {{ "ascii_grid_file": "{name}" }}, "manning": 0 }}"#
        ))
        .unwrap();
        let e = prepare(&scenario, FileAccess::RelativeTo(&dir)).unwrap_err();
        assert_eq!(e.path, "terrain.ascii_grid_file", "{name}");
        assert!(
            e.message.contains(what) && e.message.contains(name),
            "{name}: {e}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
