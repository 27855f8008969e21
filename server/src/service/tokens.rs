//! Bearer tokens: with `slosh serve --token-file F`, every `/v1` route needs
//! `Authorization: Bearer <token>` with one of the file's tokens (401 otherwise), and a campaign
//! job is visible only to the token that made it — another token's `GET` or `DELETE` answers
//! 404, as for a job that does not exist — with at most `--max-jobs-per-token` jobs each.
//! `/healthz`, `/openapi.json` and the page stay open (they carry no one's work).
//!
//! The file has one token a line (blank lines and lines from `#` are skipped), each at least
//! [`MIN_TOKEN`] visible ASCII characters. Tokens are compared in time independent of where
//! they differ.

use super::problem::Problem;
use axum::extract::Request;
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::sync::Arc;

/// Shortest token accepted (characters).
pub const MIN_TOKEN: usize = 16;

/// Most tokens one file may list.
pub const MAX_TOKENS: usize = 1024;

/// The tokens the service accepts.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Tokens(Vec<String>);

/// Whose request it is: the index of its token in the file (an extension of the request).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Owner(pub usize);

impl Tokens {
    /// The tokens of a token file's text; an error says which line is wrong.
    pub fn parse(text: &str) -> Result<Tokens, String> {
        let mut tokens = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let token = line.trim();
            if token.is_empty() || token.starts_with('#') {
                continue;
            }
            if token.len() < MIN_TOKEN || !token.bytes().all(|b| b.is_ascii_graphic()) {
                return Err(format!(
                    "line {}: a token is at least {MIN_TOKEN} visible ASCII characters",
                    n + 1
                ));
            }
            tokens.push(token.to_string());
        }
        if tokens.is_empty() {
            return Err("lists no token".into());
        }
        if tokens.len() > MAX_TOKENS {
            return Err(format!("lists more than {MAX_TOKENS} tokens"));
        }
        Ok(Tokens(tokens))
    }

    /// The owner of a presented token, if it is one of these.
    fn owner(&self, presented: &[u8]) -> Option<Owner> {
        // Every token is compared whole, whichever matches: no early exit on the first.
        let mut found = None;
        for (i, t) in self.0.iter().enumerate() {
            if same(t.as_bytes(), presented) {
                found = Some(Owner(i));
            }
        }
        found
    }
}

/// Whether `a` and `b` are equal, in time that depends on their lengths only.
fn same(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// Lets a `/v1` request through only with a bearer token of `tokens`, marking it with its
/// [`Owner`].
pub(crate) async fn required(tokens: Arc<Tokens>, mut request: Request, next: Next) -> Response {
    if !request.uri().path().starts_with("/v1/") {
        return next.run(request).await;
    }
    let presented = request
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.as_bytes().strip_prefix(b"Bearer "));
    match presented.and_then(|p| tokens.owner(p)) {
        Some(owner) => {
            request.extensions_mut().insert(owner);
            next.run(request).await
        }
        None => {
            let detail = if presented.is_some() {
                "the bearer token is not one of the service's"
            } else {
                "the service needs `Authorization: Bearer <token>` on every /v1 route"
            };
            let mut response = Problem::new(
                StatusCode::UNAUTHORIZED,
                "unauthorized",
                "No valid token",
                detail,
            )
            .into_response();
            response
                .headers_mut()
                .insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
            response
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A token file's tokens, comments and blank lines skipped; a short or unprintable token,
    /// and a file of none, refused with the line.
    #[test]
    fn a_token_file_lists_tokens_of_sixteen_visible_characters() {
        let t =
            Tokens::parse("# the analysts\nabcdefghijklmnop\n\n  qrstuvwxyz012345  \n").unwrap();
        assert_eq!(t.owner(b"abcdefghijklmnop"), Some(Owner(0)));
        assert_eq!(t.owner(b"qrstuvwxyz012345"), Some(Owner(1)));
        assert_eq!(t.owner(b"abcdefghijklmnoq"), None);
        assert_eq!(t.owner(b"abcdefghijklmno"), None);
        assert_eq!(t.owner(b""), None);
        assert!(Tokens::parse("short\n").unwrap_err().starts_with("line 1"));
        assert!(
            Tokens::parse("# none\n\n")
                .unwrap_err()
                .contains("no token")
        );
        assert!(
            Tokens::parse("abcdefghijklmnop\nabcdefgh ijklmnop\n")
                .unwrap_err()
                .starts_with("line 2")
        );
    }
}
