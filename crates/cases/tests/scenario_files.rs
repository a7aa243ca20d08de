//! Every scenario file of the paper's cases prepares (terrain read, boundaries on the edge,
//! gauges inside), and says what it is in its `name`.

use floodsph_cases::{load_scenario, scenarios_dir};

fn check(prefixes: &[&str]) {
    let mut seen = 0;
    for entry in std::fs::read_dir(scenarios_dir()).unwrap() {
        let path = entry.unwrap().path();
        let file = path.file_name().unwrap().to_string_lossy().to_string();
        if !file.ends_with(".json") || !prefixes.iter().any(|p| file.starts_with(p)) {
            continue;
        }
        let prepared = load_scenario(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(
            prepared
                .scenario
                .name
                .as_deref()
                .is_some_and(|n| n.len() > 20),
            "{file}: the name says how the case was set"
        );
        seen += 1;
    }
    assert!(seen > 0);
}

#[test]
fn steady_profiles_waves_and_ea_test_3_prepare() {
    check(&["paper_m", "paper_wave", "paper_ea3", "ea3_"]);
}

#[test]
fn ea_test_2_prepares() {
    check(&["paper_ea2", "ea2_"]);
}
