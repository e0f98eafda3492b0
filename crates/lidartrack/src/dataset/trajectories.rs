//! Recorded pedestrian trajectories: a CSV of `t,id,x,y` rows in, each person's time-ordered
//! samples out.
//!
//! The format is that of the ETH/UCY recordings as OpenTraj distributes them (and of
//! `../shared/data/trajectories/*.csv`): one row per person per sample, `t` in seconds, `id` an
//! integer identity, `x`, `y` in metres on the scene's ground plane (any fixed frame; placing it
//! in the simulator's world is the scenario's job). A header naming the four columns is
//! optional; with one, the columns may come in any order and further columns are ignored.
//! Rows need not be sorted: each person's samples are sorted by time here. Blank lines and lines
//! starting with `#` are skipped.
//!
//! Refused, with the file and line in the error: a row with a missing or non-numeric field, a
//! non-finite value, an id that is not an integer, and a person with two samples at the same
//! time (both lines named). Nothing else is assumed: not the sample rate, not that every
//! person is sampled at the same instants, not the size of the scene.

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::{Error, Result};

/// One recorded position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time, seconds (the recording's own clock).
    pub t_s: f64,
    /// Ground-plane x, metres (the recording's frame).
    pub x_m: f64,
    /// Ground-plane y, metres.
    pub y_m: f64,
}

/// Every person of one recording.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectories {
    /// Where the rows came from (the file name), for messages.
    pub source: String,
    /// Per person id, the samples in increasing time.
    pub people: BTreeMap<i64, Vec<Sample>>,
}

/// Column positions of `t`, `id`, `x`, `y`.
#[derive(Debug, Clone, Copy)]
struct Columns {
    t: usize,
    id: usize,
    x: usize,
    y: usize,
    needed: usize,
}

const DEFAULT_COLUMNS: Columns = Columns {
    t: 0,
    id: 1,
    x: 2,
    y: 3,
    needed: 4,
};

/// A header line names the columns; `None` when the line is data (its first field a number).
fn header(fields: &[&str], location: &str) -> Result<Option<Columns>> {
    if fields.first().is_some_and(|f| f.parse::<f64>().is_ok()) {
        return Ok(None);
    }
    let find = |name: &str| {
        fields
            .iter()
            .position(|f| f.eq_ignore_ascii_case(name))
            .ok_or_else(|| {
                Error::format(
                    location,
                    format!(
                        "header {:?} lacks the column '{name}' (need t, id, x, y)",
                        fields.join(",")
                    ),
                )
            })
    };
    let (t, id, x, y) = (find("t")?, find("id")?, find("x")?, find("y")?);
    Ok(Some(Columns {
        t,
        id,
        x,
        y,
        needed: t.max(id).max(x).max(y) + 1,
    }))
}

