//! A sweep's progress on stderr, for `cspm sweep status --watch` and `cspm sweep
//! run`: a bar on a terminal, plain lines otherwise (a pipe or a log file gets a
//! line when what it says changes, never a bar's redraws). The bar and its text are
//! set from the same status and drawn together, and the last state is left as a
//! plain line, so whatever follows (the JSON, a table) starts on a line of its own.

use cspm_queue::SweepStatus;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Bar positions per unit of `progress` (0..1).
const SCALE: u64 = 1000;

/// The display of one sweep's progress.
pub struct Progress {
    bar: Option<ProgressBar>,
    /// Plain mode: the last line printed, so an unchanged state prints nothing.
    last: String,
    /// Plain mode: print only when the percentage crosses a multiple of this (1:
    /// every change).
    step: u32,
    label: String,
}

impl Progress {
    /// A bar when stderr is a terminal, else plain lines; `step` is the percentage
    /// step between plain lines (1: whenever the line changes).
    pub fn new(label: String, step: u32) -> Self {
        let bar = std::io::IsTerminal::is_terminal(&std::io::stderr()).then(|| {
            let bar = ProgressBar::with_draw_target(Some(SCALE), ProgressDrawTarget::stderr());
            bar.set_style(
                ProgressStyle::with_template("{prefix} [{bar:30}] {msg} ({elapsed})")
                    .expect("a valid template")
                    .progress_chars("=> "),
            );
            bar.set_prefix(label.clone());
            bar
        });
        Progress {
            bar,
            last: String::new(),
            step: step.max(1),
            label,
        }
    }

    /// Shows `status`.
    pub fn update(&mut self, status: &SweepStatus) {
        let text = describe(status);
        match &self.bar {
            Some(bar) => {
                // Message and position together, then one draw: set_position alone
                // draws at once with the previous message, which put the bar a poll
                // ahead of its text.
                bar.set_message(text);
                bar.set_position(position(status.progress));
                bar.force_draw();
            }
            None => {
                let pct = percent(status.progress);
                let crossed = pct / self.step != percent_of(&self.last) / self.step;
                let first = self.last.is_empty();
                let done = status.finished;
                if text != self.last && (first || crossed || done || self.step == 1) {
                    eprintln!("{}: {text}", self.label);
                }
                self.last = text;
            }
        }
    }

    /// Leaves the last state on a line of its own.
    pub fn finish(&mut self, status: &SweepStatus) {
        match self.bar.take() {
            Some(bar) => {
                bar.finish_and_clear();
                eprintln!("{}: {}", self.label, describe(status));
            }
            None => {
                let text = describe(status);
                if text != self.last {
                    eprintln!("{}: {text}", self.label);
                }
            }
        }
    }
}

fn position(progress: f64) -> u64 {
    (progress.clamp(0.0, 1.0) * SCALE as f64).floor() as u64
}

/// Whole percent, rounded down: 100 % only once every job is done.
fn percent(progress: f64) -> u32 {
    (progress.clamp(0.0, 1.0) * 100.0).floor() as u32
}

/// The percentage a line of [`describe`] starts with (0 for none).
fn percent_of(line: &str) -> u32 {
    line.trim_start()
        .split('%')
        .next()
        .and_then(|p| p.trim().parse().ok())
        .unwrap_or(0)
}

/// One line for a sweep's state, every number from one status: the percentage is
/// `progress` (done jobs plus the running ones' fractions over the jobs so far);
/// "done" counts succeeded, diverged and failed jobs, as `progress` does, and
/// cancelled ones are named apart.
pub fn describe(status: &SweepStatus) -> String {
    let c = &status.counts;
    let done = c.succeeded + c.diverged + c.failed;
    // A search's jobs grow as its steps finish; a plain grid has one job per point.
    // Progress is over `max_jobs` then (the API's), an upper bound on the jobs.
    let points = if status.max_jobs > status.total && !status.finished {
        format!(
            " ({} points; % of at most {} jobs, an upper bound)",
            status.points, status.max_jobs
        )
    } else if status.points != status.total {
        format!(" ({} points)", status.points)
    } else {
        String::new()
    };
    let jobs = format!("{done} of {} jobs", status.total);
    let mut text = format!(
        "{:>3}% {jobs} done{points}, {} running, {} queued; succeeded {}, diverged {}, failed {}",
        percent(status.progress),
        c.running,
        c.queued,
        c.succeeded,
        c.diverged,
        c.failed,
    );
    if c.cancelled > 0 {
        text.push_str(&format!(", cancelled {}", c.cancelled));
    }
    if status.reused > 0 {
        text.push_str(&format!(", reused {}", status.reused));
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;
    use cspm_queue::StatusCounts;

    fn status(points: i64, total: i64, max_jobs: i64, counts: StatusCounts) -> SweepStatus {
        let done = (counts.succeeded + counts.diverged + counts.failed) as f64;
        let over = if counts.is_idle() { total } else { max_jobs };
        SweepStatus {
            reused: 0,
            id: 1,
            name: String::new(),
            spec: serde_json::json!({}),
            priority: 0,
            created_at: 0,
            points,
            total,
            max_jobs,
            progress: done / over as f64,
            finished: counts.is_idle(),
            counts,
        }
    }

    #[test]
    fn the_line_says_what_progress_counts() {
        let counts = StatusCounts {
            queued: 2,
            running: 2,
            succeeded: 12,
            ..Default::default()
        };
        assert_eq!(
            describe(&status(16, 16, 16, counts)),
            " 75% 12 of 16 jobs done, 2 running, 2 queued; succeeded 12, diverged 0, failed 0"
        );
        // A search: the points apart, and how far the jobs can grow.
        let search = StatusCounts {
            queued: 2,
            running: 2,
            succeeded: 6,
            ..Default::default()
        };
        assert_eq!(
            describe(&status(4, 10, 48, search)),
            " 12% 6 of 10 jobs done (4 points; % of at most 48 jobs, an upper bound), 2 running, \
             2 queued; succeeded 6, diverged 0, failed 0"
        );
        let mut reused = status(16, 16, 16, counts);
        reused.reused = 3;
        assert!(describe(&reused).ends_with("failed 0, reused 3"));
        let cancelled = StatusCounts {
            succeeded: 2,
            cancelled: 8,
            ..Default::default()
        };
        assert_eq!(
            describe(&status(10, 10, 10, cancelled)),
            " 20% 2 of 10 jobs done, 0 running, 0 queued; succeeded 2, diverged 0, failed 0, \
             cancelled 8"
        );
        assert_eq!(percent_of(" 75% 12 of 16"), 75);
        assert_eq!(percent(0.999), 99);
    }
}
