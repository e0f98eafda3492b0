//! The reports of the KITTI commands as the text the command line prints: the per-sequence
//! table of [`run_kitti`](super::run_kitti), the folds and held-out table of
//! [`run_cv`](super::run_cv), and the class-agnostic scores of
//! [`run_segments`](super::segments::run_segments). `Display` renders each, so a program
//! driving the library prints what `lidartrack kitti` prints.

use std::fmt::{self, Display, Formatter, Write};

use super::benchmark::KittiReport;
use super::cv::{criterion, CvReport};
use super::segments::{DetectorKind, SegmentsReport};
use lidartrack::eval::Metrics;

/// The columns of [`metrics_row`].
fn metrics_header(f: &mut impl Write) -> fmt::Result {
    writeln!(
        f,
        "{:<5} {:>7} {:>7} {:>7} {:>5} {:>5} {:>6} {:>6} {:>7} {:>7} {:>7}",
        "seq", "MOTA", "MOTP m", "IDF1", "IDSW", "Frag", "FP", "FN", "HOTA", "DetA", "AssA"
    )
}

/// One row of the CLEAR-MOT, IDF1 and HOTA figures (percent, MOTP in metres).
fn metrics_row(f: &mut impl Write, name: &str, m: &Metrics) -> fmt::Result {
    writeln!(
        f,
        "{:<5} {:>7.2} {:>7.3} {:>7.2} {:>5} {:>5} {:>6} {:>6} {:>7.2} {:>7.2} {:>7.2}",
        name,
        100.0 * m.mota,
        m.motp,
        100.0 * m.idf1,
        m.idsw,
        m.frag,
        m.fp,
        m.fn_,
        100.0 * m.hota,
        100.0 * m.deta,
        100.0 * m.assa
    )
}

impl Display for KittiReport {
    /// Per sequence and pooled scores, then the tracking loop's rate.
    fn fmt(&self, f: &mut Formatter<'_>) -> fmt::Result {
        metrics_header(f)?;
        for (name, m) in &self.table {
            metrics_row(f, name, m)?;
        }
        let n = self.frames as f64;
        writeln!(
            f,
            "tracking loop: {} frames in {:.3} s = {:.0} frames/s; with building and \
             filtering the result rows {:.3} s = {:.0} frames/s (class {}, gate {} m)",
            self.frames,
            self.tracking_s,
            n / self.tracking_s.max(1e-9),
            self.with_output_s,
            n / self.with_output_s.max(1e-9),
            self.class.name(),
            self.gate_m
        )
    }
}

impl Display for CvReport {
    /// Each fold's choice, the held-out table, how flat the optimum is (every fold's k-th
    /// best), and what all sequences together choose.
    fn fmt(&self, f: &mut Formatter<'_>) -> fmt::Result {
        let pct = |v: f64| 100.0 * v;
        let kin: String = self
            .pooled_with
            .iter()
            .map(|c| format!(", plus {}'s on the same sequences", c.name()))
            .collect();
        writeln!(
            f,
            "cross-validation, class {}: {} candidates, {} folds, criterion MOTA + IDF1 + HOTA \
             (%) of the training sequences pooled{kin}",
            self.class.name(),
            self.candidates.len(),
            self.folds.len()
        )?;
        for fold in &self.folds {
            let held: Vec<String> = fold.held_out.iter().map(|s| format!("{s:04}")).collect();
            let train = |k: usize| {
                fold.ranking.get(k - 1).map_or("-".to_string(), |&c| {
                    format!("{:.2}", pct(fold.train_scores[c]))
                })
            };
            writeln!(
                f,
                "fold held out {}: chose {} (train {}; #2 {}, #10 {})",
                held.join(" "),
                self.candidates[fold.chosen()].label,
                train(1),
                train(2),
                train(10)
            )?;
        }
        writeln!(f, "held-out rows, each sequence with its fold's choice:")?;
        metrics_header(f)?;
        for (s, m) in &self.per_sequence {
            metrics_row(f, &format!("{s:04}"), m)?;
        }
        metrics_row(f, "all", &self.pooled)?;
        for (k, m) in &self.by_rank {
            writeln!(
                f,
                "every fold's #{k}: MOTA {:.2} IDF1 {:.2} HOTA {:.2} IDSW {} FP {} FN {} \
                 (sum {:.2})",
                pct(m.mota),
                pct(m.idf1),
                pct(m.hota),
                m.idsw,
                m.fp,
                m.fn_,
                pct(criterion(m))
            )?;
        }
        if let Some(&best) = self.all_ranking.first() {
            writeln!(
                f,
                "chosen on all sequences (the preset): {} (score {:.2}; #2 {:.2})",
                self.candidates[best].label,
                pct(self.all_scores[best]),
                self.all_ranking
                    .get(1)
                    .map_or(f64::NAN, |&c| pct(self.all_scores[c]))
            )?;
        }
        writeln!(f, "{:.1} s", self.elapsed_s)
    }
}

