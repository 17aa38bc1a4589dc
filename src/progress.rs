//! How long work reports how far it is: a trait the library calls and the
//! caller implements, so that the library draws no bar and depends on no
//! terminal crate.
//!
//! [`crate::experiment::train_run`] and `experiment::render::replay` count
//! episodes into a [`Progress`]; `ooi run` shows a bar when the `progress`
//! feature (on with `cli`, and in the Python wheel) gives
//! `indicatif::ProgressBar` its implementation; [`NoProgress`] counts
//! nothing.

/// Something that counts work done: episodes trained or replayed.
///
/// Shared between the runner's threads, so `Sync`; every method takes
/// `&self` (an implementation counts with atomics or a lock, as
/// `indicatif::ProgressBar` does).
pub trait Progress: Sync {
    /// The total, once known (calling it again replaces it).
    fn set_length(&self, _total: u64) {}
    /// `n` more units done.
    fn inc(&self, n: u64);
    /// The work is over (done or stopped): a bar may clear itself.
    fn finish(&self) {}
}

/// Counts nothing: for work no one watches.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn inc(&self, _n: u64) {}
}

#[cfg(feature = "progress")]
impl Progress for indicatif::ProgressBar {
    fn set_length(&self, total: u64) {
        indicatif::ProgressBar::set_length(self, total);
    }
    fn inc(&self, n: u64) {
        indicatif::ProgressBar::inc(self, n);
    }
    fn finish(&self) {
        self.finish_and_clear();
    }
}

#[cfg(all(test, feature = "progress"))]
mod tests {
    use super::Progress;

    /// The bar takes the counts given through the trait.
    #[test]
    fn a_bar_counts_through_the_trait() {
        let bar = indicatif::ProgressBar::hidden();
        let p: &dyn Progress = &bar;
        p.set_length(10);
        p.inc(3);
        p.inc(4);
        assert_eq!((bar.position(), bar.length()), (7, Some(10)));
        p.finish();
        assert!(bar.is_finished());
    }
}
