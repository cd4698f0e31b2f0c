//! Renders on a background Rust thread: the handle polls, cancels and waits without the GIL,
//! and no Python object ever reaches the render threads.

use crate::errors::{RenderError, guarded, internal_error, run_caught};
use crate::image::RenderResult;
use crate::scene::Scene;
use covray_core::film::{Film, Layer};
use covray_core::film_io::Part;
use covray_core::render::{Progress, RenderOptions, RenderStats, render as core_render, render_into};
use pyo3::exceptions::{PyTimeoutError, PyValueError};
use pyo3::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::sync::{Arc, Mutex, OnceLock, PoisonError};
use std::time::{Duration, Instant};

/// How often a waiting caller wakes to check signals (Ctrl-C) and report progress.
const TICK: Duration = Duration::from_millis(100);

/// What the render threads and the Python handle share.
#[derive(Default)]
struct Shared {
    /// Fraction done, as f64 bits (non-negative floats order like their bits).
    fraction: AtomicU64,
    cancel: AtomicBool,
    finished: AtomicBool,
}

impl Shared {
    fn fraction(&self) -> f64 {
        f64::from_bits(self.fraction.load(Ordering::Relaxed))
    }
}

impl Progress for Shared {
    fn update(&self, fraction: f64) {
        self.fraction.fetch_max(fraction.clamp(0.0, 1.0).to_bits(), Ordering::Relaxed);
    }
    fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

/// A developed film, or why there is none.
enum Outcome {
    Done { width: u32, height: u32, layers: Vec<Layer>, stats: RenderStats, part: Option<Box<Part>> },
    Failed(String),
    Panicked(String),
}

type Job = Box<dyn FnOnce(&Shared) -> Outcome + Send>;

/// A render running on a background thread. `poll()` and `cancel()` return at once; `wait()`
/// blocks (without the GIL) until the result is ready. Dropping a running session cancels it.
#[pyclass(module = "covray", name = "RenderSession", frozen)]
pub struct RenderSession {
    shared: Arc<Shared>,
    /// Taken, under the lock and without the GIL, by whichever `wait` receives the outcome.
    outcome: Mutex<Option<Receiver<Outcome>>>,
    result: OnceLock<PyResult<Py<RenderResult>>>,
}

impl RenderSession {
    fn spawn(job: Job) -> PyResult<RenderSession> {
        let shared = Arc::new(Shared::default());
        let (tx, rx) = channel();
        let worker = Arc::clone(&shared);
        std::thread::Builder::new()
            .name("covray-render".into())
            .spawn(move || {
                let outcome = run_caught(|| job(&worker)).unwrap_or_else(Outcome::Panicked);
                worker.finished.store(true, Ordering::Release);
                // The receiver is gone only if the session was dropped: nobody wants the result.
                let _ = tx.send(outcome);
            })
            .map_err(|e| RenderError::new_err(format!("cannot start the render thread: {e}")))?;
        Ok(RenderSession { shared, outcome: Mutex::new(Some(rx)), result: OnceLock::new() })
    }

    fn start(
        scene: &Scene,
        spp: Option<u32>,
        threads: usize,
        seed: Option<u64>,
        samples: Option<(u32, u32)>,
    ) -> PyResult<RenderSession> {
        if spp == Some(0) {
            return Err(PyValueError::new_err("spp must be at least 1"));
        }
        let scene = Arc::clone(&scene.inner);
        let opts = RenderOptions { spp, threads, seed };
        let Some((first, count)) = samples else {
            return RenderSession::spawn(Box::new(move |progress: &Shared| {
                match core_render(&scene, &opts, progress) {
                    Ok((film, stats)) => Outcome::Done {
                        width: film.width,
                        height: film.height,
                        layers: film.develop(),
                        stats,
                        part: None,
                    },
                    Err(e) => Outcome::Failed(e.to_string()),
                }
            }));
        };
        // A sample range of the frame: indices [first, first + count) of the same sampler, the
        // sums kept so that the ranges rendered elsewhere merge exactly (film_io::Part).
        let total = spp.unwrap_or(scene.sampler.spp);
        if count == 0 || first.checked_add(count).is_none_or(|end| end > total) {
            return Err(PyValueError::new_err(format!(
                "samples=({first}, {count}): the range must hold at least one sample and end within \
                 the frame's spp ({total})"
            )));
        }
        let seed = seed.unwrap_or(scene.sampler.seed);
        let opts = RenderOptions { spp: Some(total), threads, seed: Some(seed) };
        RenderSession::spawn(Box::new(move |progress: &Shared| {
            let mut film = Film::new(scene.film.width, scene.film.height);
            match render_into(&scene, &mut film, first, count, &opts, progress) {
                // A cancelled range holds only some of its tiles: it is no part of the frame.
                Ok(stats) => Outcome::Done {
                    width: film.width,
                    height: film.height,
                    layers: film.develop(),
                    stats: stats.clone(),
                    part: (!stats.cancelled).then(|| {
                        Box::new(Part { film, stats, spp: total, seed, ranges: vec![(first, count)] })
                    }),
                },
                Err(e) => Outcome::Failed(e.to_string()),
            }
        }))
    }

