//! What the tests that drive outside tools share (`mod common;` in each): the workspace root,
//! the rule for a tool that is not installed — the test says so and passes locally, and fails in
//! CI (`CI` set: `.ci/run` installs every tool) — and the service on a loopback port.

#![allow(dead_code)] // each test file uses its own part of this

use std::net::SocketAddr;
use std::path::{Path, PathBuf};

/// The workspace root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The Python of the virtual environment `.ci/run` makes (or `$SLOSHGEN_PYTHON`).
pub fn venv_python() -> PathBuf {
    std::env::var_os("SLOSHGEN_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target/py-venv/bin/python"))
}

/// `Some(path)` when `installed`; otherwise `None` with a line saying what was skipped —
/// and, in CI, a failure naming `what` and where it was looked for.
pub fn required(installed: bool, path: &Path, what: &str) -> Option<PathBuf> {
    if installed {
        return Some(path.to_path_buf());
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "no {what} at {}: .ci/run installs it",
        path.display()
    );
    eprintln!(
        "skipped: no {what} at {} (.ci/run installs it)",
        path.display()
    );
    None
}

/// Runs `command`; its stdout, or a failure showing its stderr.
pub fn stdout_of(command: &mut std::process::Command) -> String {
    let out = command.output().expect("the command starts");
    assert!(
        out.status.success(),
        "{command:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("UTF-8 output")
}

/// Starts the service (default configuration) on a free loopback port; it serves until the
/// test's runtime ends.
pub async fn serve_on_loopback() -> SocketAddr {
    serve_state_on_loopback(server::service::AppState::new(
        server::service::Config::default(),
    ))
    .await
}

/// [`serve_on_loopback`] of `state` (a service with tokens, say).
pub async fn serve_state_on_loopback(state: server::service::AppState) -> SocketAddr {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    tokio::spawn(server::service::serve(
        listener,
        state,
        std::future::pending(),
    ));
    addr
}

/// Starts the service with `config` on a free loopback port: its address, a trigger that stops
/// it, and the handle its `serve` returns through.
pub async fn start(
    config: server::service::Config,
) -> (
    SocketAddr,
    tokio::sync::oneshot::Sender<()>,
    tokio::task::JoinHandle<std::io::Result<()>>,
) {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let handle = tokio::spawn(server::service::serve(
        listener,
        server::service::AppState::new(config),
        async move {
            let _ = rx.await;
        },
    ));
    (addr, tx, handle)
}
