//! The one interface every reader sits behind: [`ScanSource`] yields [`Scan`]s (points in the
//! sensor frame) one revolution at a time, so the pipeline does not care whether they come from
//! a simulation folder, a pcap, a ROS 2 bag or a live socket. [`SkipCounts`] is how a source
//! reports what it could not use instead of dropping it silently.

use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;

use crate::error::Result;
use crate::types::{PoseTrack, Scan};

/// What a live source saw of its packet stream, counted as it ran.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LiveStats {
    /// Data packets received (before any filter).
    pub received: u64,
    /// Packets found missing from the sensor's timestamp sequence (lost on the way).
    pub lost: u64,
    /// Packets that arrived after a later one and were put back in order (within the reorder
    /// window).
    pub reordered: u64,
    /// Packets that arrived after the window had already passed their time: dropped.
    pub late: u64,
    /// Times the sender restarted: its packets came from another source address (port), or
    /// after a silence of more than a second.
    pub restarts: u64,
}

impl std::fmt::Display for LiveStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} packets received, {} lost, {} reordered (put back in order), {} late (dropped), \
             {} sender restarts",
            self.received, self.lost, self.reordered, self.late, self.restarts
        )
    }
}

/// Counts of input the reader skipped, by reason (for example `"truncated record"`), so a run
/// can report what it could not use instead of dropping it silently.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SkipCounts {
    counts: BTreeMap<String, u64>,
}

impl SkipCounts {
    /// Counts one skipped item for `reason`.
    pub fn add(&mut self, reason: &str) {
        self.add_n(reason, 1);
    }

    /// Counts `n` skipped items for `reason` (no allocation once the reason is known: this
    /// runs per malformed or lost packet).
    pub fn add_n(&mut self, reason: &str, n: u64) {
        if n == 0 {
            return;
        }
        match self.counts.get_mut(reason) {
            Some(c) => *c += n,
            None => {
                self.counts.insert(reason.to_string(), n);
            }
        }
    }

    /// Adds every count of `other`.
    pub fn merge(&mut self, other: &SkipCounts) {
        for (k, v) in &other.counts {
            *self.counts.entry(k.clone()).or_insert(0) += v;
        }
    }

    /// Total number of skipped items.
    pub fn total(&self) -> u64 {
        self.counts.values().sum()
    }

    /// `(reason, count)` pairs in reason order.
    pub fn iter(&self) -> impl Iterator<Item = (&str, u64)> {
        self.counts.iter().map(|(k, v)| (k.as_str(), *v))
    }
}

impl std::fmt::Display for SkipCounts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.counts.is_empty() {
            return f.write_str("nothing skipped");
        }
        let parts: Vec<String> = self.iter().map(|(k, v)| format!("{v} {k}")).collect();
        f.write_str(&parts.join(", "))
    }
}

/// A source of scans, one revolution at a time, in time order.
pub trait ScanSource {
    /// The next scan, `None` at the end. An `Err` is fatal for this source; recoverable problems
    /// (a malformed packet) are counted in [`ScanSource::skipped`] instead.
    fn next_scan(&mut self) -> Option<Result<Scan>>;

    /// As [`ScanSource::next_scan`], but a source that waits for its input (a live sensor) also
    /// watches `stop` while it waits and, once it is set, hands out what it has assembled and
    /// then ends (`None`). Without this, Ctrl-C on a sensor that has gone quiet is seen only
    /// after the next packet, that is never. Sources that never wait (files) ignore `stop`: the
    /// caller checks it between scans.
    fn next_scan_until(&mut self, stop: &AtomicBool) -> Option<Result<Scan>> {
        let _ = stop;
        self.next_scan()
    }

    /// How many scans are still to come, when the source knows without reading them (a folder
    /// of scan files); `None` otherwise (captures, bags, sockets). For progress reports only.
    fn len_hint(&self) -> Option<usize> {
        None
    }

    /// What the source skipped so far.
    fn skipped(&self) -> SkipCounts {
        SkipCounts::default()
    }

    /// What went wrong with the input items it skipped, one line each naming the file (and
    /// offset) and why, for the report that [`ScanSource::skipped`] only counts.
    fn warnings(&self) -> Vec<String> {
        Vec::new()
    }

    /// Ego poses the source itself receives while it runs (a live sensor's GPS), for the scans
    /// it has delivered so far: `None` when it has none, so the caller keeps its own poses.
    fn live_poses(&self) -> Option<PoseTrack> {
        None
    }

    /// What a live source saw of its packet stream (losses, reordering, sender restarts);
    /// `None` for files.
    fn live_stats(&self) -> Option<LiveStats> {
        None
    }

    /// Hands a scan the consumer is done with back to the source, so that its point buffer is
    /// reused for a later scan instead of allocating a new one. Optional: sources that do not
    /// reuse buffers drop it.
    fn recycle(&mut self, scan: Scan) {
        drop(scan);
    }

    /// The next scan written into `scan` (whose previous buffer is recycled): the
    /// allocation-free way to read a long stream. `None` at the end, as for
    /// [`ScanSource::next_scan`]; on `None` or an error `scan` is left as it was.
    fn next_scan_into(&mut self, scan: &mut Scan) -> Option<Result<()>> {
        match self.next_scan()? {
            Ok(next) => {
                let old = std::mem::replace(scan, next);
                self.recycle(old);
                Some(Ok(()))
            }
            Err(e) => Some(Err(e)),
        }
    }
}
