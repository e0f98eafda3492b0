//! Where identities are at risk, from the truth, and which identity switches happened there.
//!
//! In: the scored ground truth of one run (people, world frame), the simulator's occlusion
//! intervals and the segments that held points of two people; a tracker's output rows. Out:
//! [`AmbiguousEvent`]s (the same for every association mode, since they come from the truth),
//! each identity switch with its frame and person ([`clear_switches`]), and how many switches
//! fall at an event ([`switches_at_events`]).
//!
//! An event is a run of frames (gaps of up to [`EVENT_GAP_FRAMES`] bridged) in which
//! - **close**: two scored people are within `close_m` of each other, so that one gate can hold
//!   both (at the tracker's defaults a gate is about 0.6 m in radius);
//! - **merged**: one segment holds at least [`MERGED_MIN_POINTS`] points of each of two people
//!   (they came out as one object);
//! - **occluded**: a scored person within the scored range had at most
//!   [`OCCLUDED_MAX_POINTS`] returns (hidden, or nearly, by someone else).
//!
//! A switch is *at* an event when its person takes part in the event and it happens from
//! [`BEFORE_FRAMES`] frames before the event's first frame to [`AFTER_FRAMES`] frames after its
//! last: a swap shows when the two tracks part again, and a lost identity when the hidden
//! person reappears.

use std::collections::{BTreeMap, HashMap};

use serde::{Deserialize, Serialize};

use lidartrack::eval::Row;
use lidartrack::sim::{occlusion_intervals, GroundTruth, ObjectClass};
use lidartrack::types::Pose;

/// Frames of gap bridged inside one event.
pub const EVENT_GAP_FRAMES: i64 = 2;
/// Points of each person a segment must hold to count as merged.
pub const MERGED_MIN_POINTS: usize = 5;
/// At most this many returns: occluded.
pub const OCCLUDED_MAX_POINTS: u32 = 10;
/// A switch this many frames before an event still belongs to it.
pub const BEFORE_FRAMES: i64 = 5;
/// A switch this many frames after an event still belongs to it.
pub const AFTER_FRAMES: i64 = 20;

/// What makes an event ambiguous.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EventKind {
    /// Two people within the closeness distance.
    Close,
    /// Two people in one segment.
    Merged,
    /// One person (nearly) hidden.
    Occluded,
}

impl EventKind {
    /// All kinds, in report order.
    pub const ALL: [EventKind; 3] = [EventKind::Close, EventKind::Merged, EventKind::Occluded];

    /// The kind's name in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            EventKind::Close => "close",
            EventKind::Merged => "merged",
            EventKind::Occluded => "occluded",
        }
    }
}

/// One ambiguous event.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AmbiguousEvent {
    /// Kind.
    pub kind: EventKind,
    /// The person (ground-truth id), and the other one for close and merged events.
    pub people: (i64, Option<i64>),
    /// First and last frame.
    pub frames: (i64, i64),
}

/// Runs of frames per key, gaps of up to [`EVENT_GAP_FRAMES`] bridged.
fn runs<K: Ord + Copy>(mut hits: Vec<(K, i64)>) -> Vec<(K, (i64, i64))> {
    hits.sort();
    hits.dedup();
    let mut out: Vec<(K, (i64, i64))> = Vec::new();
    for (k, f) in hits {
        match out.last_mut() {
            Some((lk, (_, last))) if *lk == k && f - *last <= EVENT_GAP_FRAMES + 1 => *last = f,
            _ => out.push((k, (f, f))),
        }
    }
    out
}

