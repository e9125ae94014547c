//! [`Observer`]: what a render tells its caller while it works — progress per stage and
//! warnings — and [`Silent`], which ignores both. The renderer knows only this trait; the
//! progress dialects (bar, plain, Open Job Description) live in the CLI.

/// What a render tells its caller while it works: progress per stage and warnings (a grid
/// missing, a setting clamped, a long estimate). A closure `Fn(stage, done, total)` is an
/// observer that ignores warnings.
pub trait Observer: Sync {
    fn progress(&self, stage: &str, done: usize, total: usize);
    fn warning(&self, message: &str) {
        let _ = message;
    }
}

impl<F: Fn(&str, usize, usize) + Sync> Observer for F {
    fn progress(&self, stage: &str, done: usize, total: usize) {
        self(stage, done, total)
    }
}

pub type Progress<'p> = &'p dyn Observer;

/// An observer that ignores everything (tests, benchmarks).
pub struct Silent;

impl Observer for Silent {
    fn progress(&self, _: &str, _: usize, _: usize) {}
}