    /// Waits for the outcome in `TICK` slices (GIL released), reporting progress and
    /// honouring Ctrl-C between slices. An error from `progress` or a signal cancels the render,
    /// waits for it to stop and is raised.
    fn wait_impl(
        &self,
        py: Python<'_>,
        timeout: Option<f64>,
        progress: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Py<RenderResult>> {
        let deadline = match timeout {
            Some(t) if !(t >= 0.0) || !t.is_finite() => {
                return Err(PyValueError::new_err("timeout must be a finite number >= 0"));
            }
            Some(t) => Some(Instant::now() + Duration::from_secs_f64(t)),
            None => None,
        };
        loop {
            if let Some(r) = self.result.get() {
                let r = r.as_ref().map(|x| x.clone_ref(py)).map_err(|e| e.clone_ref(py));
                if let (Some(cb), Ok(res)) = (progress, &r)
                    && !res.get().stats.cancelled
                {
                    cb.call1((1.0,))?;
                }
                return r;
            }
            let now = Instant::now();
            let slice = deadline.map_or(TICK, |d| d.saturating_duration_since(now).min(TICK));
            if let Some(outcome) = py.detach(|| self.receive(slice)) {
                let converted = convert(py, outcome);
                let _ = self.result.set(converted);
                continue;
            }
            let interrupted = py.check_signals().and_then(|()| match progress {
                Some(cb) => cb.call1((self.shared.fraction(),)).map(drop),
                None => Ok(()),
            });
            if let Err(e) = interrupted {
                self.shared.cancel.store(true, Ordering::Relaxed);
                // The render stops after its tiles in flight; its result is kept for `wait()`.
                while self.result.get().is_none() {
                    if let Some(outcome) = py.detach(|| self.receive(TICK)) {
                        let _ = self.result.set(convert(py, outcome));
                    }
                }
                return Err(e);
            }
            if deadline.is_some_and(|d| Instant::now() >= d) {
                return Err(PyTimeoutError::new_err(format!(
                    "the render is still running ({:.0}% done)",
                    100.0 * self.shared.fraction()
                )));
            }
        }
    }

    /// Waits up to `slice` for the worker's outcome (call without the GIL).
    fn receive(&self, slice: Duration) -> Option<Outcome> {
        let guard = self.outcome.lock().unwrap_or_else(PoisonError::into_inner);
        match guard.as_ref()?.recv_timeout(slice) {
            Ok(o) => Some(o),
            Err(RecvTimeoutError::Timeout) => None,
            // Another waiter took the outcome and is converting it: give it a moment.
            Err(RecvTimeoutError::Disconnected) => {
                drop(guard);
                std::thread::sleep(Duration::from_millis(1));
                None
            }
        }
    }
}

fn convert(py: Python<'_>, outcome: Outcome) -> PyResult<Py<RenderResult>> {
    match outcome {
        Outcome::Done { width, height, layers, stats, part } => {
            Py::new(py, RenderResult::new(py, width, height, layers, stats)?.with_part(part))
        }
        Outcome::Failed(message) => Err(RenderError::new_err(message)),
        Outcome::Panicked(message) => Err(internal_error(&message)),
    }
}

impl Drop for RenderSession {
    fn drop(&mut self) {
        self.shared.cancel.store(true, Ordering::Relaxed);
    }
}

#[pymethods]
impl RenderSession {
    /// Starts rendering `scene` on a background thread. `spp` and `seed` override the
    /// scene's; `threads=0` uses every core. `samples=(first, count)` renders only sample
    /// indices `[first, first + count)` of the frame's `spp` (see `render`).
    #[new]
    #[pyo3(signature = (scene, spp = None, threads = 0, seed = None, *, samples = None))]
    fn new(
        scene: &Scene,
        spp: Option<u32>,
        threads: usize,
        seed: Option<u64>,
        samples: Option<(u32, u32)>,
    ) -> PyResult<RenderSession> {
        guarded(|| RenderSession::start(scene, spp, threads, seed, samples))
    }

