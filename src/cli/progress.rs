//! Progress of the long commands on stderr: what is being done, how far (of how many, when
//! known), the rate and the time left. One helper, so every command shows the same thing.
//! Hidden when stderr is not a terminal (logs, CI, pipes) or with the global `--quiet`, and
//! never written anywhere but stderr, so no output file depends on it.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};

use indicatif::{ProgressBar, ProgressStyle};

/// `--quiet`: no progress at all.
static QUIET: AtomicBool = AtomicBool::new(false);

/// Sets `--quiet` for every bar made afterwards.
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, Ordering::Relaxed);
}

/// A progress bar, or nothing (not a terminal, `--quiet`): every method is then a no-op.
pub struct Progress {
    bar: Option<ProgressBar>,
    unit: &'static str,
}

impl Progress {
    /// A bar for `what` counting `unit`s (e.g. "scans"), of `total` when known (a spinner with
    /// the count and rate otherwise).
    pub fn new(what: impl Into<String>, unit: &'static str, total: Option<u64>) -> Self {
        let shown = !QUIET.load(Ordering::Relaxed) && std::io::stderr().is_terminal();
        let bar = shown.then(|| ProgressBar::new(0));
        let p = Self { bar, unit };
        match total {
            Some(n) => p.set_total(n),
            None => p.style(false),
        }
        // The message after the style: setting it draws the bar, which with indicatif's
        // default style showed a full bar of 0/0 for a moment.
        if let Some(b) = &p.bar {
            b.set_message(what.into());
        }
        p
    }

    fn style(&self, known: bool) {
        let Some(b) = &self.bar else { return };
        let u = self.unit;
        let template = if known {
            format!("{{msg}} [{{bar:30}}] {{pos}}/{{len}} {u} ({{per_sec}}, {{eta}} left)")
        } else {
            format!("{{spinner}} {{msg}}: {{pos}} {u} ({{per_sec}}, {{elapsed}})")
        };
        // The templates are constants of this file: a bad one is a bug, shown as no style.
        if let Ok(s) = ProgressStyle::with_template(&template) {
            b.set_style(s.progress_chars("=> "));
        }
        if !known {
            b.enable_steady_tick(std::time::Duration::from_millis(200));
        }
    }

    /// The total, once it is known.
    pub fn set_total(&self, total: u64) {
        if let Some(b) = &self.bar {
            if b.length() != Some(total) {
                b.disable_steady_tick();
                b.set_length(total);
                self.style(true);
            }
        }
    }

    /// One more done.
    pub fn inc(&self) {
        if let Some(b) = &self.bar {
            b.inc(1);
        }
    }

    /// `done` of `total` done (callbacks of the library's long loops).
    pub fn set(&self, done: usize, total: usize) {
        self.set_total(total as u64);
        if let Some(b) = &self.bar {
            b.set_position(done as u64);
        }
    }

    /// Prints a line above the bar (a plain `eprintln!` when there is none).
    pub fn println(&self, line: &str) {
        match &self.bar {
            Some(b) => b.println(line),
            None => eprintln!("{line}"),
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }
}
