//! The web page in a real browser: the service on 127.0.0.1:0, Debian's headless Chromium
//! (`/usr/bin/chromium`, or `$SLOSHGEN_CHROMIUM`; `.ci/run` installs it) loading
//! `/?example=NAME`, and the DOM it ends with read back (`--dump-dom`, after the page's scripts
//! and requests have run under a virtual-time budget). Without Chromium the tests say so and
//! pass locally; in CI (`CI` set) its absence is a failure.
//!
//! `SLOSHGEN_BLESS=1` also writes the README's screenshot, `docs/web-page.png`.

use crate::common;

use common::{required, root, serve_on_loopback as start};
use std::path::PathBuf;
use std::process::Command;

/// The browser, if there is one.
fn chromium() -> Option<PathBuf> {
    let path = std::env::var_os("SLOSHGEN_CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/bin/chromium"));
    required(path.exists(), &path, "Chromium")
}

/// Runs headless Chromium on `url` with `action` (`--dump-dom`, `--screenshot=…`); its stdout.
async fn browse(browser: PathBuf, url: String, action: Vec<String>) -> String {
    tokio::task::spawn_blocking(move || {
        // A fresh profile per launch (the tests run at once in one process).
        static LAUNCHES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = LAUNCHES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let profile =
            std::env::temp_dir().join(format!("sloshgen-chromium-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&profile);
        let out = Command::new(browser)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--hide-scrollbars",
                "--virtual-time-budget=60000",
                "--window-size=1400,1000",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .args(&action)
            .arg(&url)
            .output()
            .expect("chromium starts");
        let _ = std::fs::remove_dir_all(&profile);
        assert!(
            out.status.success(),
            "chromium failed on {url}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).expect("the DOM is UTF-8")
    })
    .await
    .unwrap()
}

/// The value of attribute `name` on the element with `id`.
fn attribute(dom: &str, id: &str, name: &str) -> Option<String> {
    let at = dom.find(&format!("id=\"{id}\""))?;
    let tag_start = dom[..at].rfind('<')?;
    let tag = &dom[tag_start..tag_start + dom[tag_start..].find('>')?];
    let key = format!("{name}=\"");
    let v = tag.find(&key)? + key.len();
    Some(tag[v..v + tag[v..].find('"')?].to_string())
}

/// The text of the element with `id` (up to its first child tag).
fn text(dom: &str, id: &str) -> String {
    let at = dom.find(&format!("id=\"{id}\"")).expect("the element");
    let start = at + dom[at..].find('>').unwrap() + 1;
    dom[start..start + dom[start..].find('<').unwrap()].to_string()
}

/// The point counts of the SVG polylines inside the plot.
fn polyline_points(dom: &str) -> Vec<usize> {
    let plot = &dom[dom.find("id=\"plot\"").expect("the plot")..];
    let plot = &plot[..plot.find("</svg>").map_or(0, |i| i + 6)];
    plot.split("<polyline")
        .skip(1)
        .map(|p| {
            let points = &p[p.find("points=\"").map_or(0, |i| i + 8)..];
            points[..points.find('"').unwrap_or(0)]
                .split_whitespace()
                .count()
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_runs_each_kind_of_example_from_its_link_and_draws_it() {
    let Some(browser) = chromium() else { return };
    let addr = start().await;
    // (example, a text its figure must carry, the fewest lines, the points of its longest: the
    // samples of a run, at most 1000 a line, the burn's 31 times, the tank's 19 fills, the loop's 600 frequencies)
    let cases = [
        ("lander", "lander-braking-pitchover-tanks", 40, 751),
        ("compare", "launch-vehicle", 20, 751),
        ("burn", "danger zone", 5, 31),
        ("tank", "against fill", 5, 19),
        ("stability", "Nichols", 8, 600),
        ("campaign", "histograms: runs per bin", 8, 200),
    ];
    for (name, mark, lines, samples) in cases {
        let url = format!("http://{addr}/?example={name}");
        let dom = browse(browser.clone(), url, vec!["--dump-dom".into()]).await;
        assert_eq!(
            attribute(&dom, "plot", "data-state").as_deref(),
            Some("done"),
            "{name}: the plot did not appear; status `{}`",
            text(&dom, "status")
        );
        let points = polyline_points(&dom);
        assert!(
            points.len() >= lines,
            "{name}: {} lines drawn, at least {lines} expected",
            points.len()
        );
        // Data, not an empty frame: the longest line has a point a sample.
        let longest = points.iter().copied().max().unwrap_or(0);
        assert!(
            longest >= samples,
            "{name}: the longest line has {longest} points, {samples} expected"
        );
        assert!(dom.contains(mark), "{name}: the figure lacks `{mark}`");
        // The answer is shown, and offered for download.
        assert!(
            text(&dom, "status").contains("answered"),
            "{name}: {}",
            text(&dom, "status")
        );
        assert!(attribute(&dom, "download-json", "href").is_some_and(|h| h.starts_with("blob:")));
        if name == "campaign" {
            // A job followed to its end, its runs counted, and its table offered.
            assert_eq!(
                attribute(&dom, "plot", "data-progress").as_deref(),
                Some("24/24")
            );
            assert!(
                attribute(&dom, "download-parquet", "href").is_some_and(|h| h.starts_with("blob:"))
            );
            assert_eq!(attribute(&dom, "cancel", "hidden").as_deref(), Some(""));
        }
        assert_eq!(attribute(&dom, "problem", "hidden").as_deref(), Some(""));
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_names_an_unknown_example_and_the_ones_there_are() {
    let Some(browser) = chromium() else { return };
    let addr = start().await;
    let dom = browse(
        browser,
        format!("http://{addr}/?example=no-such-thing"),
        vec!["--dump-dom".into()],
    )
    .await;
    assert_eq!(
        attribute(&dom, "plot", "data-state").as_deref(),
        Some("error")
    );
    assert!(dom.contains("no example `no-such-thing`: the examples are lander"));
    assert!(attribute(&dom, "problem", "hidden").is_none());
}

/// A service started with `--token-file`: the page without a token shows the service's 401
/// and its token field; given one in the address (`#token=…`, a fragment, taken out of the
/// address at once and kept for the tab), it lists the examples and runs the one asked for with
/// the token on every request.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_sends_the_token_a_service_needs() {
    let Some(browser) = chromium() else { return };
    let token = "page-0123456789abcdef";
    let tokens = server::service::tokens::Tokens::parse(token).unwrap();
    let state = server::service::AppState::with_tokens(server::service::Config::default(), tokens);
    let addr = common::serve_state_on_loopback(state).await;
    let without = browse(
        browser.clone(),
        format!("http://{addr}/?example=tank"),
        vec!["--dump-dom".into()],
    )
    .await;
    assert_eq!(
        attribute(&without, "plot", "data-state").as_deref(),
        Some("error")
    );
    assert!(
        without.contains("401 — No valid token"),
        "the service's problem is shown"
    );
    assert!(
        attribute(&without, "token-row", "hidden").is_none(),
        "the token field is shown"
    );
    let with = browse(
        browser,
        format!("http://{addr}/?example=tank#token={token}"),
        vec!["--dump-dom".into()],
    )
    .await;
    assert_eq!(
        attribute(&with, "plot", "data-state").as_deref(),
        Some("done"),
        "status `{}`",
        text(&with, "status")
    );
    assert!(with.contains("against fill"));
    assert_eq!(attribute(&with, "token-row", "hidden").as_deref(), Some(""));
}

/// Writes the README's screenshot when blessed (it is looked at, not compared).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_readme_screenshot_is_the_page() {
    let Some(browser) = chromium() else { return };
    let path = root().join("docs/web-page.png");
    if std::env::var_os("SLOSHGEN_BLESS").is_none() {
        let png = std::fs::read(&path).expect("docs/web-page.png: SLOSHGEN_BLESS=1 writes it");
        assert_screenshot(&png);
        let page = std::fs::read_to_string(root().join("docs/service.md")).unwrap();
        assert!(page.contains("(web-page.png)"), "docs/service.md shows it");
        return;
    }
    let addr = start().await;
    browse(
        browser,
        format!("http://{addr}/?example=closed-loop"),
        vec![format!("--screenshot={}", path.display())],
    )
    .await;
    assert_screenshot(&std::fs::read(&path).expect("the screenshot was written"));
}

/// A screenshot of the page: a PNG (its signature and IHDR chunk), of Chromium's default window
/// or larger, with enough in it to be the page drawn (a blank or error page compresses to a few
/// kilobytes).
fn assert_screenshot(png: &[u8]) {
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "not a PNG");
    assert_eq!(&png[12..16], b"IHDR", "a PNG starts with its header chunk");
    let dimension = |at: usize| u32::from_be_bytes(png[at..at + 4].try_into().unwrap());
    let (width, height) = (dimension(16), dimension(20));
    assert!(width >= 800 && height >= 600, "{width}×{height}");
    assert!(
        png.len() > 30_000,
        "{} bytes: the page is not drawn",
        png.len()
    );
}
