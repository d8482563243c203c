//! The pipeline's three serial threads: the reader, which reads the files
//! in order and finds repeats; the planner, which puts decoded frames back
//! in order and plans each; and the writer, which renames the workers'
//! PNGs into place in order.

use super::*;

/// The reader: one file at a time, in order, each compared with the one
/// before (a byte-identical file is a held frame: not decoded again). Waits
/// for a permit before each, so no more frames are in flight than permits.
pub(super) fn read_files(
    seq: &Sequence,
    (failure, kinds): (&Failure, &ReadKinds),
    progress: &dyn Progress,
    files: &Recycler<u8>,
    (permit_rx, ahead_rx): (Receiver<()>, Receiver<()>),
    read_tx: Sender<Fetched>,
) {
    let mut last: Option<Arc<Vec<u8>>> = None;
    // A permit for the frame in flight, a place among those read ahead of
    // the planner.
    let wait = |rx: &Receiver<()>| loop {
        match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(()) => return true,
            Err(RecvTimeoutError::Timeout) if !failure.cancelled() => continue,
            Err(_) => return false,
        }
    };
    for index in 0..seq.frames.len() {
        if !wait(&permit_rx) || !wait(&ahead_rx) {
            return;
        }
        if failure.cancelled() {
            return;
        }
        if progress.cancelled() {
            return failure.set(index, Error::Cancelled);
        }
        let path = &seq.frames[index].path;
        let mut bytes = files.take();
        if let Err(e) = std::fs::File::open(path).and_then(|mut f| f.read_to_end(&mut bytes)) {
            return failure.set(index, Error::io(path, e));
        }
        let repeat = last.as_ref().is_some_and(|l| **l == bytes);
        kinds.read(index, repeat);
        let work = if repeat {
            files.give(bytes);
            Fetched::Repeat { index }
        } else {
            let bytes = Arc::new(bytes);
            if let Some(old) = last.replace(bytes.clone()).and_then(Arc::into_inner) {
                files.give(old);
            }
            Fetched::Bytes { index, bytes }
        };
        if read_tx.send(work).is_err() {
            return;
        }
    }
}

/// What the reader found each frame to be, for the planner, which holds the
/// last decoded frame's planes for a repeat of it: 0 not read yet, 1 a
/// frame to decode, 2 a repeat of the one before.
pub(super) struct ReadKinds(Vec<AtomicU8>);

impl ReadKinds {
    /// For a run of `n` frames, none read yet.
    pub(super) fn new(n: usize) -> ReadKinds {
        ReadKinds((0..n).map(|_| AtomicU8::new(0)).collect())
    }

    pub(super) fn read(&self, index: usize, repeat: bool) {
        self.0[index].store(if repeat { 2 } else { 1 }, Ordering::Release);
    }

    /// Frame `index` was read and is not a repeat (past the end: none follows).
    pub(super) fn decoded(&self, index: usize) -> bool {
        self.0.get(index).is_none_or(|k| k.load(Ordering::Acquire) == 1)
    }
}

/// Who hears of each frame written: the progress bar and the writer's hook.
pub(super) struct Sink<'a> {
    pub(super) progress: &'a dyn Progress,
    pub(super) written: &'a WrittenFn<'a>,
}

/// The writer: puts written frames back in order, renames each into place,
/// returns its permit and reports progress; gives the frames' reports.
pub(super) fn write_frames(
    seq: &Sequence,
    (out, replaced): (&OutputPattern, &Mutex<Vec<std::fs::File>>),
    failure: &Failure,
    sink: Sink<'_>,
    permit_tx: Sender<()>,
    enc_rx: Receiver<Encoded>,
) -> Vec<FrameReport> {
    let mut pending: BTreeMap<usize, Encoded> = BTreeMap::new();
    let mut next_write = 0usize;
    let mut done = Vec::with_capacity(seq.frames.len());
    for e in enc_rx.iter() {
        pending.insert(e.index, e);
        while let Some(mut e) = pending.remove(&next_write) {
            let sf = &seq.frames[e.index];
            let path = out.path(sf.number);
            let t = Instant::now();
            let old_png = match e.png.commit() {
                Ok(old) => old,
                Err(err) => {
                    failure.set(e.index, err);
                    return done;
                }
            };
            e.report.times.write_ms += ms(t);
            sink.progress.frame_written(sf.number, &path);
            let old_state = match (sink.written)(e.index, &e.report) {
                Ok(old) => old,
                Err(err) => {
                    failure.set(e.index, err);
                    return done;
                }
            };
            if let Ok(mut r) = replaced.lock() {
                r.extend(old_png.into_iter().chain(old_state));
            }
            e.report.times.commit_ms = ms(t);
            done.push(e.report);
            next_write += 1;
            let _ = permit_tx.send(());
        }
        if failure.cancelled() {
            break;
        }
    }
    done
}

/// The planner, on the calling thread: puts decoded frames back in order
/// and plans each. A repeated frame takes the frame before's decoded planes
/// and statistics (with its own number).
pub(super) fn plan_frames(
    seq: &Sequence,
    (failure, kinds, ahead_tx): (&Failure, &ReadKinds, Sender<()>),
    planes: &Recycler<f32>,
    dec_rx: Receiver<Analysed>,
    plan_tx: Sender<Planned>,
    plan: &mut PlanFn<'_>,
) {
    let mut pending: BTreeMap<usize, Analysed> = BTreeMap::new();
    let mut next_plan = 0usize;
    let mut last: Option<(Arc<Frame>, FrameStats)> = None;
    for d in dec_rx.iter() {
        pending.insert(d.index(), d);
        while let Some(d) = pending.remove(&next_plan) {
            let (frame, stats, times) = match d {
                Analysed::Frame { frame, stats, times, .. } => (frame, *stats, times),
                Analysed::Repeat { index } => {
                    let Some((frame, prev)) = &last else {
                        let e = Error::Stage {
                            path: seq.frames[index].path.clone(),
                            frame: FrameLabel(seq.frames[index].number),
                            stage: "plan",
                            reason: "a repeated frame came before any decoded one".into(),
                        };
                        return failure.set(index, e);
                    };
                    let stats = FrameStats { number: seq.frames[index].number, ..prev.clone() };
                    (frame.clone(), stats, StageTimes { repeat: true, ..Default::default() })
                }
            };
            let t = Instant::now();
            let plan = match guarded("plan", &seq.frames[next_plan], || plan(next_plan, &stats)) {
                Ok(p) => p,
                Err(e) => return failure.set(next_plan, e),
            };
            let mut times = times;
            times.plan_ms = ms(t);
            // The frame is planned: the reader may read one more, and may
            // so have found the next frame before it is looked at here.
            let _ = ahead_tx.send(());
            // Held only for a repeat of it: when the frame after it was read
            // and is not one, its planes go back once it is rendered.
            let held = (!kinds.decoded(next_plan + 1)).then(|| (frame.clone(), stats.clone()));
            if let Some((old, _)) = std::mem::replace(&mut last, held) {
                recycle(old, planes);
            }
            if plan_tx.send(Planned { index: next_plan, frame, stats, plan, times }).is_err() {
                return;
            }
            next_plan += 1;
        }
        if failure.cancelled() {
            return;
        }
    }
}