impl Trajectories {
    /// Reads a trajectory CSV file.
    pub fn read(path: &Path) -> Result<Self> {
        let text = crate::error::read_regular_text(path)?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses trajectory CSV text; `name` (the file name) is used in errors.
    pub fn parse(text: &str, name: &str) -> Result<Self> {
        let mut columns: Option<Columns> = None;
        // Per person: (time, x, y, line number) as read.
        let mut rows: BTreeMap<i64, Vec<(Sample, usize)>> = BTreeMap::new();
        for (i, raw) in text.lines().enumerate() {
            let line_no = i + 1;
            let line = raw.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let location = format!("{name}: line {line_no}");
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let cols = match columns {
                Some(c) => c,
                None => {
                    // The first non-blank line: a header, or already data in the default order.
                    let c = header(&fields, &location)?;
                    columns = Some(c.unwrap_or(DEFAULT_COLUMNS));
                    if c.is_some() {
                        continue;
                    }
                    DEFAULT_COLUMNS
                }
            };
            if fields.len() < cols.needed {
                return Err(Error::format(
                    location,
                    format!(
                        "{} fields, expected at least {} (t,id,x,y): {line:?}",
                        fields.len(),
                        cols.needed
                    ),
                ));
            }
            let number = |k: usize, what: &str| -> Result<f64> {
                match fields[k].parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(v),
                    _ => Err(Error::format(
                        &location,
                        format!("{what} '{}' is not a finite number", fields[k]),
                    )),
                }
            };
            let t_s = number(cols.t, "t")?;
            let x_m = number(cols.x, "x")?;
            let y_m = number(cols.y, "y")?;
            let id = crate::text::integer(fields[cols.id]).ok_or_else(|| {
                Error::format(
                    &location,
                    format!("id '{}' is not an integer", fields[cols.id]),
                )
            })?;
            rows.entry(id)
                .or_default()
                .push((Sample { t_s, x_m, y_m }, line_no));
        }
        let mut people = BTreeMap::new();
        for (id, mut samples) in rows {
            samples.sort_by(|a, b| a.0.t_s.total_cmp(&b.0.t_s));
            if let Some(w) = samples.windows(2).find(|w| w[0].0.t_s == w[1].0.t_s) {
                let (first, second) = if w[0].1 < w[1].1 {
                    (w[0].1, w[1].1)
                } else {
                    (w[1].1, w[0].1)
                };
                return Err(Error::format(
                    format!("{name}: line {second}"),
                    format!(
                        "person {id} has a second sample at t = {} s (the first is on line {first})",
                        w[0].0.t_s
                    ),
                ));
            }
            people.insert(id, samples.into_iter().map(|(s, _)| s).collect());
        }
        Ok(Self {
            source: name.to_string(),
            people,
        })
    }

    /// Earliest and latest sample time over everyone, seconds; `None` when empty.
    pub fn time_span_s(&self) -> Option<(f64, f64)> {
        let mut span: Option<(f64, f64)> = None;
        for s in self.people.values() {
            if let (Some(a), Some(b)) = (s.first(), s.last()) {
                span = Some(match span {
                    None => (a.t_s, b.t_s),
                    Some((lo, hi)) => (lo.min(a.t_s), hi.max(b.t_s)),
                });
            }
        }
        span
    }

    /// The ids with at least one sample in `[t0, t1]` (recording time, seconds), ascending.
    pub fn ids_present(&self, t0: f64, t1: f64) -> Vec<i64> {
        self.people
            .iter()
            .filter(|(_, s)| {
                s.first().is_some_and(|a| a.t_s <= t1) && s.last().is_some_and(|b| b.t_s >= t0)
            })
            .map(|(&id, _)| id)
            .collect()
    }

    /// Bounding box `(min_x, max_x, min_y, max_y)` of the samples of `ids` with times in
    /// `[t0, t1]`, metres; `None` when there are none.
    pub fn bounds(&self, ids: &[i64], t0: f64, t1: f64) -> Option<(f64, f64, f64, f64)> {
        let mut b: Option<(f64, f64, f64, f64)> = None;
        for id in ids {
            for s in self.people.get(id).into_iter().flatten() {
                if s.t_s < t0 || s.t_s > t1 {
                    continue;
                }
                b = Some(match b {
                    None => (s.x_m, s.x_m, s.y_m, s.y_m),
                    Some(q) => (
                        q.0.min(s.x_m),
                        q.1.max(s.x_m),
                        q.2.min(s.y_m),
                        q.3.max(s.y_m),
                    ),
                });
            }
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_in_any_order_and_unsorted_rows() {
        let t = Trajectories::parse("id,x,y,t\n2,1,1,0.4\n1,0,0,0.4\n1,5,5,0\n", "a.csv").unwrap();
        assert_eq!(t.people.len(), 2);
        let p1 = &t.people[&1];
        assert_eq!((p1[0].t_s, p1[0].x_m), (0.0, 5.0));
        assert_eq!((p1[1].t_s, p1[1].x_m), (0.4, 0.0));
        assert_eq!(t.time_span_s(), Some((0.0, 0.4)));
        assert_eq!(t.ids_present(0.1, 0.2), vec![1]);
        // No header: default order t,id,x,y.
        let t = Trajectories::parse("0,7,1,2\n0.4,7,1.5,2\n", "b.csv").unwrap();
        assert_eq!(t.people[&7][1].x_m, 1.5);
    }
}
