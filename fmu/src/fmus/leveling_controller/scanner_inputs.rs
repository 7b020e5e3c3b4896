//! Which of the 32 `scanner.*.height[k]` inputs a master has set since instantiation.
//!
//! With `preview.source` = scanner the preview maps those inputs against distance. A master that
//! never wires them leaves them at their start value 0, which reads exactly like flat ground at
//! z = 0: the preview would then plan for a ground that is not there, silently. The shell applies
//! the start values through the setters before the model is handed to the master
//! ([`crate::fmi2::FmuModel::start_values_applied`]), so every setter call counted here is the
//! master's; the first step names the inputs never set (one notice, fmi2OK: the controller does
//! what it is told, the user should still hear of it).

use serde::{Deserialize, Serialize};

use crate::model::chassis::SCANNER_POINTS;

/// One flag per scanner input: left track first, then right, points 1..=16 each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub(super) struct ScannerInputsSet {
    left: [bool; SCANNER_POINTS],
    right: [bool; SCANNER_POINTS],
}

impl ScannerInputsSet {
    pub(super) fn mark(&mut self, left: bool, point: usize) {
        let line = if left {
            &mut self.left
        } else {
            &mut self.right
        };
        if let Some(set) = line.get_mut(point) {
            *set = true;
        }
    }

    /// The notice for the inputs never set, `None` when the master set them all.
    pub(super) fn notice(&self) -> Option<String> {
        let unset: Vec<String> = [("left", &self.left), ("right", &self.right)]
            .into_iter()
            .flat_map(|(side, line)| unset_runs(line).map(move |run| name_run(side, run)))
            .collect();
        if unset.is_empty() {
            return None;
        }
        Some(format!(
            "preview.enabled = true with preview.source = scanner, but the master has not set {} \
             since instantiation: the preview takes each of them at its start value, ground \
             at z = 0 m at that scanner point (as flat ground at height 0 would read); wire them \
             to the ForestryChassis outputs of the same names, or set preview.source = obstacle",
            unset.join(", ")
        ))
    }
}

/// Runs of consecutive unset points as 0-based inclusive ranges.
fn unset_runs(line: &[bool; SCANNER_POINTS]) -> impl Iterator<Item = (usize, usize)> {
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for (point, _) in line.iter().enumerate().filter(|(_, set)| !**set) {
        match runs.last_mut() {
            Some((_, last)) if *last + 1 == point => *last = point,
            _ => runs.push((point, point)),
        }
    }
    runs.into_iter()
}

fn name_run(side: &str, (first, last): (usize, usize)) -> String {
    if first == last {
        format!("scanner.{side}.height[{}]", first + 1)
    } else {
        format!("scanner.{side}.height[{}] to [{}]", first + 1, last + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_notice_names_the_runs_of_unset_inputs() {
        let mut set = ScannerInputsSet::default();
        let all = set.notice().unwrap_or_default();
        assert!(
            all.contains("scanner.left.height[1] to [16], scanner.right.height[1] to [16]"),
            "{all}"
        );
        for point in 0..SCANNER_POINTS {
            set.mark(true, point);
            if point != 4 && point != 9 && point != 10 {
                set.mark(false, point);
            }
        }
        let some = set.notice().unwrap_or_default();
        assert!(
            some.contains(
                "has not set scanner.right.height[5], scanner.right.height[10] to [11] since"
            ),
            "{some}"
        );
        assert!(!some.contains("scanner.left"), "{some}");
        set.mark(false, 4);
        set.mark(false, 9);
        set.mark(false, 10);
        assert_eq!(set.notice(), None);
    }
}
