//! A stage's panic as an error naming its frame, and (in test builds only)
//! faults injected on purpose, so the tests can prove every failure ends
//! the run cleanly.

use crate::error::{Error, Result};
use crate::input::SequenceFrame;

/// Runs `f` (stage `stage` of the frame `sf`), turning a panic into an
/// error naming the frame: a panicking thread would otherwise leave its
/// frame's permit unreturned and the run waiting.
pub(super) fn guarded<T>(
    stage: &'static str,
    sf: &SequenceFrame,
    f: impl FnOnce() -> Result<T>,
) -> Result<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        fault(stage, sf)?;
        f()
    })) {
        Ok(r) => r,
        Err(panic) => {
            let reason = crate::error::panic_message(&*panic, "panicked");
            Err(Error::Stage {
                path: sf.path.clone(),
                frame: crate::error::FrameLabel(sf.number),
                stage,
                reason,
            })
        }
    }
}

/// Test builds only: `EYETONE_FAULT=STAGE:N[:error|:sleep]` makes stage
/// `STAGE` of frame number `N` panic (or fail, or take two seconds), so the
/// tests can prove every failure ends the run (tests/faults.rs) and hold a
/// run mid-way (tests/lock.rs). Release builds compile it out.
#[cfg(debug_assertions)]
pub(super) fn fault(stage: &'static str, sf: &SequenceFrame) -> Result<()> {
    let Ok(spec) = std::env::var("EYETONE_FAULT") else { return Ok(()) };
    let mut it = spec.split(':');
    let (want, n, how) = (it.next(), it.next().and_then(|v| v.parse::<i64>().ok()), it.next());
    if want == Some(stage) && n == sf.number.or(Some(0)) {
        if how == Some("sleep") {
            std::thread::sleep(std::time::Duration::from_secs(2));
            return Ok(());
        }
        if how == Some("error") {
            return Err(Error::Stage {
                path: sf.path.clone(),
                frame: crate::error::FrameLabel(sf.number),
                stage,
                reason: "injected fault".into(),
            });
        }
        panic!("injected panic in {stage}");
    }
    Ok(())
}

#[cfg(not(debug_assertions))]
#[inline(always)]
pub(super) fn fault(_stage: &'static str, _sf: &SequenceFrame) -> Result<()> {
    Ok(())
}