    /// The fraction of the image done, in [0, 1]. Never blocks.
    fn poll(&self) -> f64 {
        self.shared.fraction()
    }

    /// True once the render thread has finished (completed, cancelled or failed).
    #[getter]
    fn done(&self) -> bool {
        self.shared.finished.load(Ordering::Acquire)
    }

    /// Asks the render to stop after the tiles in flight; `wait()` then returns the partial
    /// result with `stats["cancelled"]` true. Returns at once.
    fn cancel(&self) {
        self.shared.cancel.store(true, Ordering::Relaxed);
    }

    /// Blocks until the render finishes and returns its result (the same object every call).
    /// Raises `TimeoutError` if `timeout` seconds pass first (the render goes on). Ctrl-C
    /// cancels the render.
    #[pyo3(signature = (timeout = None))]
    fn wait(&self, py: Python<'_>, timeout: Option<f64>) -> PyResult<Py<RenderResult>> {
        guarded(|| self.wait_impl(py, timeout, None))
    }

    fn __repr__(&self) -> String {
        let state = if self.done() { "done" } else { "running" };
        format!("<covray.RenderSession {state}, {:.0}%>", 100.0 * self.shared.fraction())
    }
}

/// Renders `scene` and returns the result. The GIL is released while rendering; `progress`,
/// if given, is called as `progress(fraction)` from this thread about ten times a second and
/// once with 1.0 at the end. An exception from it (or Ctrl-C) cancels the render and is raised.
///
/// `samples=(first, count)` renders only sample indices `[first, first + count)` of a frame of
/// `spp` samples per pixel (the same sampler, not another seed) and keeps the sums: results of
/// disjoint ranges merge (`RenderResult.merged`) into what one render of all of them gives, up
/// to the order of the f64 sums, in every layer.
#[pyfunction]
#[pyo3(signature = (scene, spp = None, threads = 0, seed = None, progress = None, *, samples = None))]
#[allow(clippy::too_many_arguments)]
pub fn render(
    py: Python<'_>,
    scene: &Scene,
    spp: Option<u32>,
    threads: usize,
    seed: Option<u64>,
    progress: Option<&Bound<'_, PyAny>>,
    samples: Option<(u32, u32)>,
) -> PyResult<Py<RenderResult>> {
    guarded(|| {
        if let Some(cb) = progress
            && !cb.is_callable()
        {
            return Err(pyo3::exceptions::PyTypeError::new_err("progress must be callable"));
        }
        RenderSession::start(scene, spp, threads, seed, samples)?.wait_impl(py, None, progress)
    })
}

/// For tests: panics inside the bridge, in the calling thread (`kind="call"`, raising
/// `InternalError`) or on a render thread (`kind="worker"`, returning a session whose `wait()`
/// raises it).
#[pyfunction]
pub fn _test_panic(kind: &str) -> PyResult<Option<RenderSession>> {
    guarded(|| match kind {
        "call" => panic!("test panic in the calling thread"),
        "worker" => RenderSession::spawn(Box::new(|_| panic!("test panic on a render thread"))).map(Some),
        other => Err(PyValueError::new_err(format!("kind must be \"call\" or \"worker\", not {other:?}"))),
    })
}