impl Display for SegmentsReport {
    /// The detection report (when asked for), the scores, and the frame loop's rate.
    fn fmt(&self, f: &mut Formatter<'_>) -> fmt::Result {
        if let Some(d) = &self.detection {
            writeln!(f, "{}", d.table())?;
        }
        if let Some(d) = &self.detection_boxes {
            writeln!(f, "{}", d.table())?;
        }
        if let Some(d) = &self.detection_motion {
            writeln!(f, "{}", d.table())?;
        }
        write!(f, "{}", self.table())?;
        if let Some((id, frame, gap, d)) = self.largest_step {
            writeln!(
                f,
                "largest step between two rows of a track: {d:.2} m (track {id}, frame {frame}, \
                 {gap} frame{} after the row before)",
                if gap == 1 { "" } else { "s" }
            )?;
        }
        writeln!(
            f,
            "{} frames, {} {} in {:.2} s ({:.0} frames/s, detection and tracking)",
            self.frames,
            self.detections,
            match self.detector {
                DetectorKind::Segments => "segments",
                DetectorKind::PointRcnn => "detections",
            },
            self.loop_s,
            self.frames as f64 / self.loop_s.max(1e-9)
        )
    }
}

impl SegmentsReport {
    /// The scores as a text table (what `lidartrack kitti --detector segments` prints):
    /// per group, all objects and moving ones, MOTA, IDF1, HOTA (percent), IDSW, FP, FN and
    /// the scored rows; then how each moving labelled object was followed.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<9} {:<6} {:>7} {:>7} {:>7} {:>5} {:>5} {:>5} {:>6} {:>6} {:>7}",
            "group", "scored", "MOTA", "IDF1", "HOTA", "IDSW", "FP", "FN", "GT", "hyp", "MOTP m"
        );
        for r in &self.scores {
            let m = &r.metrics;
            let _ = writeln!(
                s,
                "{:<9} {:<6} {:>7.2} {:>7.2} {:>7.2} {:>5} {:>5} {:>5} {:>6} {:>6} {:>7.3}",
                r.group.name(),
                if r.moving { "moving" } else { "all" },
                100.0 * m.mota,
                100.0 * m.idf1,
                100.0 * m.hota,
                m.idsw,
                m.fp,
                m.fn_,
                m.gt,
                m.hyp,
                m.motp
            );
        }
        if !self.moving_objects.is_empty() {
            let _ = writeln!(
                s,
                "moving labelled objects, each scored alone against the moving rows:"
            );
            for o in &self.moving_objects {
                let _ = writeln!(
                    s,
                    "  {} {}: {} labelled frames while moving, {} matched, {} identity \
                     switches, {} track ids",
                    o.class, o.id, o.rows, o.matched, o.idsw, o.identities
                );
            }
        }
        s
    }
}
