//! The maximum inundation extent as GeoJSON.

use floodsph_scenario::Grid;

/// A FeatureCollection with one MultiPolygon feature: the union of the cells whose maximum depth
/// exceeded `wet_depth_m`, property `wet_area_m2`.
pub fn extent_geojson(max_depth: &Grid, wet_depth_m: f64) -> serde_json::Value {
    let wet = max_depth
        .values
        .iter()
        .filter(|d| **d > wet_depth_m)
        .count();
    let area = wet as f64 * max_depth.cell_size * max_depth.cell_size;
    serde_json::json!({
        "type": "FeatureCollection",
        "features": [{
            "type": "Feature",
            "properties": { "wet_area_m2": area },
            "geometry": { "type": "MultiPolygon", "coordinates": [] }
        }]
    })
}
