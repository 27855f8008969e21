//! The connections: how many are open at once, how long each may keep the service waiting, and
//! how they end when the service stops. A request's work is bounded by the worker pool and the
//! deadline (the admission module); this bounds what a client holds without asking for work.
//!
//! - **Head.** A request's head must arrive within `header_timeout_seconds` of the connection's
//!   opening or of the end of the previous answer — one timer (hyper's) for a silent socket, a
//!   head sent a byte at a time and an idle keep-alive alike; past it the connection is closed.
//! - **Body.** The body must arrive within `body_timeout_seconds` of the head: 408 otherwise
//!   ([`super::guard`]), and the connection closes.
//! - **Answer.** An answer whose bytes the client does not take — a write to its socket that
//!   makes no progress for `send_timeout_seconds` — ends the connection, and the rendered answer
//!   is dropped with it (40 clients that never read held 1.9 GB).
//! - **How many.** At most `max_connections` are open at once, below the process's descriptor
//!   limit. One more is answered 503 at once (the answer is written if the socket takes it) and
//!   closed: the descriptor is back within a second, and the service never runs out of them
//!   (250 idle sockets under `ulimit -n 200` stopped `/healthz`).
//! - **Shutdown.** The listener closes; idle connections close at once; a connection with a
//!   request in flight finishes it, for at most the deadline and [`SHUTDOWN_GRACE`] more; what
//!   is left then is dropped, so the process exits (one partial head kept it alive).
//!
//! Why not `axum::serve`: it has none of these bounds (no head, body or send timeout, no
//! connection limit, no end to a graceful shutdown). This is its accept loop with them, over
//! hyper's own connection builder and graceful-shutdown watcher.

use super::problem::Problem;
use super::state::Limits;
use axum::Router;
use axum::body::Body;
use axum::http::StatusCode;
use axum::response::Response;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::server::graceful::GracefulShutdown;
use std::future::Future;
use std::io;
use std::pin::Pin;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::task::{Context, Poll};
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::Semaphore;
use tokio::task::JoinSet;
use tokio::time::Sleep;

/// How long, past the deadline, a connection with a request in flight may take to finish after
/// the shutdown signal (s).
pub const SHUTDOWN_GRACE: f64 = 5.0;

/// Refused connections being answered at once; beyond, one is closed without its 503.
/// Fewer than [`RESERVED_DESCRIPTORS`]: each holds a descriptor for up to a second.
const REFUSALS_AT_ONCE: usize = 16;

