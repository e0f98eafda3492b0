//! Evaluation: the `eval` command, and the metrics against py-motmetrics and TrackEval.

mod cli;
mod crosscheck;
