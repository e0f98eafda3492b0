//! Ground truth as the metrics see it: the simulator's per-frame object records
//! ([`GroundTruth`]: every object, seen or not) in, the rows that are scored out.

use std::collections::BTreeMap;

use super::{GroundTruth, ObjectClass};
use crate::eval::Row;

/// Ground-truth rows of the people: each person from the first to the last frame in which at
/// least `min_points` of their points were seen (occluded frames in between included).
/// Objects of other classes are ignored.
pub fn people_truth(truth: &[GroundTruth], min_points: u32) -> Vec<Row> {
    let mut by_person: BTreeMap<u32, Vec<&GroundTruth>> = BTreeMap::new();
    for g in truth.iter().filter(|g| g.class == ObjectClass::Person) {
        by_person.entry(g.id).or_default().push(g);
    }
    let mut rows = Vec::new();
    for (id, mut frames) in by_person {
        frames.sort_by_key(|g| g.frame);
        let seen = |g: &&&GroundTruth| g.visible_points >= min_points;
        let (Some(first), Some(last)) = (frames.iter().find(seen), frames.iter().rev().find(seen))
        else {
            continue;
        };
        let (first, last) = (first.frame, last.frame);
        rows.extend(
            frames
                .iter()
                .filter(|g| g.frame >= first && g.frame <= last)
                .map(|g| Row {
                    frame: g.frame as i64,
                    id: i64::from(id),
                    x_m: g.x_m,
                    y_m: g.y_m,
                }),
        );
    }
    rows.sort_by_key(|r| (r.frame, r.id));
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truth_spans_occlusions_between_first_and_last_sighting() {
        let g = |frame: usize, id: u32, class: ObjectClass, visible_points: u32| GroundTruth {
            frame,
            time_s: frame as f64 * 0.1,
            id,
            class,
            x_m: frame as f64,
            y_m: 0.0,
            z_m: 0.9,
            visible_points,
        };
        let p = ObjectClass::Person;
        // Person 1: unseen at frame 0, seen 1, hidden 2, seen 3, too few points 4 → frames 1..=3.
        // Person 2 is never seen enough; the pole is not a person.
        let truth = vec![
            g(0, 1, p, 0),
            g(1, 1, p, 50),
            g(2, 1, p, 0),
            g(3, 1, p, 30),
            g(4, 1, p, 5),
            g(0, 2, p, 10),
            g(1, 1001, ObjectClass::Pole, 500),
        ];
        let rows = people_truth(&truth, 20);
        let frames: Vec<i64> = rows.iter().map(|r| r.frame).collect();
        assert_eq!(frames, vec![1, 2, 3]);
        assert!(rows.iter().all(|r| r.id == 1));
    }
}
