//! The thread engine under `map` and the farm's `render`: a reader, one
//! pool of workers for decoding and rendering, the planner on the calling
//! thread and an in-order writer, joined by bounded channels, with a fixed
//! pool of permits (one per frame in flight) and a smaller one for the
//! frames read ahead of the planner (one a worker), which keep memory flat.

use super::fault::{fault, guarded};
use super::Progress;
use crate::buffers::Recycler;
use crate::config::Config;
use crate::config::EffectMode;
use crate::error::{Error, FrameLabel, Result, SequenceError};
use crate::input::sequence::OutputPattern;
use crate::input::{decode_frame_streamed, Frame, ReadOptions, RunMemory, Sequence, SequenceFrame};
use crate::output::{encode_codes_into, EncodeOptions, Temporary};
use crate::plan::FramePlan;
use crate::render::{render_codes_into, CodesTarget, Rows};
use crate::report::{absolute, FrameColour, FrameReport, StageTimes};
use crate::stats::{Analyser, FrameStats};
use crossbeam_channel::{bounded, Receiver, RecvTimeoutError, Sender};
use std::collections::BTreeMap;
use std::io::Read as _;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

mod serial;
use serial::{plan_frames, read_files, write_frames, ReadKinds, Sink};

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// A frame file read by the reader: to decode, or byte-identical to the
/// file before it (a held frame), whose decode and statistics are reused.
enum Fetched {
    Bytes { index: usize, bytes: Arc<Vec<u8>> },
    Repeat { index: usize },
}

enum Analysed {
    Frame { index: usize, frame: Arc<Frame>, stats: Box<FrameStats>, times: StageTimes },
    Repeat { index: usize },
}

impl Analysed {
    fn index(&self) -> usize {
        match self {
            Analysed::Frame { index, .. } | Analysed::Repeat { index } => *index,
        }
    }
}

struct Planned {
    index: usize,
    frame: Arc<Frame>,
    stats: FrameStats,
    plan: FramePlan,
    times: StageTimes,
}

struct Encoded {
    index: usize,
    /// The PNG, written beside its place by the worker; the writer renames
    /// it in order (removed if the run stops first).
    png: Temporary,
    report: FrameReport,
}

/// Decodes a frame's `bytes` into planes from `planes`, checks it has the
/// sequence's size, and takes its statistics row by row as it is calibrated,
/// so its luminance plane never exists (only the statistics read it;
/// rendering takes luminance from the planes it has blurred and veiled).
/// The times are decode (with the per-row statistics) and the rest of the analysis.
fn decode_and_analyse(
    bytes: &[u8],
    f: &SequenceFrame,
    read: &ReadOptions,
    analyser: Option<&Analyser>,
    (w, h): (usize, usize),
    planes: &Recycler<f32>,
) -> Result<(Frame, FrameStats, StageTimes)> {
    let t = Instant::now();
    let mut rows = analyser.map(Analyser::rows);
    let frame = decode_frame_streamed(bytes, &f.path, f.number, read, planes, &mut |y, l, rgb| {
        if let Some(r) = rows.as_mut() {
            r.row(y, l, Some(rgb))
        }
    })?;
    if (frame.width, frame.height) != (w, h) {
        return Err(Error::decode(
            &f.path,
            f.number,
            format!("frame is {} x {} but the sequence is {w} x {h}", frame.width, frame.height),
        ));
    }
    let decode_ms = ms(t);
    let t = Instant::now();
    let stats = match rows {
        Some(rows) => {
            fault("statistics", f)?;
            rows.finish(&frame)
        }
        None => FrameStats::unmeasured(&frame),
    };
    Ok((frame, stats, StageTimes { decode_ms, analyse_ms: ms(t), ..Default::default() }))
}

/// What a pipeline worker needs for both of its jobs: the run's settings,
/// where failures go, and the recycled buffers it takes and gives back.
struct Worker<'a> {
    seq: &'a Sequence,
    out: &'a OutputPattern,
    /// The run's read options, checked against what this run holds.
    read: ReadOptions,
    encode: EncodeOptions,
    size: (usize, usize),
    rows: Rows,
    analyser: Option<&'a Analyser>,
    failure: &'a Failure,
    pools: &'a Pools,
}

