//! Progress of long runs, as a callback that the caller renders: the command line draws
//! a bar on a terminal, a game tool may log the events or ignore them. The library
//! never prints.
//!
//! A run reports phases (`Begin`), steps within the current phase (`Advance`) and the
//! end of a phase (`End`, also when a search stops early at its first success). `Begin`
//! and `End` come from the thread that runs the command; `Advance` may also come from
//! the worker threads of a parallel step (the callback is `Sync`), between the two.

/// One progress event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Event<'a> {
    /// A phase of at most `total` steps begins; `phase` names what a step is
    /// (`"candidates"`, `"bricks"`, `"probes"`).
    Begin {
        /// What a step of this phase is.
        phase: &'a str,
        /// The number of steps (an upper bound for a search that can stop early).
        total: u64,
    },
    /// `n` more steps of the current phase are done; `item` names the last one (a
    /// candidate such as `"ad-rbf bc6h default"`), or is empty.
    Advance {
        /// Steps done since the last event.
        n: u64,
        /// What the last step was, or `""`.
        item: &'a str,
    },
    /// The current phase ended.
    End,
}

/// A progress callback (see [`Event`]).
pub type Progress<'a> = &'a (dyn Fn(Event<'_>) + Sync);

/// The callback that ignores every event.
pub fn silent(_: Event<'_>) {}

/// A phase reported to `progress`: `Begin` on creation, `Advance` per [`Phase::step`],
/// `End` when dropped (so an early return or an error still ends it).
pub(crate) struct Phase<'a> {
    progress: Progress<'a>,
}

impl<'a> Phase<'a> {
    /// Begins a phase of `total` steps of `what`.
    pub(crate) fn begin(progress: Progress<'a>, what: &str, total: usize) -> Phase<'a> {
        progress(Event::Begin {
            phase: what,
            total: total as u64,
        });
        Phase { progress }
    }

    /// `n` more steps done, the last named `item`.
    pub(crate) fn step(&self, n: usize, item: &str) {
        (self.progress)(Event::Advance { n: n as u64, item });
    }
}

impl Drop for Phase<'_> {
    fn drop(&mut self) {
        (self.progress)(Event::End);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    /// A phase ends when it goes out of scope, also on an early return.
    #[test]
    fn phase_reports_begin_steps_and_end_in_order() {
        let log = Mutex::new(Vec::new());
        let rec = |e: Event<'_>| log.lock().unwrap().push(format!("{e:?}"));
        let early = |stop: bool| -> Option<()> {
            let p = Phase::begin(&rec, "candidates", 3);
            p.step(1, "a");
            if stop {
                return None;
            }
            p.step(2, "b");
            Some(())
        };
        assert_eq!(early(true), None);
        assert_eq!(early(false), Some(()));
        let log = log.into_inner().unwrap();
        assert_eq!(
            log,
            [
                "Begin { phase: \"candidates\", total: 3 }",
                "Advance { n: 1, item: \"a\" }",
                "End",
                "Begin { phase: \"candidates\", total: 3 }",
                "Advance { n: 1, item: \"a\" }",
                "Advance { n: 2, item: \"b\" }",
                "End",
            ]
        );
    }
}