/// Serves `app` on `listener` under the connection bounds of `limits` until `shutdown`
/// completes; then closes the listener, lets the requests in flight finish (for at most the
/// deadline and [`SHUTDOWN_GRACE`]) and drops every connection left.
pub(crate) async fn serve_connections(
    listener: TcpListener,
    app: Router,
    limits: Limits,
    shutdown: impl Future<Output = ()>,
) {
    let graceful = GracefulShutdown::new();
    let open = Arc::new(Semaphore::new(limits.max_connections.max(1)));
    let refusing = Arc::new(Semaphore::new(REFUSALS_AT_ONCE));
    let seconds = |s: f64| Duration::from_secs_f64(s);
    let (head, send) = (
        seconds(limits.header_timeout_seconds),
        seconds(limits.send_timeout_seconds),
    );
    let mut connections = JoinSet::new();
    // Each connection's task and its requests in flight, for the shutdown.
    let mut tracked: Vec<(tokio::task::AbortHandle, Arc<AtomicUsize>)> = Vec::new();
    tokio::pin!(shutdown);
    loop {
        let stream = tokio::select! {
            biased;
            () = &mut shutdown => break,
            accepted = listener.accept() => match accepted {
                Ok((stream, _)) => stream,
                Err(e) => {
                    // Out of descriptors, or a connection reset before it was accepted: the
                    // loop goes on, without spinning.
                    tracing::warn!(error = %e, "accepting a connection failed");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    continue;
                }
            },
        };
        while connections.try_join_next().is_some() {}
        let Ok(permit) = open.clone().try_acquire_owned() else {
            refuse(stream, limits.max_connections, &refusing);
            continue;
        };
        let _ = stream.set_nodelay(true);
        let io = TokioIo::new(Stalling::new(stream, send));
        let in_flight = Arc::new(AtomicUsize::new(0));
        let service = counted(app.clone(), in_flight.clone());
        let connection = hyper::server::conn::http1::Builder::new()
            .timer(TokioTimer::new())
            .header_read_timeout(head)
            .serve_connection(io, service);
        let connection = graceful.watch(connection);
        tracked.retain(|(task, _)| !task.is_finished());
        let task = connections.spawn(async move {
            let _permit = permit;
            if let Err(e) = connection.await {
                tracing::debug!(error = %e, "connection ended");
            }
        });
        tracked.push((task, in_flight));
    }
    drop(listener);
    // Idle keep-alives close at once (hyper's graceful shutdown); a head half sent is not a
    // request in flight either, but hyper waits on it: closed here, once the answers just
    // finished have had `IDLE_GRACE` to leave.
    let grace = tokio::time::sleep(seconds(limits.deadline_seconds + SHUTDOWN_GRACE));
    let idle_grace = tokio::time::sleep(IDLE_GRACE);
    let ended = graceful.shutdown();
    tokio::pin!(grace, idle_grace, ended);
    let mut closing_idle = false;
    loop {
        tokio::select! {
            () = &mut ended => break,
            () = &mut grace => {
                tracing::warn!(open = connections.len(), "shutdown: closing the connections still open");
                break;
            }
            () = &mut idle_grace, if !closing_idle => closing_idle = true,
            () = tokio::time::sleep(Duration::from_millis(20)), if closing_idle => {
                for (task, in_flight) in &tracked {
                    if in_flight.load(Ordering::SeqCst) == 0 {
                        task.abort();
                    }
                }
            }
        }
    }
    connections.shutdown().await;
}

/// After the shutdown signal, how long a connection with no request in flight is left to send
/// what it has (the end of an answer just finished) before it is closed.
const IDLE_GRACE: Duration = Duration::from_millis(500);

/// `app` as a connection's service, counting in `in_flight` its requests whose answers have not
/// been wholly handed to the connection.
fn counted(
    app: Router,
    in_flight: Arc<AtomicUsize>,
) -> impl hyper::service::Service<
    hyper::Request<hyper::body::Incoming>,
    Response = Response,
    Error = std::convert::Infallible,
    Future = impl Future<Output = Result<Response, std::convert::Infallible>> + Send,
> + Clone {
    hyper::service::service_fn(move |request: hyper::Request<hyper::body::Incoming>| {
        let guard = InFlight::enter(in_flight.clone());
        let call = tower::ServiceExt::oneshot(app.clone(), request.map(Body::new));
        async move {
            let response = call.await?;
            Ok(response.map(|body| {
                Body::new(Holding {
                    body,
                    _guard: guard,
                })
            }))
        }
    })
}

/// One request in flight on its connection, while it lives.
struct InFlight(Arc<AtomicUsize>);

impl InFlight {
    fn enter(count: Arc<AtomicUsize>) -> Self {
        count.fetch_add(1, Ordering::SeqCst);
        InFlight(count)
    }
}

impl Drop for InFlight {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

/// An answer's body that keeps its request counted in flight until the connection drops it.
struct Holding {
    body: Body,
    _guard: InFlight,
}

impl http_body::Body for Holding {
    type Data = axum::body::Bytes;
    type Error = axum::Error;

