//! Evaluation: the `eval` command, the metrics against py-motmetrics and TrackEval, the real-motion experiment's statistics.

mod cli;
mod crosscheck;
mod real_motion_stats;
mod resegment;