/// The buffers frames borrow and give back once written (crate::buffers).
struct Pools {
    /// Three planes per frame in flight (the luminance plane is never made:
    /// the statistics take it row by row), plus the planner's held frame.
    planes: Recycler<f32>,
    /// One file per frame in flight, and the reader's last.
    files: Recycler<u8>,
    /// Quantised codes, one per frame in flight.
    codes: Recycler<u8>,
    /// Encoded PNGs, one per frame in flight.
    pngs: Recycler<u8>,
    /// The acuity pyramid: three planes a level, up to a dozen levels, per worker.
    pyramid: Recycler<f32>,
    /// Files the writer's renames replaced, still open: closed by the
    /// workers, so that freeing their blocks is not the writer's serial work
    /// ([`Temporary::commit`]).
    replaced: Mutex<Vec<std::fs::File>>,
}

impl Pools {
    fn new(in_flight: usize, threads: usize) -> Pools {
        Pools {
            planes: Recycler::new(3 * in_flight + 3),
            files: Recycler::new(in_flight + 2),
            codes: Recycler::new(in_flight),
            pngs: Recycler::new(in_flight),
            pyramid: Recycler::new(36 * threads),
            replaced: Mutex::new(Vec::new()),
        }
    }
}

impl Worker<'_> {
    /// Decodes and analyses one read file and sends it on to the planner (a
    /// repeat goes on as it is); false when the run is over for this worker
    /// (a failure, or nobody listening).
    fn decode(&self, work: Fetched, dec_tx: &crossbeam_channel::Sender<Analysed>) -> bool {
        let (index, bytes) = match work {
            Fetched::Repeat { index } => return dec_tx.send(Analysed::Repeat { index }).is_ok(),
            Fetched::Bytes { index, bytes } => (index, bytes),
        };
        let sf = &self.seq.frames[index];
        let decoded = guarded("decode", sf, || {
            decode_and_analyse(&bytes, sf, &self.read, self.analyser, self.size, &self.pools.planes)
        });
        if let Some(b) = Arc::into_inner(bytes) {
            self.pools.files.give(b);
        }
        match decoded {
            Ok((frame, stats, times)) => {
                let d = Analysed::Frame { index, frame: Arc::new(frame), stats: Box::new(stats), times };
                dec_tx.send(d).is_ok()
            }
            Err(e) => {
                self.failure.set(index, e);
                false
            }
        }
    }

    /// Renders, quantises and encodes one planned frame and sends it to the
    /// writer; false when the run is over for this worker.
    fn render(&self, p: Planned, enc_tx: &crossbeam_channel::Sender<Encoded>) -> bool {
        let (index, sf) = (p.index, &self.seq.frames[p.index]);
        match guarded("render", sf, || Ok(self.render_frame(p, enc_tx))) {
            Ok(go_on) => go_on,
            Err(e) => {
                self.failure.set(index, e);
                false
            }
        }
    }

    fn render_frame(&self, p: Planned, enc_tx: &crossbeam_channel::Sender<Encoded>) -> bool {
        let replaced = self.pools.replaced.lock().map(|mut r| std::mem::take(&mut *r)).unwrap_or_default();
        drop(replaced);
        let (size, encode) = (self.size, self.encode);
        let mut times = p.times;
        let t = Instant::now();
        let data = self.pools.codes.take_overwritten(size.0 * size.1 * 3 * encode.bit_depth.bytes(), 0);
        let target = CodesTarget::reusing(encode.bit_depth, data, &self.pools.pyramid, self.rows);
        let codes = render_codes_into(&p.frame, &p.plan, target);
        times.render_ms = ms(t);
        let (file_nits_per_unit, alpha_ignored) = (p.frame.file_nits_per_unit, p.frame.alpha_ignored);
        let colour = FrameColour::new(&p.frame.colour, codes.gamut_mapped_px, codes.width * codes.height);
        recycle(p.frame, &self.pools.planes);
        let t = Instant::now();
        let sf = &self.seq.frames[p.index];
        let path = self.out.path(sf.number);
        let encoded = match guarded("encode", sf, || {
            Ok(encode_codes_into(&codes, encode.compression, self.pools.pngs.take()))
        }) {
            Ok(e) => e,
            Err(e) => {
                self.failure.set(p.index, e);
                return false;
            }
        };
        self.pools.codes.give(codes.data);
        match encoded {
            Ok(bytes) => {
                times.encode_ms = ms(t);
                // Written here, side by side with the other workers: only
                // the renames are the writer's, in order.
                let t = Instant::now();
                let png = guarded("write", sf, || Temporary::write(&path, &bytes, sf.number));
                self.pools.pngs.give(bytes);
                let png = match png {
                    Ok(png) => png,
                    Err(e) => {
                        self.failure.set(p.index, e);
                        return false;
                    }
                };
                times.write_ms = ms(t);
                let mut report =
                    FrameReport::new(&p.stats, &p.plan, &absolute(&sf.path), &absolute(&path), times);
                report.file_nits_per_unit = file_nits_per_unit;
                report.alpha_ignored = alpha_ignored;
                report.colour = Some(colour);
                enc_tx.send(Encoded { index: p.index, png, report }).is_ok()
            }
            Err(reason) => {
                let frame = crate::error::FrameLabel(sf.number);
                self.failure.set(p.index, Error::Png { path, frame, reason });
                false
            }
        }
    }
}

