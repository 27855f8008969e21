//! Ctrl-C during a run.
//!
//! Python runs its signal handlers on the main thread, between bytecodes: while a run is inside
//! Rust, a SIGINT only trips a flag, and the run would finish before `KeyboardInterrupt` is
//! raised. [`interruptible`] runs the work with the GIL released and stops it when a SIGINT
//! arrives, through the cancellation flag every run already checks at each integration step;
//! then Python's own handler raises `KeyboardInterrupt` as the call returns.
//!
//! **How the signal is seen.** Python's C-level handler writes each signal's number to the
//! *wakeup fd* (`signal.set_wakeup_fd`, what asyncio uses to wake its loop). For the length of
//! a call from the main thread, the wakeup fd is a pipe of this module's, read by one thread
//! that lives as long as the process: a SIGINT byte raises the running call's flag. The old
//! wakeup fd is put back when the call returns, and the bytes read meanwhile are passed on to
//! it, so an event loop misses no signal.
//!
//! Why not a thread per call, with the calling thread polling `check_signals`: starting a
//! thread costs about 100 µs on the machine the project is measured on, against 15 µs for a
//! host's 1 ms `Model.step`; setting the wakeup fd twice costs about a microsecond. Off the
//! main thread (where Python delivers no signal) or off Unix, the work runs without the watch.

use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// SIGINT's number, the byte Python's handler writes.
#[cfg(unix)]
const SIGINT: u8 = 2;

/// The bytes kept for the old wakeup fd during one call, at most.
const MAX_PASSED_ON: usize = 256;

/// What the reading thread shares with the calls.
#[derive(Default)]
struct Watched {
    /// The running call's flag.
    cancel: Option<Arc<AtomicBool>>,
    /// The signal numbers read during the call, for the old wakeup fd.
    seen: Vec<u8>,
}

/// The pipe and its reading thread.
struct Watcher {
    /// The write end's descriptor, which Python's handler writes to.
    fd: i32,
    /// Kept open for the process's life.
    _writer: std::io::PipeWriter,
    watched: Arc<Mutex<Watched>>,
    /// `signal.set_wakeup_fd`, and its `warn_on_full_buffer=False`, looked up once.
    set_wakeup_fd: Py<PyAny>,
    quiet: Py<pyo3::types::PyDict>,
}

std::thread_local! {
    /// Whether this thread may set the wakeup fd (only the main thread may): learnt on its
    /// first call, so that a thread that may not is not refused again on every call.
    static ARMABLE: std::cell::Cell<Option<bool>> = const { std::cell::Cell::new(None) };
}

static WATCHER: PyOnceLock<Option<Watcher>> = PyOnceLock::new();

/// The watcher, started on first use; `None` where it cannot be (no pipe, no thread).
fn watcher(py: Python<'_>) -> Option<&Watcher> {
    WATCHER.get_or_init(py, || start(py).ok()).as_ref()
}

#[cfg(unix)]
fn start(py: Python<'_>) -> PyResult<Watcher> {
    use std::io::Read;
    use std::os::fd::AsRawFd;
    let (mut reader, writer) = std::io::pipe()?;
    // Python requires a non-blocking wakeup fd (its handler must never block).
    py.import("os")?
        .call_method1("set_blocking", (writer.as_raw_fd(), false))?;
    let watched = Arc::new(Mutex::new(Watched::default()));
    let shared = watched.clone();
    std::thread::Builder::new()
        .name("sloshgen-sigint".into())
        .spawn(move || {
            let mut buf = [0u8; 64];
            while let Ok(n @ 1..) = reader.read(&mut buf) {
                let mut w = shared.lock().unwrap_or_else(|p| p.into_inner());
                if buf[..n].contains(&SIGINT)
                    && let Some(flag) = &w.cancel
                {
                    flag.store(true, Ordering::Relaxed);
                }
                let room = MAX_PASSED_ON.saturating_sub(w.seen.len());
                w.seen.extend_from_slice(&buf[..n.min(room)]);
            }
        })?;
    let quiet = pyo3::types::PyDict::new(py);
    quiet.set_item("warn_on_full_buffer", false)?;
    Ok(Watcher {
        fd: writer.as_raw_fd(),
        _writer: writer,
        watched,
        set_wakeup_fd: py.import("signal")?.getattr("set_wakeup_fd")?.unbind(),
        quiet: quiet.unbind(),
    })
}

