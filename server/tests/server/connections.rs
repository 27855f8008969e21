//! The connection bounds (`server::service::connections`), each attacked with a raw socket: a
//! silent socket, a partial head and an idle keep-alive close at the head timeout; a body sent
//! too slowly gets 408; connections over the limit get 503 and the service answers again once
//! the idle ones have closed — also under `ulimit -n 200`; a client that never reads loses its
//! connection; the shutdown ends idle and half-sent connections instead of waiting on them.

use server::service::{Config, Limits};
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

/// Short bounds, so that each test takes about a second.
fn limits() -> Limits {
    Limits {
        header_timeout_seconds: 0.3,
        body_timeout_seconds: 0.3,
        send_timeout_seconds: 0.3,
        deadline_seconds: 2.0,
        ..Limits::default()
    }
}

/// A server with these limits; its address, a shutdown trigger and its join handle.
async fn start(
    limits: Limits,
) -> (
    SocketAddr,
    tokio::sync::oneshot::Sender<()>,
    tokio::task::JoinHandle<std::io::Result<()>>,
) {
    crate::common::start(Config {
        workers: 2,
        queue: 4,
        limits,
    })
    .await
}

/// Runs blocking socket work off the test's runtime.
async fn blocking<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    tokio::task::spawn_blocking(f).await.unwrap()
}

/// Reads until the server closes the connection (or `within` passes: then fails); what it sent
/// and how long the close took.
fn read_to_close(mut s: TcpStream, within: Duration) -> (Vec<u8>, Duration) {
    let t0 = Instant::now();
    s.set_read_timeout(Some(within)).unwrap();
    let mut out = Vec::new();
    let mut buf = [0u8; 65536];
    loop {
        match s.read(&mut buf) {
            Ok(0) => return (out, t0.elapsed()),
            Ok(n) => out.extend_from_slice(&buf[..n]),
            // A reset is a close too.
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => {
                return (out, t0.elapsed());
            }
            Err(e) => panic!(
                "the server kept the connection open for {:?} ({e}); it sent {:?}",
                t0.elapsed(),
                String::from_utf8_lossy(&out[..out.len().min(200)])
            ),
        }
    }
}

const HEALTH: &[u8] = b"GET /healthz HTTP/1.1\r\nHost: localhost\r\n\r\n";

/// A status line's code.
fn status_of(answer: &[u8]) -> Option<u16> {
    let text = String::from_utf8_lossy(answer);
    text.strip_prefix("HTTP/1.1 ")?.get(..3)?.parse().ok()
}

/// `/healthz` on a connection of its own.
fn health(addr: SocketAddr) -> Option<u16> {
    let mut s = TcpStream::connect(addr).ok()?;
    s.write_all(b"GET /healthz HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n")
        .ok()?;
    let (answer, _) = read_to_close(s, Duration::from_secs(5));
    status_of(&answer)
}

/// A socket that sends nothing, one that stops inside its head, and a keep-alive that asked
/// once and went quiet are all closed at the head timeout (they were held for ever).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn silent_sockets_partial_heads_and_idle_keep_alives_close_at_the_head_timeout() {
    let (addr, stop, handle) = start(limits()).await;
    let closes = blocking(move || {
        let silent = TcpStream::connect(addr).unwrap();
        let mut partial = TcpStream::connect(addr).unwrap();
        partial
            .write_all(b"POST /v1/simulate HTTP/1.1\r\nHost: localh")
            .unwrap();
        let mut idle = TcpStream::connect(addr).unwrap();
        idle.write_all(HEALTH).unwrap();
        let three: Vec<_> = [silent, partial, idle]
            .into_iter()
            .map(|s| std::thread::spawn(move || read_to_close(s, Duration::from_secs(5))))
            .collect();
        three
            .into_iter()
            .map(|t| t.join().unwrap())
            .collect::<Vec<_>>()
    })
    .await;
    for (what, (answer, after)) in ["silent", "partial head", "idle keep-alive"]
        .iter()
        .zip(&closes)
    {
        assert!(
            *after >= Duration::from_millis(250) && *after < Duration::from_secs(2),
            "{what}: closed after {after:?}, the head timeout is 0.3 s"
        );
        if *what == "idle keep-alive" {
            assert_eq!(status_of(answer), Some(200), "its one request was answered");
        }
    }
    stop.send(()).unwrap();
    handle.await.unwrap().unwrap();
}

