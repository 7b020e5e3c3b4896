//! The oracles of MODEL.md §10 from `spec/test_vectors.json` (mm, degrees, N), converted to the
//! FMU's SI units on request.

use std::collections::BTreeMap;

/// One test vector: a pose (L1, L2) in mm and the quantities computed for it.
#[derive(Debug, Clone)]
pub struct TestVector(BTreeMap<String, f64>);

impl TestVector {
    /// The raw value in the file's unit (mm, deg, N, mm/mm).
    pub fn raw(&self, key: &str) -> f64 {
        *self
            .0
            .get(key)
            .unwrap_or_else(|| panic!("test vector without {key}"))
    }

    /// A length in m.
    pub fn metres(&self, key: &str) -> f64 {
        self.raw(key) / 1000.0
    }

    /// An angle in rad.
    pub fn radians(&self, key: &str) -> f64 {
        self.raw(key).to_radians()
    }
}

/// The repository's one copy of the vectors (spec/README.md), compiled in: the tests read no
/// file at run time, so they pass wherever the test binary runs.
const VECTORS: &str = include_str!("../../spec/test_vectors.json");

/// All vectors of the file.
pub fn test_vectors() -> Vec<TestVector> {
    let json: serde_json::Value = serde_json::from_str(VECTORS)
        .unwrap_or_else(|e| panic!("spec/test_vectors.json is not JSON: {e}"));
    let list = json.as_array().expect("test_vectors.json holds a list");
    list.iter()
        .map(|entry| {
            let object = entry.as_object().expect("each test vector is an object");
            TestVector(
                object
                    .iter()
                    .filter_map(|(k, v)| v.as_f64().map(|v| (k.clone(), v)))
                    .collect(),
            )
        })
        .collect()
}

/// `|actual − expected| ≤ absolute + relative·|expected|`.
pub fn close(actual: f64, expected: f64, absolute: f64, relative: f64) -> bool {
    (actual - expected).abs() <= absolute + relative * expected.abs()
}
