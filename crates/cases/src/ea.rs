//! The Environment Agency benchmark tests 2 and 3 (CASES.md C and D, data/ea/README.md): their
//! inflow hydrographs, output points and the figures a run is checked against.

/// Test 3 inflow (s, m³/s), from Test3BC.csv: 1,310 m³ in all.
pub const TEST3_INFLOW: [[f64; 2]; 6] = [
    [0.0, 0.0],
    [5.0, 0.0],
    [15.0, 65.5],
    [25.0, 65.5],
    [35.0, 0.0],
    [900.0, 0.0],
];
/// Test 3 output points: the centres of trough 1 and trough 2.
pub const TEST3_POINTS: [(&str, f64, f64); 2] = [("P1", 150.0, 50.0), ("P2", 250.0, 50.0)];
/// Bed at the trough bottoms (m).
pub const TEST3_TROUGH_BED_M: f64 = 9.7502;
/// Crest between the troughs (m).
pub const TEST3_CREST_M: f64 = 9.9998;
/// Volume trough 1 holds below the crest (m³): less than the inflow by 2 m³, so only momentum
/// carries water into trough 2.
pub const TEST3_TROUGH1_VOLUME_M3: f64 = 1308.0;

/// Test 2 inflow (s, m³/s), from Test2_BC.csv (given there in minutes): 97,200 m³ in all.
pub const TEST2_INFLOW: [[f64; 2]; 6] = [
    [0.0, 0.0],
    [300.0, 0.0],
    [600.0, 20.0],
    [5160.0, 20.0],
    [5460.0, 0.0],
    [172_800.0, 0.0],
];

/// Test 2's 16 output points (id, x, y): id = 4 × column + row + 1.
pub fn test2_points() -> Vec<(u32, f64, f64)> {
    let c = [250.0, 750.0, 1250.0, 1750.0];
    (0..16)
        .map(|k| (k as u32 + 1, c[k / 4], c[k % 4]))
        .collect()
}

/// Bed at the 16 points (m), data/ea/README.md.
pub const TEST2_POINT_BED_M: [f64; 16] = [
    8.2085, 8.5418, 8.8750, 9.2083, 7.9585, 8.2918, 8.6250, 8.9583, 7.7085, 8.0418, 8.3750, 8.7083,
    7.4585, 7.7918, 8.1250, 8.4583,
];

/// Volume under a piecewise-linear series (m³ for a discharge series).
pub fn series_volume(series: &[[f64; 2]]) -> f64 {
    series
        .windows(2)
        .map(|w| 0.5 * (w[0][1] + w[1][1]) * (w[1][0] - w[0][0]))
        .sum()
}

/// Whether trough 2 got wet: the level at P2 rose at least `wet_depth_m` above the trough bed at
/// some output time, and when it first did.
pub fn first_wet(levels: &[(f64, Option<f64>)], bed_m: f64, wet_depth_m: f64) -> Option<f64> {
    levels
        .iter()
        .find(|(_, z)| z.is_some_and(|z| z - bed_m >= wet_depth_m))
        .map(|(t, _)| *t)
}
