//! Progress of a render: an indicatif bar for people, or one JSON object per line on stderr for
//! programs (`--progress json`, DESIGN.md §8; the Blender add-on reads them).

use crate::args::ProgressArg;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{Value, json};
use std::io::{IsTerminal, Write};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// At most one `progress` line per this interval (the last one, at 100 %, always comes).
const JSON_INTERVAL: Duration = Duration::from_millis(100);

/// Writes one JSON object as one line on stderr, in a single write so that lines from
/// concurrent threads never interleave.
pub fn json_line(value: &Value) {
    let mut line = value.to_string();
    line.push('\n');
    let _ = std::io::stderr().lock().write_all(line.as_bytes());
}

/// The progress report of one render.
pub enum Progress {
    /// Nothing is shown.
    Silent,
    /// A terminal progress bar.
    Bar(ProgressBar),
    /// JSON lines on stderr.
    Json {
        /// When the render started.
        start: Instant,
        /// When the last line was written.
        last: Mutex<Instant>,
        /// Whether the 100 % line was written.
        finished: AtomicBool,
    },
}

impl Progress {
    /// Starts reporting a render (or a sequence of frames) of `total` samples; in JSON mode writes the `start` line.
    pub fn start(arg: ProgressArg, total: u64, fields: Value) -> Progress {
        let bar = || {
            let pb = ProgressBar::new(total);
            pb.set_style(
                ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {msg}[{wide_bar}] {percent}% ETA {eta}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            Progress::Bar(pb)
        };
        match arg {
            ProgressArg::Auto if std::io::stderr().is_terminal() => bar(),
            ProgressArg::Bar => bar(),
            ProgressArg::Json => {
                let mut v = json!({"event": "start", "total": total});
                if let (Some(obj), Value::Object(extra)) = (v.as_object_mut(), fields) {
                    obj.extend(extra);
                }
                json_line(&v);
                let now = Instant::now();
                Progress::Json {
                    start: now,
                    last: Mutex::new(now),
                    finished: AtomicBool::new(false),
                }
            }
            ProgressArg::Auto | ProgressArg::None => Progress::Silent,
        }
    }

    /// `done` of `total` samples are rendered (called from worker threads).
    pub fn update(&self, done: u64, total: u64) {
        match self {
            Progress::Silent => {}
            Progress::Bar(pb) => pb.set_position(done),
            Progress::Json {
                start,
                last,
                finished,
            } => {
                let now = Instant::now();
                let due = if done >= total {
                    !finished.swap(true, Ordering::SeqCst)
                } else {
                    // A busy lock means another thread is reporting right now: skip.
                    match last.try_lock() {
                        Ok(mut t) if now.duration_since(*t) >= JSON_INTERVAL => {
                            *t = now;
                            true
                        }
                        _ => false,
                    }
                };
                if due {
                    json_line(&json!({
                        "event": "progress",
                        "done": done,
                        "total": total,
                        "fraction": if total == 0 { 1.0 } else { done as f64 / total as f64 },
                        "elapsed": now.duration_since(*start).as_secs_f64(),
                    }));
                }
            }
        }
    }

    /// Shows `message` before the bar (a sequence's current frame); nothing in other modes.
    pub fn set_message(&self, message: String) {
        if let Progress::Bar(pb) = self {
            pb.set_message(message);
        }
    }

    /// Prints a summary line on stdout, above the bar when there is one.
    pub fn println(&self, line: &str) {
        match self {
            Progress::Bar(pb) => pb.println(line),
            _ => crate::say!("{line}"),
        }
    }

    /// The render ended: clears the bar.
    pub fn finish(&self) {
        if let Progress::Bar(pb) = self {
            pb.finish_and_clear();
        }
    }

    /// Whether lines are JSON (then the summary is a `done` line too).
    pub fn is_json(&self) -> bool {
        matches!(self, Progress::Json { .. })
    }
}