/// Keeps the error of the earliest frame and tells every stage to stop.
struct Failure {
    cancel: AtomicBool,
    first: Mutex<Option<(usize, Error)>>,
}

impl Failure {
    fn set(&self, index: usize, e: Error) {
        self.cancel.store(true, Ordering::SeqCst);
        let mut g = self.first.lock().unwrap_or_else(|p| p.into_inner());
        if g.as_ref().is_none_or(|(i, _)| index < *i) {
            *g = Some((index, e));
        }
    }
    fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::SeqCst)
    }
}

/// What a run of [`stream`] over `frames` frames on `threads` workers
/// (default: one per core) holds at once, for its memory limit.
pub fn run_memory(
    frames: usize,
    threads: Option<usize>,
    config: &Config,
    encode: &EncodeOptions,
) -> RunMemory {
    let threads = threads.unwrap_or_else(rayon::current_num_threads).max(1);
    RunMemory {
        // One frame in flight per worker would leave no slack for a slow
        // frame; `threads + 2` keeps every worker busy with less peak
        // memory than more (docs/bench.md).
        frames_in_flight: (threads + 2).min(frames.max(1)),
        threads,
        code_bytes: encode.bit_depth.bytes() as u8,
        acuity: config.effects.acuity != EffectMode::Off,
    }
}

/// Statistics of `frames` (decoded in parallel and dropped).
pub fn analyse_frames(
    frames: &[SequenceFrame],
    config: &Config,
    analyser: &Analyser,
) -> Result<Vec<FrameStats>> {
    use rayon::prelude::*;
    let threads = rayon::current_num_threads();
    let planes = Recycler::new(3 * threads);
    let run = RunMemory { frames_in_flight: threads, threads, code_bytes: 0, acuity: false };
    let read = &config.read.for_run(run);
    frames
        .par_iter()
        .map(|f| {
            let bytes = std::fs::read(&f.path).map_err(|e| Error::io(&f.path, e))?;
            let size = (analyser.view.width, analyser.view.height);
            let (frame, stats, _) = decode_and_analyse(&bytes, f, read, Some(analyser), size, &planes)?;
            for plane in frame.rgb {
                planes.give(plane);
            }
            Ok(stats)
        })
        .collect()
}

/// A plan step: frame index and statistics in, plan out (in frame order).
pub type PlanFn<'a> = dyn FnMut(usize, &FrameStats) -> Result<FramePlan> + Send + 'a;

