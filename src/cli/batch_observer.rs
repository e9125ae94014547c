//! [`BatchObserver`]: how `render` reports progress, one implementation per `--progress`
//! dialect: `bar` (indicatif on stderr, for people), `plain` (a stderr line per tenth of a
//! stage, `frame F: stage: done/total`, for regex-based farms: Deadline, Tractor, OpenCue),
//! `openjd` (`openjd_progress: N` with N the percent of the whole batch, and
//! `openjd_status: frame F: stage` on stdout, the Open Job Description / AWS Deadline Cloud
//! conventions) and `none`. Warnings always go to stderr. The renderer only knows
//! [`Observer`]; the dialects live here.

use std::io::{IsTerminal, Write};
use std::sync::Mutex;

use crate::batch::BatchObserver;
use crate::render::Observer;

/// `--progress` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProgressDialect {
    Bar,
    Plain,
    OpenJd,
    None,
}

impl ProgressDialect {
    /// `auto` is `bar` on a terminal (stderr), `plain` otherwise; `-q` means `none` unless a
    /// dialect is named.
    pub fn resolve(arg: Option<&str>, quiet: bool) -> Self {
        match arg {
            Some("bar") => ProgressDialect::Bar,
            Some("plain") => ProgressDialect::Plain,
            Some("openjd") => ProgressDialect::OpenJd,
            Some("none") => ProgressDialect::None,
            _ if quiet => ProgressDialect::None,
            _ if std::io::stderr().is_terminal() => ProgressDialect::Bar,
            _ => ProgressDialect::Plain,
        }
    }

    pub fn observer(self) -> Box<dyn BatchObserver> {
        match self {
            ProgressDialect::Bar => Box::new(BarProgress::default()),
            ProgressDialect::Plain => Box::new(PlainProgress::default()),
            ProgressDialect::OpenJd => Box::new(OpenJdProgress::default()),
            ProgressDialect::None => Box::new(NoProgress),
        }
    }
}

fn warn(message: &str) {
    err!("pyrolight: warning: {message}");
}

fn frame_prefix(frame: Option<i64>) -> String {
    frame.map(|f| format!("frame {f}: ")).unwrap_or_default()
}

/// No progress; warnings only.
struct NoProgress;

impl Observer for NoProgress {
    fn progress(&self, _: &str, _: usize, _: usize) {}
    fn warning(&self, message: &str) {
        warn(message)
    }
}

impl BatchObserver for NoProgress {
    fn begin_frame(&self, _: usize, _: usize, _: Option<i64>) {}
    fn end_frame(&self, _: &str) {}
}

/// A bar per stage on stderr.
#[derive(Default)]
struct BarProgress {
    /// The stage shown, its bar and the frame.
    state: Mutex<(String, Option<indicatif::ProgressBar>, Option<i64>)>,
}

impl Observer for BarProgress {
    fn progress(&self, stage: &str, done: usize, total: usize) {
        let mut s = self.state.lock().unwrap();
        if s.0 != stage {
            if let Some(old) = s.1.take() {
                old.finish_and_clear();
            }
            let pb = indicatif::ProgressBar::new(total as u64);
            pb.set_style(
                indicatif::ProgressStyle::with_template("{msg:>20} [{bar:40}] {pos}/{len} {eta}")
                    .unwrap()
                    .progress_chars("=> "),
            );
            pb.set_message(format!("{}{stage}", frame_prefix(s.2)));
            s.1 = Some(pb);
            s.0 = stage.to_string();
        }
        if let Some(pb) = s.1.as_ref() {
            pb.set_position(done as u64);
        }
    }

    fn warning(&self, message: &str) {
        match self.state.lock().unwrap().1.as_ref() {
            Some(pb) => pb.println(format!("pyrolight: warning: {message}")),
            None => warn(message),
        }
    }
}

impl BatchObserver for BarProgress {
    fn begin_frame(&self, _: usize, _: usize, frame: Option<i64>) {
        self.state.lock().unwrap().2 = frame;
    }

    fn end_frame(&self, _: &str) {
        let mut s = self.state.lock().unwrap();
        if let Some(b) = s.1.take() {
            b.finish_and_clear();
        }
        s.0.clear();
    }
}

/// `frame F: stage: done/total` on stderr, at most one line per tenth of a stage.
#[derive(Default)]
struct PlainProgress {
    /// The stage, the last tenth printed, the frame.
    state: Mutex<(String, usize, Option<i64>)>,
}

impl Observer for PlainProgress {
    fn progress(&self, stage: &str, done: usize, total: usize) {
        let mut s = self.state.lock().unwrap();
        let tenth = done * 10 / total.max(1);
        if s.0 != stage || tenth > s.1 {
            err!("{}{stage}: {done}/{total}", frame_prefix(s.2));
            s.0 = stage.to_string();
            s.1 = tenth;
        }
    }

    fn warning(&self, message: &str) {
        warn(message)
    }
}

impl BatchObserver for PlainProgress {
    fn begin_frame(&self, _: usize, _: usize, frame: Option<i64>) {
        *self.state.lock().unwrap() = (String::new(), 0, frame);
    }

    fn end_frame(&self, _: &str) {}
}

/// Where each stage sits in a frame's progress (fractions of the frame; the rest of the work,
/// loading and lights, is too quick to report).
fn stage_span(stage: &str) -> (f64, f64) {
    match stage {
        "shadows" => (0.0, 0.2),
        "illumination" => (0.2, 0.6),
        "render" => (0.6, 1.0),
        _ => (0.0, 0.0),
    }
}

#[derive(Default)]
struct OpenJdState {
    index: usize,
    count: usize,
    frame: Option<i64>,
    stage: String,
    /// The last percent printed (+1), so that progress never goes back or repeats.
    printed: Option<u32>,
}

impl OpenJdState {
    fn report(&mut self, frame_fraction: f64) {
        let whole = (self.index as f64 + frame_fraction.clamp(0.0, 1.0)) / self.count.max(1) as f64;
        let percent = ((whole * 100.0).floor() as u32).min(100);
        if self.printed.is_none_or(|p| percent > p) {
            let mut out = std::io::stdout().lock();
            let _ = writeln!(out, "openjd_progress: {percent}");
            let _ = out.flush();
            self.printed = Some(percent);
        }
    }

    fn status(&self, what: &str) {
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "openjd_status: {}{what}", frame_prefix(self.frame));
        let _ = out.flush();
    }
}

/// Open Job Description's stdout protocol.
#[derive(Default)]
struct OpenJdProgress {
    state: Mutex<OpenJdState>,
}

impl Observer for OpenJdProgress {
    fn progress(&self, stage: &str, done: usize, total: usize) {
        let mut s = self.state.lock().unwrap();
        if s.stage != stage {
            s.status(stage);
            s.stage = stage.to_string();
        }
        let (a, b) = stage_span(stage);
        s.report(a + (b - a) * done as f64 / total.max(1) as f64);
    }

    fn warning(&self, message: &str) {
        warn(message)
    }
}

impl BatchObserver for OpenJdProgress {
    fn begin_frame(&self, index: usize, count: usize, frame: Option<i64>) {
        let mut s = self.state.lock().unwrap();
        s.index = index;
        s.count = count;
        s.frame = frame;
        s.stage.clear();
        s.status("start");
        s.report(0.0);
    }

    fn end_frame(&self, outcome: &str) {
        let mut s = self.state.lock().unwrap();
        s.status(outcome);
        s.report(1.0);
    }
}
