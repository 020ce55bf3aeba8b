//! The advisor's JSON documents, `advice.json` and `conflicts.json` (docs/formats.md).
//!
//! Pure functions from values to text; the CLI writes them (atomically).

use serde::Serialize;

use super::{Advice, ConflictStats};

/// The `version` of both documents; bumped on any incompatible change.
pub const ADVICE_JSON_VERSION: u32 = 1;

#[derive(Serialize)]
struct AdviceDoc<'a> {
    version: u32,
    #[serde(flatten)]
    advice: &'a Advice,
}

#[derive(Serialize)]
struct ConflictsDoc<'a> {
    version: u32,
    width: u32,
    height: u32,
    #[serde(flatten)]
    conflicts: &'a ConflictStats,
}

/// `advice.json`: the baseline, every suggestion with its change and numbers, what was tried.
pub fn advice_json(advice: &Advice) -> String {
    let doc = AdviceDoc {
        version: ADVICE_JSON_VERSION,
        advice,
    };
    // Plain data (strings, integers, finite floats) always serialises.
    serde_json::to_string_pretty(&doc).expect("advice is plain serialisable data")
}

/// `conflicts.json`: the heat-map data of the baseline search on a `width × height` grid.
pub fn conflicts_json(conflicts: &ConflictStats, width: u32, height: u32) -> String {
    let doc = ConflictsDoc {
        version: ADVICE_JSON_VERSION,
        width,
        height,
        conflicts,
    };
    serde_json::to_string_pretty(&doc).expect("conflict counts are plain serialisable data")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conflicts_json_carries_version_size_and_both_phases() {
        let json = conflicts_json(&ConflictStats::default(), 3, 2);
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(v["version"], ADVICE_JSON_VERSION);
        assert_eq!(
            (v["width"].as_u64(), v["height"].as_u64()),
            (Some(3), Some(2))
        );
        assert!(v["initial"]["cells"].is_array() && v["resolving"]["pairs"].is_array());
    }
}