/// The writer's hook: streamed frame `i` and its report, once its PNG is on
/// disk (in frame order); gives the file its own writing replaced, if any,
/// still open, for the workers to close (its blocks are freed then).
pub type WrittenFn<'a> = dyn Fn(usize, &FrameReport) -> Result<Option<std::fs::File>> + Sync + 'a;

/// Returns a frame's planes to `pool` when the last holder lets go (the
/// planner keeps the last frame for a held frame that may follow);
/// `Arc::into_inner` hands the frame to exactly one of two holders dropping
/// at once.
fn recycle(frame: Arc<Frame>, pool: &Recycler<f32>) {
    for plane in Arc::into_inner(frame).into_iter().flat_map(|f| f.rgb) {
        pool.give(plane);
    }
}

/// Streams `seq` through decode → statistics → `plan` → render → encode →
/// in-order writing, and returns the per-frame reports. Without an
/// `analyser` frames are decoded and not analysed: `plan` then gets each
/// frame's identity and content hash only ([`FrameStats::unmeasured`]), as
/// the farm's `render` needs, whose plans were made elsewhere.
/// `written(i, report)` is called after streamed frame `i` is on disk (in
/// order); its error stops the run.
#[allow(clippy::too_many_arguments)]
pub fn stream(
    seq: &Sequence,
    out: &OutputPattern,
    config: &Config,
    encode: EncodeOptions,
    threads: Option<usize>,
    (analyser, size): (Option<&Analyser>, (usize, usize)),
    plan: &mut PlanFn<'_>,
    progress: &dyn Progress,
    written: &WrittenFn<'_>,
) -> Result<Vec<FrameReport>> {
    let n = seq.frames.len();
    let memory = run_memory(n, threads, config, &encode);
    let (threads, in_flight) = (memory.threads, memory.frames_in_flight);
    // With a worker per core the frames are the parallelism; with fewer
    // (`--threads` below the core count) each frame's rows are shared out.
    let rows = if threads >= rayon::current_num_threads() { Rows::Sequential } else { Rows::Parallel };
    progress.begin(n);

    let failure = Failure { cancel: AtomicBool::new(false), first: Mutex::new(None) };
    let (permit_tx, permit_rx) = bounded::<()>(in_flight);
    for _ in 0..in_flight {
        let _ = permit_tx.send(());
    }
    // Frames read but not yet planned: one a worker. More let the workers
    // decode past a slow frame, each holding its planes while it waits.
    let ahead = threads.min(in_flight);
    let (ahead_tx, ahead_rx) = bounded::<()>(ahead);
    for _ in 0..ahead {
        let _ = ahead_tx.send(());
    }
    let (read_tx, read_rx) = bounded::<Fetched>(in_flight);
    let (dec_tx, dec_rx) = bounded::<Analysed>(in_flight);
    let (plan_tx, plan_rx) = bounded::<Planned>(in_flight);
    let (enc_tx, enc_rx) = bounded::<Encoded>(in_flight);
    let pools = Pools::new(in_flight, threads);
    let kinds = ReadKinds::new(n);
    let read = config.read.for_run(memory);
    let worker = Worker { seq, out, read, encode, size, rows, analyser, failure: &failure, pools: &pools };
    let mut reports: Vec<FrameReport> = Vec::new();
    std::thread::scope(|scope| {
        let (worker, failure, pools) = (&worker, &failure, &pools);
        let kinds = &kinds;
        scope.spawn(move || {
            read_files(seq, (failure, kinds), progress, &pools.files, (permit_rx, ahead_rx), read_tx)
        });
        for _ in 0..threads {
            let (read_rx, plan_rx) = (read_rx.clone(), plan_rx.clone());
            let (dec_tx, enc_tx) = (dec_tx.clone(), enc_tx.clone());
            scope.spawn(move || work(worker, read_rx, plan_rx, dec_tx, enc_tx));
        }
        drop((dec_tx, read_rx, plan_rx, enc_tx));
        let writer = scope.spawn(move || {
            let sink = Sink { progress, written };
            write_frames(seq, (out, &pools.replaced), failure, sink, permit_tx, enc_rx)
        });
        plan_frames(seq, (failure, kinds, ahead_tx), &pools.planes, dec_rx, plan_tx, plan);
        reports = writer.join().unwrap_or_default();
    });

    if let Some((_, e)) = failure.first.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e);
    }
    if reports.len() != n {
        return Err(SequenceError::Incomplete { written: reports.len(), total: n }.into());
    }
    Ok(reports)
}

