//! Answers rendered but not yet sent, bounded across the process.
//!
//! A worker is free once its answer is rendered, but the answer's bytes stay in memory until
//! the client has taken them: 40 clients that ask for a 135 MB answer each and never read held
//! 1.9 GB. Every answer therefore reserves its size against `max_unsent_bytes` (all answers
//! together) before it is sent; one that does not fit is dropped at once and answered 503 with
//! `Retry-After` instead. The reservation lasts as long as the answer's bytes do: the body hands
//! them to the connection in copies of [`CHUNK`] bytes, so the rendered answer is freed, and
//! its reservation released, when the last copy is taken (the connection's own write buffer
//! holds a few hundred kilobytes more at most). A client that takes nothing loses its
//! connection at the send timeout ([`super::connections`]), and the answer with it.

use super::problem::Problem;
use axum::body::{Body, Bytes};
use axum::extract::Request;
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use http_body::{Frame, SizeHint};
use std::pin::Pin;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::task::{Context, Poll};

/// The bytes an answer's body gives the connection at a time.
pub const CHUNK: usize = 64 << 10;

/// Answers smaller than this are not counted (the problems, `/healthz`, the catalogues).
const SMALL: u64 = 64 << 10;

/// The bytes of the answers rendered and not yet sent, against their bound.
#[derive(Debug)]
pub struct Unsent {
    held: AtomicU64,
    bound: u64,
}

impl Unsent {
    /// No answer held, at most `bound` bytes at once.
    pub fn new(bound: u64) -> Arc<Self> {
        Arc::new(Unsent {
            held: AtomicU64::new(0),
            bound,
        })
    }

    /// The bytes held now.
    pub fn held(&self) -> u64 {
        self.held.load(Ordering::SeqCst)
    }

    /// Reserves `bytes`, if they fit under the bound.
    fn reserve(self: &Arc<Self>, bytes: u64) -> Option<Reservation> {
        let mut now = self.held.load(Ordering::SeqCst);
        loop {
            if now.saturating_add(bytes) > self.bound {
                return None;
            }
            match self
                .held
                .compare_exchange(now, now + bytes, Ordering::SeqCst, Ordering::SeqCst)
            {
                Ok(_) => {
                    return Some(Reservation {
                        unsent: self.clone(),
                        bytes,
                    });
                }
                Err(actual) => now = actual,
            }
        }
    }
}

/// Bytes reserved until dropped.
#[derive(Debug)]
struct Reservation {
    unsent: Arc<Unsent>,
    bytes: u64,
}

impl Drop for Reservation {
    fn drop(&mut self) {
        self.unsent.held.fetch_sub(self.bytes, Ordering::SeqCst);
    }
}

/// An answer's bytes, handed out in copies of at most [`CHUNK`], reserved until the last is
/// taken: its parts in order (one rendered answer, or a job's status around its shared answer).
pub(crate) struct Chunked {
    parts: std::collections::VecDeque<Bytes>,
    reservation: Option<Reservation>,
}

/// Marks an answer whose body is a [`Chunked`] of bytes the service holds anyway (a finished
/// job's answer, rendered once and shared by every `GET`): not reserved again.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Shared;

impl Chunked {
    /// A body of `parts` held elsewhere (not reserved): a response to mark [`Shared`].
    pub(crate) fn shared(parts: Vec<Bytes>) -> Body {
        Body::new(Chunked {
            parts: parts.into_iter().filter(|p| !p.is_empty()).collect(),
            reservation: None,
        })
    }
}

impl http_body::Body for Chunked {
    type Data = Bytes;
    type Error = std::convert::Infallible;

