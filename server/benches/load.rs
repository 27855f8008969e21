//! A bounded load run of `slosh serve` on loopback (`cargo bench -p server --bench load`).
//!
//! Starts the release `slosh serve` binary (default configuration: workers = cores, queue =
//! 4 × workers), then for 1, 8 and 64 concurrent connections posts the bundled lander scenario
//! to `/v1/simulate` for 10 s each (`LOAD_SECONDS` overrides), and prints requests/s, p50/p99
//! latency of the answered requests, refusals (503) and other errors, and the server's peak
//! resident memory (VmHWM). Beside it, in the same run, the CLI's wall time for the same
//! scenario and output (`slosh simulate FILE -o out.json`), so the service's overhead shows as
//! a ratio.

use http_body_util::{BodyExt, Full};
use hyper::body::Bytes;
use hyper_util::client::legacy::Client;
use hyper_util::rt::TokioExecutor;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn peak_memory_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return; // `cargo bench -- --list`
    }
    let seconds: f64 = std::env::var("LOAD_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10.0);
    let bin = env!("CARGO_BIN_EXE_slosh");
    let scenario = eom_core::bundled::LANDER_PITCHOVER;
    let dir = std::env::temp_dir().join(format!("slosh-load-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("lander.json");
    std::fs::write(&file, scenario).unwrap();
    let out = dir.join("out.json");

    // The CLI, same scenario, same JSON answer.
    let runs = 30;
    let t = Instant::now();
    for _ in 0..runs {
        let status = Command::new(bin)
            .args([
                "simulate",
                file.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
            ])
            .status()
            .unwrap();
        assert!(status.success());
    }
    let cli_ms = t.elapsed().as_secs_f64() * 1e3 / runs as f64;

    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let mut server = Command::new(bin)
        .args(["serve", "--addr", &format!("127.0.0.1:{port}")])
        .env("RUST_LOG", "warn")
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .unwrap();
    let url = format!("http://127.0.0.1:{port}/v1/simulate");
    let rows = runtime.block_on(async {
        let client = Client::builder(TokioExecutor::new())
            .pool_max_idle_per_host(128)
            .build_http::<Full<Bytes>>();
        // Wait for the server.
        let t0 = Instant::now();
        loop {
            let req = hyper::Request::get(format!("http://127.0.0.1:{port}/healthz"))
                .body(Full::new(Bytes::new()))
                .unwrap();
            if client.request(req).await.is_ok() {
                break;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(10),
                "the server did not start"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        let mut rows = Vec::new();
        for connections in [1usize, 8, 64] {
            let end = Instant::now() + Duration::from_secs_f64(seconds);
            let tasks: Vec<_> = (0..connections)
                .map(|_| {
                    let (client, url) = (client.clone(), url.clone());
                    tokio::spawn(async move {
                        let (mut ok, mut busy, mut failed) = (Vec::new(), 0u64, 0u64);
                        while Instant::now() < end {
                            let req = hyper::Request::post(&url)
                                .header("content-type", "application/json")
                                .body(Full::new(Bytes::from_static(scenario.as_bytes())))
                                .unwrap();
                            let t = Instant::now();
                            match client.request(req).await {
                                Ok(resp) => {
                                    let status = resp.status().as_u16();
                                    let body = resp.into_body().collect().await;
                                    match (status, body) {
                                        (200, Ok(_)) => ok.push(t.elapsed().as_secs_f64() * 1e3),
                                        (503, _) => {
                                            busy += 1;
                                            tokio::time::sleep(Duration::from_millis(1)).await;
                                        }
                                        _ => failed += 1,
                                    }
                                }
                                Err(_) => failed += 1,
                            }
                        }
                        (ok, busy, failed)
                    })
                })
                .collect();
            let (mut latencies, mut busy, mut failed) = (Vec::new(), 0, 0);
            for t in tasks {
                let (ok, b, f) = t.await.unwrap();
                latencies.extend(ok);
                busy += b;
                failed += f;
            }
            latencies.sort_by(f64::total_cmp);
            rows.push((
                connections,
                latencies.len() as f64 / seconds,
                percentile(&latencies, 0.5),
                percentile(&latencies, 0.99),
                busy,
                failed,
            ));
        }
        rows
    });
    let memory = peak_memory_kib(server.id());
    let _ = server.kill();
    let _ = server.wait();
    let _ = std::fs::remove_dir_all(&dir);

    println!("\nslosh serve, POST /v1/simulate (bundled lander, JSON answer), {seconds} s per row");
    println!(
        "CLI `slosh simulate FILE -o out.json`, same scenario: {cli_ms:.2} ms per run (mean of {runs})\n"
    );
    println!("| connections | requests/s | p50 (ms) | p99 (ms) | p50 / CLI | 503 busy | errors |");
    println!("|---|---|---|---|---|---|---|");
    for (c, rps, p50, p99, busy, failed) in rows {
        println!(
            "| {c} | {rps:.0} | {p50:.2} | {p99:.2} | {:.2} | {busy} | {failed} |",
            p50 / cli_ms
        );
    }
    match memory {
        Some(kib) => println!(
            "\nserver peak resident memory (VmHWM): {:.1} MiB",
            kib as f64 / 1024.0
        ),
        None => println!("\nserver peak resident memory: unavailable (no /proc)"),
    }
}