/// A worker: takes the next job, a planned frame to render and encode
/// before a read file to decode and analyse (the later stage first, as it
/// frees a frame soonest). One pool of workers rather than a pool per
/// stage: two pools put twice as many busy threads as cores, and their time
/// slicing evicted each other's working set (docs/bench.md).
fn work(
    worker: &Worker<'_>,
    read_rx: Receiver<Fetched>,
    plan_rx: Receiver<Planned>,
    dec_tx: Sender<Analysed>,
    enc_tx: Sender<Encoded>,
) {
    // Dropped once there is nothing left to decode, so that the planner
    // sees the end of the decoded frames.
    let mut dec_tx = Some(dec_tx);
    let render = |p: Planned| worker.render(p, &enc_tx);
    loop {
        if worker.failure.cancelled() {
            break;
        }
        let go_on = match plan_rx.try_recv() {
            Ok(p) => render(p),
            Err(_) if dec_tx.is_none() => plan_rx.recv().is_ok_and(render),
            Err(_) => crossbeam_channel::select! {
                recv(plan_rx) -> p => p.is_ok_and(render),
                recv(read_rx) -> r => match (r, &dec_tx) {
                    (Ok(work), Some(tx)) => worker.decode(work, tx),
                    _ => {
                        dec_tx = None;
                        true
                    }
                },
            },
        };
        if !go_on {
            break;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::{probe_frame, Sequence};
    use crate::plan::Planner;
    use std::sync::atomic::AtomicUsize;

    /// Counts the frames the reader is about to read (it asks before each).
    struct Reads(AtomicUsize);

    impl Progress for Reads {
        fn cancelled(&self) -> bool {
            self.0.fetch_add(1, Ordering::SeqCst);
            false
        }
    }

    #[test]
    fn the_reader_stays_a_frame_a_worker_ahead_of_the_planner() {
        let input = concat!(env!("CARGO_MANIFEST_DIR"), "/sequences/noisy-static/frame.%04d.exr");
        let seq = Sequence::discover(input, None, false).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let out =
            OutputPattern::parse(&dir.path().join("f.%04d.png").to_string_lossy(), seq.frames.len()).unwrap();
        let config = Config::default();
        let first = probe_frame(&seq.frames[0].path, seq.frames[0].number, &config.read).unwrap();
        let analyser = Analyser::new(first.width, first.height, config.fov_deg);
        let mut planner = Planner::new(&config, analyser.view.clone());
        let (reads, before_first_plan) = (Reads(AtomicUsize::new(0)), AtomicUsize::new(0));
        let threads = 2;
        let mut plan = |i: usize, stats: &FrameStats| {
            if i == 0 {
                // Time for the reader to read all it may before a frame is planned.
                std::thread::sleep(Duration::from_millis(300));
                before_first_plan.store(reads.0.load(Ordering::SeqCst), Ordering::SeqCst);
            }
            Ok(planner.plan(stats, 1.0 / 24.0))
        };
        let size = (first.width, first.height);
        let encode = EncodeOptions::default();
        let reports = stream(
            &seq,
            &out,
            &config,
            encode,
            Some(threads),
            (Some(&analyser), size),
            &mut plan,
            &reads,
            &|_, _| Ok(None),
        )
        .unwrap();
        assert_eq!(reports.len(), seq.frames.len());
        // Four frames may be in flight (two more than the workers), but only
        // one a worker read before the planner has taken the first.
        let read = before_first_plan.load(Ordering::SeqCst);
        assert!(read >= 1 && read <= threads, "{read} frames read before the first was planned");
    }
}