/// The events of one run. `truth` are the scored rows (ids as `people` and `merged` use them);
/// `ground_truth` and `true_poses` the simulator's records (poses by frame index); `merged`
/// the frames with a segment holding two people, `(frame, id_a, id_b)`; an occlusion counts
/// only in the frames where its person is scored.
pub fn find_events(
    truth: &[Row],
    ground_truth: &[GroundTruth],
    true_poses: &[Pose],
    merged: &[(i64, i64, i64)],
    close_m: f64,
    range_m: f64,
) -> Vec<AmbiguousEvent> {
    let mut by_frame: BTreeMap<i64, Vec<&Row>> = BTreeMap::new();
    for r in truth {
        by_frame.entry(r.frame).or_default().push(r);
    }
    let mut close = Vec::new();
    for (&f, rows) in &by_frame {
        for (i, a) in rows.iter().enumerate() {
            for b in &rows[i + 1..] {
                if (a.x_m - b.x_m).hypot(a.y_m - b.y_m) <= close_m {
                    close.push(((a.id.min(b.id), a.id.max(b.id)), f));
                }
            }
        }
    }
    let mut out: Vec<AmbiguousEvent> = runs(close)
        .into_iter()
        .map(|((a, b), frames)| AmbiguousEvent {
            kind: EventKind::Close,
            people: (a, Some(b)),
            frames,
        })
        .collect();
    let merged_hits = merged
        .iter()
        .map(|&(f, a, b)| ((a.min(b), a.max(b)), f))
        .collect();
    out.extend(
        runs(merged_hits)
            .into_iter()
            .map(|((a, b), frames)| AmbiguousEvent {
                kind: EventKind::Merged,
                people: (a, Some(b)),
                frames,
            }),
    );
    let scored: std::collections::HashSet<(i64, i64)> =
        truth.iter().map(|r| (r.id, r.frame)).collect();
    let people: Vec<GroundTruth> = ground_truth
        .iter()
        .filter(|g| g.class == ObjectClass::Person)
        .copied()
        .collect();
    let mut hidden = Vec::new();
    for iv in occlusion_intervals(&people, true_poses, OCCLUDED_MAX_POINTS, range_m) {
        let id = i64::from(iv.id);
        for f in iv.frames.0..=iv.frames.1 {
            if scored.contains(&(id, f as i64)) {
                hidden.push((id, f as i64));
            }
        }
    }
    out.extend(runs(hidden).into_iter().map(|(id, frames)| AmbiguousEvent {
        kind: EventKind::Occluded,
        people: (id, None),
        frames,
    }));
    out
}

/// Minimum-cost assignment with NaN for forbidden pairs, the rule of py-motmetrics (and of
/// `eval::metrics`): forbidden pairs priced so that the number of pairs is maximised first.
fn assign(nr: usize, nc: usize, cost: &[f64]) -> Vec<(usize, usize)> {
    if nr == 0 || nc == 0 {
        return Vec::new();
    }
    let max_abs = cost
        .iter()
        .filter(|c| c.is_finite())
        .fold(f64::NEG_INFINITY, |m, c| m.max(c.abs()));
    if max_abs == f64::NEG_INFINITY {
        return Vec::new();
    }
    let large = 2.0 * nr.min(nc) as f64 * (max_abs + 1.0) + 1.0;
    let finite: Vec<f64> = cost
        .iter()
        .map(|&c| if c.is_finite() { c } else { large })
        .collect();
    let (rows, cols) = lsap::solve(nr, nc, &finite, false).unwrap_or_default();
    rows.into_iter()
        .zip(cols)
        .filter(|&(r, c)| cost[r * nc + c].is_finite())
        .collect()
}

/// The identity switches of CLEAR-MOT, each as `(frame, ground-truth id)`: the same matching
/// as [`lidartrack::eval::evaluate`] (established pairs carried forward while within `max_dist_m`,
/// then a minimum-distance assignment of the rest; a switch is a person matched to another
/// hypothesis than last time), so their number equals its `idsw`.
pub fn clear_switches(gt: &[Row], hyp: &[Row], max_dist_m: f64) -> Vec<(i64, i64)> {
    let mut frames: BTreeMap<i64, (Vec<&Row>, Vec<&Row>)> = BTreeMap::new();
    for r in gt {
        frames.entry(r.frame).or_default().0.push(r);
    }
    for r in hyp {
        frames.entry(r.frame).or_default().1.push(r);
    }
    let max_d2 = max_dist_m * max_dist_m;
    let mut last: HashMap<i64, i64> = HashMap::new();
    let mut out = Vec::new();
    for (&f, (g, h)) in &frames {
        let (no, nh) = (g.len(), h.len());
        if no == 0 || nh == 0 {
            continue;
        }
        let mut dist = Vec::with_capacity(no * nh);
        for a in g {
            for b in h {
                let (dx, dy) = (a.x_m - b.x_m, a.y_m - b.y_m);
                let q = dx * dx + dy * dy;
                dist.push(if q > max_d2 { f64::NAN } else { q.sqrt() });
            }
        }
        let mut g_done = vec![false; no];
        let mut h_done = vec![false; nh];
        for i in 0..no {
            let Some(&prev) = last.get(&g[i].id) else {
                continue;
            };
            if let Some(j) = (0..nh).find(|&j| !h_done[j] && h[j].id == prev) {
                if dist[i * nh + j].is_finite() {
                    g_done[i] = true;
                    h_done[j] = true;
                }
            }
        }
        let mut cost = dist;
        for i in 0..no {
            for j in 0..nh {
                if g_done[i] || h_done[j] {
                    cost[i * nh + j] = f64::NAN;
                }
            }
        }
        for (i, j) in assign(no, nh, &cost) {
            let (o, hid) = (g[i].id, h[j].id);
            if last.get(&o).is_some_and(|&p| p != hid) {
                out.push((f, o));
            }
            last.insert(o, hid);
        }
    }
    out
}