/// A head whose body comes too slowly gets 408 at the body timeout, and the connection closes.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_body_sent_too_slowly_gets_408() {
    let (addr, stop, handle) = start(limits()).await;
    let (answer, after) = blocking(move || {
        let mut s = TcpStream::connect(addr).unwrap();
        s.write_all(
            b"POST /v1/simulate HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n{\"dura",
        )
        .unwrap();
        read_to_close(s, Duration::from_secs(5))
    })
    .await;
    assert_eq!(
        status_of(&answer),
        Some(408),
        "{}",
        String::from_utf8_lossy(&answer)
    );
    assert!(String::from_utf8_lossy(&answer).contains("body-timeout"));
    assert!(after < Duration::from_secs(2), "{after:?}");
    stop.send(()).unwrap();
    handle.await.unwrap().unwrap();
}

/// Beyond the connection limit a new connection gets 503 at once; when the idle ones have
/// closed at the head timeout, the service answers again.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn connections_over_the_limit_get_503_until_the_idle_ones_close() {
    let (addr, stop, handle) = start(Limits {
        max_connections: 4,
        ..limits()
    })
    .await;
    let (refused, after, again) = blocking(move || {
        let idle: Vec<_> = (0..4).map(|_| TcpStream::connect(addr).unwrap()).collect();
        // Accepted in order: the fifth finds the four open.
        std::thread::sleep(Duration::from_millis(50));
        let t0 = Instant::now();
        let fifth = TcpStream::connect(addr).unwrap();
        let (refused, _) = read_to_close(fifth, Duration::from_secs(2));
        let after = t0.elapsed();
        std::thread::sleep(Duration::from_millis(600));
        let again = health(addr);
        drop(idle);
        (refused, after, again)
    })
    .await;
    let text = String::from_utf8_lossy(&refused);
    assert_eq!(status_of(&refused), Some(503), "{text}");
    assert!(
        text.contains("too-many-connections") && text.contains("retry-after: 1"),
        "{text}"
    );
    assert!(
        after < Duration::from_millis(250),
        "refused after {after:?}"
    );
    assert_eq!(
        again,
        Some(200),
        "the idle connections closed, the service answers again"
    );
    stop.send(()).unwrap();
    handle.await.unwrap().unwrap();
}

/// A client that asks for a large answer and never reads it loses its connection at the send
/// timeout: what it can read afterwards is less than the answer (it held the whole of it).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_never_reads_loses_its_connection() {
    let (addr, stop, handle) = start(Limits {
        deadline_seconds: 30.0,
        ..limits()
    })
    .await;
    // About 80 MB of JSON: 32 modes sampled 10 001 times.
    let mut doc: serde_json::Value =
        serde_json::from_str(&tests::load_reference("pub-three-tanks-mixed").0).unwrap();
    let mode = doc["slosh"][0].clone();
    doc["slosh"] = serde_json::json!(vec![mode; 32]);
    doc["duration"] = serde_json::json!(10.0);
    doc["output_interval"] = serde_json::json!(1e-3);
    let body = doc.to_string();
    let (received, declared, head) = blocking(move || {
        let mut s = TcpStream::connect(addr).unwrap();
        let head = format!(
            "POST /v1/simulate HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n",
            body.len()
        );
        s.write_all(head.as_bytes()).unwrap();
        s.write_all(body.as_bytes()).unwrap();
        // The answer is rendered in a second or two; then the server's writes stall.
        std::thread::sleep(Duration::from_secs(5));
        let (answer, _) = read_to_close(s, Duration::from_secs(10));
        let text = String::from_utf8_lossy(&answer[..answer.len().min(4096)]).to_lowercase();
        let declared: usize = text
            .split("content-length: ")
            .nth(1)
            .and_then(|t| t.split("\r\n").next())
            .and_then(|n| n.parse().ok())
            .expect("an answer was started");
        (answer.len(), declared, text)
    })
    .await;
    assert!(
        declared > 20 << 20,
        "a large answer: {declared} bytes: {head}"
    );
    assert!(
        received < declared / 2,
        "the connection was kept: {received} of {declared} bytes read after the stall"
    );
    stop.send(()).unwrap();
    handle.await.unwrap().unwrap();
}