    fn poll_frame(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<http_body::Frame<Self::Data>, Self::Error>>> {
        Pin::new(&mut self.get_mut().body).poll_frame(cx)
    }

    fn is_end_stream(&self) -> bool {
        self.body.is_end_stream()
    }

    fn size_hint(&self) -> http_body::SizeHint {
        self.body.size_hint()
    }
}

/// Answers a connection over the limit with a 503 it can read, then closes it — within a
/// second, on a task of its own, at most [`REFUSALS_AT_ONCE`] at a time.
fn refuse(stream: TcpStream, limit: usize, refusing: &Arc<Semaphore>) {
    tracing::warn!(limit, "connection refused: the service has its most open");
    let Ok(permit) = refusing.clone().try_acquire_owned() else {
        return; // dropped: closed at once
    };
    let body = serde_json::to_string(&Problem::new(
        StatusCode::SERVICE_UNAVAILABLE,
        "too-many-connections",
        "Too many connections",
        format!(
            "the service has {limit} connections open, its most (--max-connections); try again"
        ),
    ))
    .unwrap_or_default();
    let answer = format!(
        "HTTP/1.1 503 Service Unavailable\r\ncontent-type: application/problem+json\r\nretry-after: 1\r\nconnection: close\r\ncontent-length: {}\r\n\r\n{body}",
        body.len()
    );
    tokio::spawn(async move {
        let _permit = permit;
        // The answer fits any socket's send buffer: written at once or not at all. Reading
        // what the client sent until it closes (at most a second) lets the answer reach it
        // before the close, instead of a reset that discards it.
        let _ = stream.try_write(answer.as_bytes());
        // The end of the answer: the client reads it whole, then the close.
        let _ = socket2::SockRef::from(&stream).shutdown(std::net::Shutdown::Write);
        let drain = async {
            let mut sink = [0u8; 4096];
            loop {
                stream.readable().await?;
                match stream.try_read(&mut sink) {
                    Ok(0) => return Ok::<_, io::Error>(()),
                    Ok(_) => {}
                    Err(e) if e.kind() == io::ErrorKind::WouldBlock => {}
                    Err(e) => return Err(e),
                }
            }
        };
        let _ = tokio::time::timeout(Duration::from_secs(1), drain).await;
    });
}

/// A socket whose writes fail once they make no progress for `limit`: a client that takes
/// none of its answer ends its connection instead of holding the answer's bytes.
struct Stalling {
    io: TcpStream,
    limit: Duration,
    /// Running while writes are pending.
    stalled: Option<Pin<Box<Sleep>>>,
}

impl Stalling {
    fn new(io: TcpStream, limit: Duration) -> Self {
        Stalling {
            io,
            limit,
            stalled: None,
        }
    }

    /// What a write gives: its result when ready (the stall is over), an error once it has
    /// been pending for `limit`.
    fn progress<T>(
        &mut self,
        cx: &mut Context<'_>,
        write: Poll<io::Result<T>>,
    ) -> Poll<io::Result<T>> {
        if write.is_ready() {
            self.stalled = None;
            return write;
        }
        let limit = self.limit;
        let timer = self
            .stalled
            .get_or_insert_with(|| Box::pin(tokio::time::sleep(limit)));
        match timer.as_mut().poll(cx) {
            Poll::Ready(()) => Poll::Ready(Err(io::Error::new(
                io::ErrorKind::TimedOut,
                format!(
                    "the client took none of its answer for {} s (--send-timeout)",
                    limit.as_secs_f64()
                ),
            ))),
            Poll::Pending => Poll::Pending,
        }
    }
}

impl AsyncRead for Stalling {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        Pin::new(&mut self.get_mut().io).poll_read(cx, buf)
    }
}

impl AsyncWrite for Stalling {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        let this = self.get_mut();
        let write = Pin::new(&mut this.io).poll_write(cx, buf);
        this.progress(cx, write)
    }

    fn poll_write_vectored(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        let this = self.get_mut();
        let write = Pin::new(&mut this.io).poll_write_vectored(cx, bufs);
        this.progress(cx, write)
    }

    fn is_write_vectored(&self) -> bool {
        self.io.is_write_vectored()
    }

    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let this = self.get_mut();
        let flush = Pin::new(&mut this.io).poll_flush(cx);
        this.progress(cx, flush)
    }

    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let this = self.get_mut();
        let shutdown = Pin::new(&mut this.io).poll_shutdown(cx);
        this.progress(cx, shutdown)
    }
}

/// The process's soft limit of open descriptors, where the system says (Linux:
/// `/proc/self/limits`).
pub fn descriptor_limit() -> Option<u64> {
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = limits.lines().find(|l| l.starts_with("Max open files"))?;
    line["Max open files".len()..]
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// Descriptors kept for what is not a connection (the listener, logs, the runtime, files).
pub const RESERVED_DESCRIPTORS: u64 = 64;