/// For each switch, whether it falls at one of `events` (see the module docs); per kind, the
/// number of switches at an event of that kind (a switch may count for several kinds, and once
/// in the total). Returns `(total at any event, per kind in [`EventKind::ALL`] order)`.
pub fn switches_at_events(
    switches: &[(i64, i64)],
    events: &[AmbiguousEvent],
) -> (usize, [usize; 3]) {
    let mut total = 0;
    let mut per_kind = [0usize; 3];
    for &(f, id) in switches {
        let mut any = false;
        for (k, kind) in EventKind::ALL.iter().enumerate() {
            let hit = events.iter().any(|e| {
                e.kind == *kind
                    && (e.people.0 == id || e.people.1 == Some(id))
                    && f >= e.frames.0 - BEFORE_FRAMES
                    && f <= e.frames.1 + AFTER_FRAMES
            });
            if hit {
                per_kind[k] += 1;
                any = true;
            }
        }
        if any {
            total += 1;
        }
    }
    (total, per_kind)
}

#[cfg(test)]
mod tests {
    use super::*;
    use lidartrack::eval::{evaluate, MetricsOptions};
    use rand::{Rng, SeedableRng};

    fn row(frame: i64, id: i64, x: f64, y: f64) -> Row {
        Row {
            frame,
            id,
            x_m: x,
            y_m: y,
        }
    }

    /// The switch list has exactly as many entries as the metrics' IDSW, on random tracks
    /// that swap, vanish and come back.
    #[test]
    fn switches_agree_with_the_metrics() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..200 {
            let mut gt = Vec::new();
            let mut hyp = Vec::new();
            for f in 0..40 {
                for id in 0..4 {
                    let (x, y) = (id as f64 * 0.8 + 0.02 * f as f64, 0.0);
                    gt.push(row(f, id, x, y));
                    if rng.gen_bool(0.85) {
                        let hid = if rng.gen_bool(0.05) {
                            10 + rng.gen_range(0..6)
                        } else {
                            id + 100 * (f / 15)
                        };
                        if !hyp.iter().any(|r: &Row| r.frame == f && r.id == hid) {
                            hyp.push(row(f, hid, x + rng.gen_range(-0.5..0.5), y));
                        }
                    }
                }
            }
            let m = evaluate(&gt, &hyp, &MetricsOptions::default()).unwrap();
            assert_eq!(clear_switches(&gt, &hyp, 1.0).len() as u64, m.idsw);
        }
    }

    #[test]
    fn events_and_switches_at_them() {
        // Two people walk towards each other along x, pass within 0.5 m at frames 10–12.
        let mut truth = Vec::new();
        for f in 0..30 {
            let d = (f as f64 - 11.0) * 0.2;
            truth.push(row(f, 1, -d, 0.25));
            truth.push(row(f, 2, d, -0.25));
        }
        let ev = find_events(&truth, &[], &[], &[(11, 2, 1), (12, 1, 2)], 1.0, 12.0);
        let close: Vec<_> = ev.iter().filter(|e| e.kind == EventKind::Close).collect();
        assert_eq!(close.len(), 1);
        // |2d| ≤ sqrt(1 − 0.25) → |f − 11| ≤ 2.16: frames 9..=13.
        assert_eq!(close[0].frames, (9, 13));
        assert_eq!(close[0].people, (1, Some(2)));
        let merged: Vec<_> = ev.iter().filter(|e| e.kind == EventKind::Merged).collect();
        assert_eq!((merged.len(), merged[0].frames), (1, (11, 12)));
        // A switch of person 1 at frame 20 is at the close event (13 + 20 ≥ 20); one of
        // person 1 at frame 40 is not; one of person 3 never.
        let (total, kinds) = switches_at_events(&[(20, 1), (40, 1), (10, 3)], &ev);
        assert_eq!((total, kinds), (1, [1, 1, 0]));
    }
}