    fn poll_frame(
        self: Pin<&mut Self>,
        _: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Bytes>, Self::Error>>> {
        let this = self.get_mut();
        let Some(part) = this.parts.front_mut() else {
            return Poll::Ready(None);
        };
        let n = part.len().min(CHUNK);
        let chunk = Bytes::copy_from_slice(&part[..n]);
        // Dropping the front of a shared part drops nothing; of the rendered answer, the whole
        // of it once its last chunk is out.
        *part = part.slice(n..);
        if part.is_empty() {
            this.parts.pop_front();
        }
        if this.parts.is_empty() {
            // The rendered answer is freed now, not when the connection drops the body.
            this.reservation = None;
        }
        Poll::Ready(Some(Ok(Frame::data(chunk))))
    }

    fn is_end_stream(&self) -> bool {
        self.parts.is_empty()
    }

    fn size_hint(&self) -> SizeHint {
        SizeHint::with_exact(self.parts.iter().map(|p| p.len() as u64).sum())
    }
}

/// Reserves every sizeable answer against `unsent` (503 when it does not fit) and sends it in
/// chunks.
pub(crate) async fn bounded(unsent: Arc<Unsent>, request: Request, next: Next) -> Response {
    let response = next.run(request).await;
    if response.extensions().get::<Shared>().is_some() {
        return response;
    }
    let Some(size) = http_body::Body::size_hint(response.body()).exact() else {
        return response;
    };
    if size < SMALL {
        return response;
    }
    let Some(reservation) = unsent.reserve(size) else {
        tracing::warn!(
            size,
            held = unsent.held(),
            bound = unsent.bound,
            "an answer dropped: the answers not yet sent are at their bound"
        );
        let mut busy = Problem::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "answers-unsent",
            "The service holds too many answers not yet sent",
            format!(
                "the answer ({size} bytes) would take the answers rendered and not yet taken by their clients over {} bytes (--max-unsent-bytes); try again",
                unsent.bound
            ),
        )
        .into_response();
        busy.headers_mut()
            .insert(header::RETRY_AFTER, HeaderValue::from_static("1"));
        return busy;
    };
    let (parts, body) = response.into_parts();
    // The answer is in memory already (a rendered body): collecting it takes no time.
    let answer = match axum::body::to_bytes(body, usize::MAX).await {
        Ok(answer) => answer,
        Err(e) => {
            tracing::error!(error = %e, "an answer's body could not be read");
            return Problem::internal().into_response();
        }
    };
    let body = Body::new(Chunked {
        parts: [answer].into_iter().collect(),
        reservation: Some(reservation),
    });
    Response::from_parts(parts, body)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reservations add up to the bound and no further, and each gives its bytes back.
    #[test]
    fn reservations_stay_under_the_bound() {
        let unsent = Unsent::new(100);
        let a = unsent.reserve(60).expect("fits");
        assert!(unsent.reserve(41).is_none(), "60 + 41 > 100");
        let b = unsent.reserve(40).expect("60 + 40 fits");
        assert_eq!(unsent.held(), 100);
        drop(a);
        assert_eq!(unsent.held(), 40);
        drop(b);
        assert_eq!(unsent.held(), 0);
    }

    /// A chunked answer gives back its bytes in order, each chunk a copy of at most `CHUNK`,
    /// and releases its reservation with its last chunk, before the body is dropped.
    #[test]
    fn a_chunked_answer_releases_its_bytes_with_its_last_chunk() {
        let unsent = Unsent::new(1 << 30);
        let answer: Vec<u8> = (0..(2 * CHUNK + 17)).map(|i| (i % 251) as u8).collect();
        let mut body = Chunked {
            parts: [Bytes::from(answer.clone())].into_iter().collect(),
            reservation: unsent.reserve(answer.len() as u64),
        };
        let waker = std::task::Waker::noop();
        let mut cx = Context::from_waker(waker);
        let mut got = Vec::new();
        let mut chunks = 0;
        while let Poll::Ready(Some(Ok(frame))) =
            http_body::Body::poll_frame(Pin::new(&mut body), &mut cx)
        {
            let data = frame.into_data().unwrap();
            assert!(data.len() <= CHUNK);
            got.extend_from_slice(&data);
            chunks += 1;
            if got.len() < answer.len() {
                assert_eq!(unsent.held(), answer.len() as u64, "held while unsent");
            }
        }
        assert_eq!(got, answer);
        assert_eq!(chunks, 3);
        assert_eq!(unsent.held(), 0, "released with the last chunk");
        assert!(http_body::Body::is_end_stream(&body));
    }
}
