//! What every request and answer passes through, whatever its route: the answer's security
//! headers, a client's request id kept only when it is short and printable, and — on a
//! loopback listener — a `Host` that names this machine.
//!
//! - **Headers on every answer.** `X-Content-Type-Options: nosniff` and a Content Security Policy
//!   on JSON, problems, SVG and CSV alike, not just the page: an SVG answer opened in a browser
//!   runs no script and loads nothing (`default-src 'none'`). The page and its assets keep their
//!   own, wider policy ([`super::web`]).
//! - **Request ids.** A client's `x-request-id` is echoed and logged; one longer than
//!   [`MAX_REQUEST_ID`] bytes, or with anything but visible ASCII, is dropped and the service
//!   gives the request its own (a 60 KB id was logged verbatim).
//! - **A declared body over the limit** (`Content-Length`) is refused with 413 at once, before
//!   any of it is read: a client that declares 99 999 999 999 bytes and sends none no longer
//!   holds its connection waiting.
//! - **DNS rebinding.** A page on another site can make a browser send requests to a service on
//!   loopback under its own host name. When the listener is bound to a loopback address, a
//!   request whose `Host` is not `localhost` or a loopback address is refused with 403 before
//!   any work.

use super::problem::Problem;
use axum::body::Body;
use axum::extract::Request;
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::time::Duration;

/// The policy of every answer but the page's: nothing to run, nothing to load, no framing.
pub(crate) const ANSWER_POLICY: &str = "default-src 'none'; frame-ancestors 'none'";

/// Longest client request id kept (bytes).
pub const MAX_REQUEST_ID: usize = 64;

/// Drops a client's `x-request-id` that is too long or not visible ASCII (the service then
/// makes its own).
pub(crate) async fn request_id(mut request: Request, next: Next) -> Response {
    let bad = request.headers().get("x-request-id").is_some_and(|v| {
        v.len() > MAX_REQUEST_ID || !v.as_bytes().iter().all(|b| b.is_ascii_graphic())
    });
    if bad {
        request.headers_mut().remove("x-request-id");
    }
    next.run(request).await
}

/// Refuses at once a request whose declared `Content-Length` is over `limit` bytes (413).
pub(crate) async fn declared_length(limit: usize, request: Request, next: Next) -> Response {
    let declared = request
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.trim().parse::<u64>().ok());
    match declared {
        Some(n) if n > limit as u64 => Problem::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "too-large",
            "The body is over the size limit",
            format!("the request declares {n} bytes; at most {limit} are read (--body-limit)"),
        )
        .into_response(),
        _ => next.run(request).await,
    }
}

/// Reads a request's body within `timeout` of its head (408 past it, and the connection
/// closes), at most `limit` bytes (413): a client that sends its head and then its body a byte
/// a minute no longer holds its connection for ever. The body is then whole for the handler.
pub(crate) async fn body_within(
    timeout: Duration,
    limit: usize,
    request: Request,
    next: Next,
) -> Response {
    let (parts, body) = request.into_parts();
    match tokio::time::timeout(timeout, axum::body::to_bytes(body, limit)).await {
        Ok(Ok(bytes)) => {
            next.run(Request::from_parts(parts, Body::from(bytes)))
                .await
        }
        Ok(Err(e)) => {
            let over = std::error::Error::source(&e)
                .is_some_and(|s| s.is::<http_body_util::LengthLimitError>());
            if over {
                Problem::new(
                    StatusCode::PAYLOAD_TOO_LARGE,
                    "too-large",
                    "The body is over the size limit",
                    format!("at most {limit} bytes are read (--body-limit)"),
                )
            } else {
                Problem::new(
                    StatusCode::BAD_REQUEST,
                    "bad-body",
                    "The body could not be read",
                    e.to_string(),
                )
            }
            .into_response()
        }
        Err(_) => {
            let mut response = Problem::new(
                StatusCode::REQUEST_TIMEOUT,
                "body-timeout",
                "The body did not arrive in time",
                format!(
                    "the body was not whole {} s after the request's head (--body-timeout)",
                    timeout.as_secs_f64()
                ),
            )
            .into_response();
            response
                .headers_mut()
                .insert(header::CONNECTION, HeaderValue::from_static("close"));
            response
        }
    }
}

/// Sets `nosniff` and the answer policy where a route did not set its own.
pub(crate) async fn headers(request: Request, next: Next) -> Response {
    let mut response = next.run(request).await;
    let h = response.headers_mut();
    h.entry(header::X_CONTENT_TYPE_OPTIONS)
        .or_insert(HeaderValue::from_static("nosniff"));
    h.entry(header::CONTENT_SECURITY_POLICY)
        .or_insert(HeaderValue::from_static(ANSWER_POLICY));
    response
}

/// Whether `host` (a `Host` header: a name or address, with an optional port) names this
/// machine's loopback: `localhost` (and its subdomains, which resolve there), `127.0.0.0/8`,
/// `[::1]`.
pub fn is_loopback_host(host: &str) -> bool {
    let name = if let Some(rest) = host.strip_prefix('[') {
        // `[v6]` or `[v6]:port`.
        match rest.split_once(']') {
            Some((addr, tail)) if tail.is_empty() || tail.starts_with(':') => addr,
            _ => return false,
        }
    } else {
        host.rsplit_once(':').map_or(host, |(name, _)| name)
    };
    let name = name.trim_end_matches('.').to_ascii_lowercase();
    name == "localhost"
        || name.ends_with(".localhost")
        || name
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// Refuses a request whose `Host` is not a loopback name (on a loopback listener).
pub(crate) async fn loopback_host(request: Request, next: Next) -> Response {
    let host = request
        .headers()
        .get(header::HOST)
        .map(|v| v.to_str().unwrap_or(""))
        .or_else(|| request.uri().host());
    match host {
        Some(h) if !is_loopback_host(h) => Problem::new(
            StatusCode::FORBIDDEN,
            "host",
            "The request's Host is not this service's",
            "the service listens on loopback and answers requests for localhost or a loopback address only (DNS rebinding)",
        )
        .into_response(),
        _ => next.run(request).await,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_hosts_are_this_machine_and_no_other() {
        for host in [
            "localhost",
            "localhost:8080",
            "LOCALHOST.",
            "app.localhost:1",
            "127.0.0.1",
            "127.3.4.5:80",
            "[::1]",
            "[::1]:8080",
        ] {
            assert!(is_loopback_host(host), "{host}");
        }
        for host in [
            "evil.example",
            "evil.example:8080",
            "localhost.evil.example",
            "10.0.0.1",
            "[::2]:80",
            "[::1]x",
            "",
            "127.0.0.1.evil.example",
        ] {
            assert!(!is_loopback_host(host), "{host}");
        }
    }
}
