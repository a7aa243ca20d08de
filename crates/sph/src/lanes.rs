//! Four pairs at a time in the pair loops (`wide::f64x4`): a list walked in groups of
//! [`LANES`], the records gathered into lanes, the per-pair columns loaded and stored. Each
//! lane does the scalar pair's operations in the same order, so a loop over groups keeps the
//! bits of one pair at a time as long as its sums take the lanes in list order.

use wide::f64x4;

/// Pairs per group.
pub(crate) const LANES: usize = 4;

/// The group of `list` from entry `base`: its entries (the spare lanes of the last group repeat
/// its last entry, so every lane reads a real record) and how many of them are real.
#[inline(always)]
pub(crate) fn group(list: &[u32], base: usize) -> ([u32; LANES], usize) {
    let lanes = (list.len() - base).min(LANES);
    (
        std::array::from_fn(|l| list[base + l.min(lanes - 1)]),
        lanes,
    )
}

/// One field of four records, in lanes.
#[inline(always)]
pub(crate) fn gather<T>(records: [&T; LANES], field: impl Fn(&T) -> f64) -> f64x4 {
    f64x4::from_array(records.map(field))
}

/// `column[base..base + LANES]` in lanes.
#[inline(always)]
pub(crate) fn load(column: &[f64], base: usize) -> f64x4 {
    f64x4::from_array(column[base..base + LANES].try_into().expect("a lane group"))
}

/// `v` into `column[base..base + LANES]`.
#[inline(always)]
pub(crate) fn store(column: &mut [f64], base: usize, v: f64x4) {
    column[base..base + LANES].copy_from_slice(v.as_array());
}

/// max(t, 0) as the scalar loops take it (`t > 0 ? t : 0`).
#[inline(always)]
pub(crate) fn positive(t: f64x4) -> f64x4 {
    t.simd_gt(f64x4::ZERO).select(t, f64x4::ZERO)
}

/// `column[j]` for the four entries `js`, in lanes.
#[inline(always)]
pub(crate) fn gather_column(column: &[f64], js: [usize; LANES]) -> f64x4 {
    f64x4::from_array(js.map(|j| column[j]))
}

/// Whether each lane is one of the group's first `lanes` (a real pair), as a mask.
#[inline(always)]
pub(crate) fn real(lanes: usize) -> f64x4 {
    f64x4::from_array([0.0, 1.0, 2.0, 3.0]).simd_lt(f64x4::splat(lanes as f64))
}
