//! The page driven as a user drives it: headless Chromium under the DevTools protocol, spoken
//! over `--remote-debugging-pipe` (its file descriptors 3 and 4, given by the shell from two
//! named pipes: no WebSocket, no unsafe code), paste a long campaign, click **Run**, watch its
//! progress, click **Cancel**; the page says the campaign was cancelled and the service has
//! forgotten the job (its runs stopped).

use crate::common::{required, serve_state_on_loopback};
use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Child, Command};
use std::time::{Duration, Instant};

/// A browser under the protocol: messages written to its fd 3, read from its fd 4.
struct Browser {
    child: Child,
    to: std::fs::File,
    from: BufReader<std::fs::File>,
    next: u64,
    session: Option<String>,
    dir: PathBuf,
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        // The browser's helpers may still be writing its profile for a moment.
        for _ in 0..50 {
            if std::fs::remove_dir_all(&self.dir).is_ok() || !self.dir.exists() {
                break;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

impl Browser {
    fn start(chromium: &std::path::Path) -> Browser {
        let dir = std::env::temp_dir().join(format!("sloshgen-cdp-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let (input, output) = (dir.join("in"), dir.join("out"));
        for fifo in [&input, &output] {
            assert!(Command::new("mkfifo").arg(fifo).status().unwrap().success());
        }
        let script = format!(
            "exec '{}' --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
             --disable-background-networking --disable-component-update --disable-sync \
             --user-data-dir='{}' --remote-debugging-pipe about:blank 3<'{}' 4>'{}'",
            chromium.display(),
            dir.join("profile").display(),
            input.display(),
            output.display()
        );
        let child = Command::new("sh").args(["-c", &script]).spawn().unwrap();
        // Opening a FIFO waits for its other end: the browser's shell opens `in` to read first.
        let to = std::fs::OpenOptions::new()
            .write(true)
            .open(&input)
            .unwrap();
        let from = BufReader::new(std::fs::File::open(&output).unwrap());
        Browser {
            child,
            to,
            from,
            next: 0,
            session: None,
            dir,
        }
    }

    /// Sends `method` (to the page once attached) and returns its result, skipping events.
    fn call(&mut self, method: &str, params: Value) -> Value {
        self.next += 1;
        let mut message = json!({"id": self.next, "method": method, "params": params});
        if let Some(s) = &self.session {
            message["sessionId"] = json!(s);
        }
        let mut bytes = serde_json::to_vec(&message).unwrap();
        bytes.push(0);
        self.to.write_all(&bytes).unwrap();
        loop {
            let mut frame = Vec::new();
            self.from.read_until(0, &mut frame).unwrap();
            assert!(!frame.is_empty(), "the browser closed its pipe");
            frame.pop();
            let reply: Value = serde_json::from_slice(&frame).unwrap();
            if reply["id"] == self.next {
                assert!(reply["error"].is_null(), "{method}: {reply}");
                return reply["result"].clone();
            }
        }
    }

    /// Opens `url` in a new page and attaches to it.
    fn open(&mut self, url: &str) {
        let target = self.call("Target.createTarget", json!({"url": url}));
        let attached = self.call(
            "Target.attachToTarget",
            json!({"targetId": target["targetId"], "flatten": true}),
        );
        self.session = attached["sessionId"].as_str().map(String::from);
    }

    /// The value of `expression` in the page.
    fn eval(&mut self, expression: &str) -> Value {
        let r = self.call(
            "Runtime.evaluate",
            json!({"expression": expression, "returnByValue": true, "awaitPromise": true}),
        );
        r["result"]["value"].clone()
    }

    /// Waits until `expression` is true in the page (at most `limit`).
    fn wait_for(&mut self, expression: &str, limit: Duration) {
        let start = Instant::now();
        while self.eval(expression) != json!(true) {
            let status = self.eval("document.getElementById('status').textContent");
            assert!(
                start.elapsed() < limit,
                "waited for `{expression}`; status {status}"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_cancels_a_running_campaign_and_its_runs_stop() {
    let path = std::env::var_os("SLOSHGEN_CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/bin/chromium"));
    let Some(chromium) = required(path.exists(), &path, "Chromium") else {
        return;
    };
    let state = server::service::AppState::new(server::service::Config::default());
    let addr = serve_state_on_loopback(state.clone()).await;
    // The bundled closed-loop campaign at 5000 runs: minutes of work.
    let mut long: Value = serde_json::from_str(eom_core::bundled::CAMPAIGN_CLOSED_LOOP).unwrap();
    long["runs"] = json!(5000);
    let jobs = state.clone();
    tokio::task::spawn_blocking(move || {
        let mut b = Browser::start(&chromium);
        b.open(&format!("http://{addr}/"));
        b.wait_for("document.getElementById('example').options.length > 1", Duration::from_secs(20));
        // Paste the campaign (an input event, as typing makes), then Run.
        let paste = format!(
            "const d = document.getElementById('document'); d.value = {}; \
             d.dispatchEvent(new Event('input')); document.getElementById('run').click(); true",
            serde_json::to_string(&long.to_string()).unwrap()
        );
        assert_eq!(b.eval(&paste), json!(true));
        assert_eq!(b.eval("document.getElementById('analysis').value"), json!("monte-carlo"));
        // Running, with progress shown, and Cancel offered.
        b.wait_for(
            "/monte-carlo: running, [1-9][0-9]* of 5000 runs/.test(document.getElementById('status').textContent)",
            Duration::from_secs(60),
        );
        assert_eq!(b.eval("document.getElementById('cancel').hidden"), json!(false));
        assert_eq!(jobs.jobs().len(), 1);
        b.eval("document.getElementById('cancel').click(); true");
        b.wait_for(
            "document.getElementById('plot').dataset.state === 'cancelled'",
            Duration::from_secs(30),
        );
        let status = b.eval("document.getElementById('status').textContent");
        let status = status.as_str().unwrap();
        assert!(status.starts_with("monte-carlo: cancelled after "), "{status}");
        assert!(!status.contains("after 5000 of"), "{status}");
        assert_eq!(b.eval("document.getElementById('cancel').hidden"), json!(true));
        // The job is gone: DELETE forgets it, and its runs stop.
        assert_eq!(jobs.jobs().len(), 0);
    })
    .await
    .unwrap();
}