/// On shutdown, an idle keep-alive and a half-sent head do not keep the service waiting (one
/// partial head kept the process alive): it returns well within the deadline plus the grace,
/// though its head timeout is a minute.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_does_not_wait_on_idle_or_half_sent_connections() {
    let (addr, stop, handle) = start(Limits {
        header_timeout_seconds: 60.0,
        deadline_seconds: 1.0,
        ..limits()
    })
    .await;
    let held = blocking(move || {
        let mut idle = TcpStream::connect(addr).unwrap();
        idle.write_all(HEALTH).unwrap();
        let mut first = [0u8; 1024];
        let n = idle.read(&mut first).unwrap();
        assert_eq!(status_of(&first[..n]), Some(200));
        let mut partial = TcpStream::connect(addr).unwrap();
        partial
            .write_all(b"POST /v1/simulate HTTP/1.1\r\nHost: local")
            .unwrap();
        (idle, partial)
    })
    .await;
    let t0 = Instant::now();
    stop.send(()).unwrap();
    tokio::time::timeout(Duration::from_secs(10), handle)
        .await
        .expect("the server stops")
        .unwrap()
        .unwrap();
    let took = t0.elapsed();
    assert!(
        took < Duration::from_secs_f64(1.0 + server::service::connections::SHUTDOWN_GRACE),
        "shutdown took {took:?}"
    );
    drop(held);
}

/// Under `ulimit -n 200`, 250 idle sockets do not take the service down: the connections past
/// its limit (136 by default there) are refused at once (answered 503, or closed when more are
/// being refused than it answers at a time), the idle ones close at the head timeout, and
/// `/healthz` answers again. A limit the descriptors cannot hold is refused at
/// start, naming the flag.
#[test]
fn under_a_descriptor_limit_idle_sockets_do_not_take_the_service_down() {
    use std::process::Command;
    let slosh = env!("CARGO_BIN_EXE_slosh");
    let too_many = Command::new("sh")
        .args([
            "-c",
            &format!("ulimit -n 200; exec {slosh} serve --max-connections 150"),
        ])
        .output()
        .unwrap();
    assert_eq!(too_many.status.code(), Some(2));
    let message = String::from_utf8_lossy(&too_many.stderr);
    assert!(
        message.contains("--max-connections must be between 1 and 136"),
        "{message}"
    );
    let (mut service, addr) = spawn_service("ulimit -n 200", "--header-timeout 3", "info");
    let t0 = Instant::now();
    let sockets: Vec<_> = (0..250)
        .filter_map(|_| TcpStream::connect(addr).ok())
        .collect();
    assert!(sockets.len() >= 200, "{} connected", sockets.len());
    std::thread::sleep(Duration::from_millis(200));
    let asked = Instant::now();
    let during = health(addr);
    let refused_in = asked.elapsed();
    assert!(
        t0.elapsed() < Duration::from_secs(2),
        "the sockets took {:?} to open: the test is void",
        t0.elapsed()
    );
    std::thread::sleep(Duration::from_secs(3));
    let after = health(addr);
    let alive = service.running();
    drop(service);
    drop(sockets);
    assert!(alive, "the service died");
    assert!(
        matches!(during, Some(503) | None) && refused_in < Duration::from_millis(500),
        "over the limit: refused at once ({during:?} after {refused_in:?}), not hung"
    );
    assert_eq!(
        after,
        Some(200),
        "the idle sockets closed at the head timeout"
    );
}