#[cfg(not(unix))]
fn start(_py: Python<'_>) -> PyResult<Watcher> {
    Err(pyo3::exceptions::PyOSError::new_err("no wakeup pipe here"))
}

/// The watch over one call: the wakeup fd it replaced, and the flag of the call it is nested
/// in (a progress callback that runs a simulation), watched again when it returns.
struct Armed {
    old: i64,
    outer: Option<Arc<AtomicBool>>,
}

/// Puts the watcher's pipe in as the wakeup fd for a call raising `cancel`; `None` off the
/// main thread (`set_wakeup_fd` refuses there) or without a watcher.
fn arm(py: Python<'_>, cancel: &Arc<AtomicBool>) -> Option<Armed> {
    if ARMABLE.get() == Some(false) {
        return None;
    }
    let w = watcher(py)?;
    let set = w
        .set_wakeup_fd
        .bind(py)
        .call((w.fd,), Some(w.quiet.bind(py)));
    ARMABLE.set(Some(set.is_ok()));
    let old = set.ok()?.extract().unwrap_or(-1);
    let mut watched = w.watched.lock().unwrap_or_else(|p| p.into_inner());
    let outer = watched.cancel.replace(cancel.clone());
    if outer.is_none() {
        watched.seen.clear();
    }
    Some(Armed { old, outer })
}

/// Puts the old wakeup fd back and passes on to it the signal numbers read meanwhile.
fn disarm(py: Python<'_>, armed: Armed) {
    let Some(w) = watcher(py) else { return };
    let _ = w.set_wakeup_fd.bind(py).call1((armed.old,));
    let seen = {
        let mut watched = w.watched.lock().unwrap_or_else(|p| p.into_inner());
        watched.cancel = armed.outer;
        std::mem::take(&mut watched.seen)
    };
    if armed.old >= 0
        && !seen.is_empty()
        && let Ok(os) = py.import("os")
    {
        let bytes = pyo3::types::PyBytes::new(py, &seen);
        let _ = os.call_method1("write", (armed.old, bytes));
    }
}

/// Runs `f` (on this thread, with the GIL) with SIGINT raising `cancel` as it arrives.
pub fn watched<T>(py: Python<'_>, cancel: &Arc<AtomicBool>, f: impl FnOnce() -> T) -> T {
    let armed = arm(py, cancel);
    let out = f();
    if let Some(armed) = armed {
        disarm(py, armed);
    }
    out
}

/// After a call [`watched`] with `cancel`: `KeyboardInterrupt` if a SIGINT arrived (Python's
/// handler raises it, or runs the program's own handler, and the call was stopped all the same).
pub fn raise_if_interrupted(py: Python<'_>, cancel: &AtomicBool) -> PyResult<()> {
    py.check_signals()?;
    if cancel.load(Ordering::Relaxed) {
        return Err(PyKeyboardInterrupt::new_err(
            "interrupted: SIGINT during the run",
        ));
    }
    Ok(())
}

/// Runs `work` with the GIL released, raising `KeyboardInterrupt` if a SIGINT arrives while
/// it runs: `work` is handed the flag to stop on, and its answer is dropped.
pub fn interruptible<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(&AtomicBool) -> T + Send,
) -> PyResult<T> {
    let cancel = Arc::new(AtomicBool::new(false));
    let out = watched(py, &cancel, || py.detach(|| work(&cancel)));
    raise_if_interrupted(py, &cancel)?;
    Ok(out)
}