/// Clients that ask for large answers and never read them do not exhaust memory: under a 2 GiB
/// address-space limit, 16 of them asking for about 80 MB each (1.3 GB of answers, which the
/// service held until the process aborted) leave it up, answering `/healthz` within a second
/// throughout, with a peak RSS under 1 GiB: the answers not yet sent are bounded (256 MiB
/// here; one more is 503), and a client that takes nothing loses its connection.
#[test]
fn clients_that_never_read_do_not_exhaust_memory() {
    let (mut service, addr) = spawn_service(
        "ulimit -v 2097152",
        "--workers 2 --queue 32 --max-unsent-bytes 268435456 --send-timeout 5",
        "warn,server::cli=info",
    );
    let mut doc: serde_json::Value =
        serde_json::from_str(&tests::load_reference("pub-three-tanks-mixed").0).unwrap();
    let mode = doc["slosh"][0].clone();
    doc["slosh"] = serde_json::json!(vec![mode; 32]);
    doc["duration"] = serde_json::json!(10.0);
    doc["output_interval"] = serde_json::json!(1e-3);
    let body = doc.to_string();
    let request = format!(
        "POST /v1/simulate HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    let readers: Vec<TcpStream> = (0..16)
        .map(|_| {
            let mut s = TcpStream::connect(addr).unwrap();
            s.write_all(request.as_bytes()).unwrap();
            s
        })
        .collect();
    let pid = service.0.id();
    let peak = || -> u64 {
        let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
        status
            .lines()
            .find(|l| l.starts_with("VmHWM:"))
            .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
            .map_or(0, |kib| kib << 10)
    };
    // Sixteen runs on two workers, then the answers' stall: about ten seconds.
    let t0 = Instant::now();
    let mut slowest = Duration::ZERO;
    while t0.elapsed() < Duration::from_secs(12) {
        let t = Instant::now();
        assert_eq!(health(addr), Some(200), "healthz after {:?}", t0.elapsed());
        slowest = slowest.max(t.elapsed());
        std::thread::sleep(Duration::from_millis(200));
    }
    let alive = service.running();
    let peak = peak();
    drop(readers);
    drop(service);
    assert!(alive, "the service died");
    assert!(slowest < Duration::from_secs(1), "healthz took {slowest:?}");
    assert!(peak < 1 << 30, "peak RSS {} MiB", peak >> 20);
    eprintln!("peak RSS {} MiB, slowest healthz {slowest:?}", peak >> 20);
}

/// `slosh serve` on a free loopback port under the shell's `limit` (`ulimit …`), with `flags`
/// and `RUST_LOG=log`: the service (killed however the test ends) and its address.
fn spawn_service(limit: &str, flags: &str, log: &str) -> (Service, SocketAddr) {
    use std::process::{Command, Stdio};
    let slosh = env!("CARGO_BIN_EXE_slosh");
    let mut service = Service(
        Command::new("sh")
            .args([
                "-c",
                &format!("{limit}; exec {slosh} serve --addr 127.0.0.1:0 {flags}"),
            ])
            .env("RUST_LOG", log)
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let mut log = std::io::BufReader::new(service.0.stderr.take().unwrap());
    let addr = loop {
        let mut line = String::new();
        assert!(
            std::io::BufRead::read_line(&mut log, &mut line).unwrap() > 0,
            "no address"
        );
        if let Some(at) = line.find("listening on http://") {
            let rest = &line[at + "listening on http://".len()..];
            break rest.split_whitespace().next().unwrap().parse().unwrap();
        }
    };
    // Keep reading the log, or the service would block on a full pipe.
    std::thread::spawn(move || std::io::copy(&mut log, &mut std::io::sink()));
    (service, addr)
}

/// A `slosh serve` process, killed however the test ends.
struct Service(std::process::Child);

impl Service {
    fn running(&mut self) -> bool {
        self.0.try_wait().unwrap().is_none()
    }
}

impl Drop for Service {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}
