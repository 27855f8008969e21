//! Command-line jobs. Each reads a document, runs `eom-core` and writes JSON (or CSV) to stdout or
//! a file; errors are one line on stderr and a non-zero exit code: 2 for an invalid document or
//! command line, 1 for anything else.

mod campaign;
pub mod cluster;
mod failure;
mod fmu;

use crate::service::{AppState, Config, Limits};
use anyhow::Context;
use clap::{Parser, Subcommand, ValueEnum};
use eom_core::analysis::compare::{self, CompareAnswer, CompareDocument};
use eom_core::analysis::danger::{self};
use eom_core::bundled::LANDER_TANKS;
use eom_core::document::scenario::Scenario;
use eom_core::eom::slosh;
use eom_core::solve::simulate::{SimulationResult, simulate};
pub use failure::Failure;
use std::io::{Read, Seek, Write};
use std::path::PathBuf;

/// `slosh`: full nonlinear propellant-slosh dynamics of a lunar lander.
#[derive(Debug, Parser)]
#[command(name = "slosh", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate a scenario (a file, `-` for stdin, or none for the bundled lander scenario).
    Simulate {
        /// Scenario document (JSON); `-` reads stdin; omitted: the bundled braking/pitch-over run.
        file: Option<String>,
        /// Output format; default `json` for a document, `summary` for the bundled scenario.
        #[arg(long, value_enum)]
        format: Option<Format>,
        /// Write the output to this file instead of stdout.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Also draw the time histories to this SVG file.
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// Compare model variants on one scenario (a compare document; none: the ablation of the
    /// bundled lander with tanks that `slosh simulate` runs, every fidelity term off in turn).
    Compare {
        /// Compare document (JSON); `-` reads stdin; omitted: the bundled ablation.
        file: Option<String>,
        /// `json` (the answer document, default) or `table` (a Markdown ranking table).
        #[arg(long, value_enum, default_value = "json")]
        format: CompareFormat,
        /// Write the output to this file instead of stdout.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Also draw the variants' time histories, overlaid, to this SVG file.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Draw each signed component on its own panel instead of the magnitudes (the lateral
        /// slosh force, which `|F|`'s axial part hides).
        #[arg(long)]
        components: bool,
    },
    /// Run a Monte Carlo campaign (a campaign document, docs/campaigns.md) on every core;
    /// `slosh monte-carlo merge PARTS…` joins the parts of a sharded campaign.
    #[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
    MonteCarlo {
        /// Joining the parts of a sharded campaign instead of running one.
        #[command(subcommand)]
        merge: Option<CampaignCommand>,
        /// Campaign document (JSON); `-` reads stdin.
        #[arg(required = true)]
        file: Option<String>,
        /// Threads (default: every core); the answer is the same whatever the number.
        #[arg(long)]
        threads: Option<usize>,
        /// Run only part K of N (`K/N`, 0 ≤ K < N) and write the part, for `merge`.
        #[arg(long)]
        shard: Option<String>,
        /// Write the answer (or the part) to this file instead of stdout.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Also draw the campaign (envelopes and histograms) as SVG to this file.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Also write the per-run table (index, status, failure, every input and metric) to
        /// this file: Apache Parquet (`.parquet`) or CSV (`.csv`).
        #[arg(long)]
        table: Option<PathBuf>,
        /// Write the runs' time histories (`output.histories`) to this Parquet file, a row
        /// group at a time as runs finish.
        #[arg(long)]
        histories: Option<PathBuf>,
    },
    /// Write an FMI 2.0 Co-Simulation FMU of a scenario's whole lander (its inputs, thrust and
    /// torque, are added to the scenario's profiles).
    Fmu {
        /// Scenario document (JSON); `-` reads stdin.
        file: String,
        /// The FMU to write.
        #[arg(short, long)]
        output: PathBuf,
        /// The sloshgen shared library to put in the FMU (default: `libslosh` beside this
        /// executable, as `cargo build --release -p eom-ffi` leaves it).
        #[arg(long)]
        library: Option<PathBuf>,
        /// The slosh effector alone: the host gives the vehicle's kinematics (`acceleration`,
        /// `omega_dot`, `omega`, `gravity`, `cg`), the FMU each mode's loads and motion.
        #[arg(long)]
        effector: bool,
    },
    /// Draw the time histories of a result document, or of a compare answer's variants
    /// (which must carry their results), as SVG.
    Plot {
        /// Result or compare answer (JSON); `-` reads stdin.
        file: String,
        /// The SVG file to write.
        #[arg(short, long)]
        output: PathBuf,
        /// A compare answer: each signed component on its own panel instead of the magnitudes.
        #[arg(long)]
        components: bool,
    },
    /// The slosh danger zone (a danger-zone document; none: the bundled lander with tanks that
    /// `slosh simulate` runs, at t = 0, pitch plane).
    DangerZone {
        /// Danger-zone document (JSON); `-` reads stdin; omitted: the bundled scenario.
        file: Option<String>,
        /// Also draw the zones and the sweep to this SVG file.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Write the answer to this file instead of stdout.
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// A tank's slosh parameters against fill (a tank document, docs/tanks.md; none: the bundled
    /// spherical tank).
    Tank {
        /// Tank document (JSON); `-` reads stdin; omitted: the bundled sphere.
        file: Option<String>,
        /// Also draw frequency, mass fractions and heights against fill to this SVG file.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Write the answer to this file instead of stdout.
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Frequency-domain stability of the slosh-coupled attitude loop: margins, slosh peaks,
    /// closed-loop eigenvalues and the linear model (a stability document, docs/stability.md;
    /// none: the bundled closed-loop lander at t = 12 s, the pitch loop).
    Stability {
        /// Stability document (JSON); `-` reads stdin; omitted: the bundled lander.
        file: Option<String>,
        /// Also draw Bode, Nichols (margins marked, slosh peaks labelled) and, with `times`,
        /// the margins against burn time, to this SVG file.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Write the answer to this file instead of stdout.
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// List the term catalogue and the compile-time variants (JSON).
    Terms,
    /// A complete example of a document, ready to run (`slosh example scenario | slosh simulate
    /// -`); `--comments` puts each field's description above it (for reading, not running).
    Example {
        /// Which document.
        #[arg(value_enum)]
        kind: crate::documents::Kind,
        /// Each field preceded by a `//` line saying what it is (JSON with comments).
        #[arg(long)]
        comments: bool,
    },
    /// The JSON Schema (2020-12) of a document, from the types that parse it.
    Schema {
        /// Which document.
        #[arg(value_enum)]
        kind: crate::documents::Kind,
    },
    /// Serve the HTTP API (simulate, compare, danger-zone, tank, monte-carlo jobs, terms, models,
    /// openapi.json, healthz).
    Serve(ServeArgs),
}

/// What `slosh monte-carlo` does besides running a campaign.
#[derive(Debug, Subcommand)]
pub enum CampaignCommand {
    /// Join the parts of a sharded campaign (`--shard K/N -o part-K.json`) into the answer the
    /// campaign gives on one machine, to the bit.
    Merge {
        /// The parts' files, in any order.
        #[arg(required = true)]
        parts: Vec<String>,
        /// Write the answer to this file instead of stdout.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Also draw the campaign (envelopes and histograms) as SVG to this file.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Also write the per-run table of every part's runs, in run order (`.parquet` or
        /// `.csv`).
        #[arg(long)]
        table: Option<PathBuf>,
        /// Also join the shards' history files (`--part-histories`) into this Parquet file, in
        /// run order.
        #[arg(long, requires = "part_histories")]
        histories: Option<PathBuf>,
        /// The shards' history files (`--shard K/N --histories FILE`), in any order.
        #[arg(long, num_args = 1.., requires = "histories")]
        part_histories: Vec<PathBuf>,
    },
    /// Write the cluster scripts (a Slurm job array, its merge job, a Kubernetes Indexed Job;
    /// docs/campaign-clusters.md) into a directory.
    Scripts {
        /// The directory (made if missing).
        dir: PathBuf,
    },
}

/// `slosh serve` options: where to listen, how much work at once, and the per-request limits.
#[derive(Debug, Clone, clap::Args)]
pub struct ServeArgs {
    /// Address to listen on (loopback by default).
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub addr: std::net::SocketAddr,
    /// Jobs computing at once (default: the core count).
    #[arg(long)]
    pub workers: Option<usize>,
    /// Jobs waiting for a worker beyond those (default: 4 × workers); more get 503.
    #[arg(long)]
    pub queue: Option<usize>,
    /// Largest request body (bytes).
    #[arg(long, default_value_t = Limits::default().body_bytes)]
    pub body_limit: usize,
    /// Most samples in one result.
    #[arg(long, default_value_t = Limits::default().max_samples)]
    pub max_samples: usize,
    /// Longest simulated duration (s).
    #[arg(long, default_value_t = Limits::default().max_duration)]
    pub max_duration: f64,
    /// Step budget of one integration.
    #[arg(long, default_value_t = Limits::default().max_steps)]
    pub max_steps: u64,
    /// Most variants in one compare request.
    #[arg(long, default_value_t = Limits::default().max_variants)]
    pub max_variants: usize,
    /// Most sweep points in one danger-zone request.
    #[arg(long, default_value_t = Limits::default().max_sweep_points)]
    pub max_sweep_points: usize,
    /// Most loop evaluations in one stability request (frequencies × times).
    #[arg(long, default_value_t = Limits::default().max_stability_points)]
    pub max_stability_points: usize,
    /// Deadline of one request, queueing included (s).
    #[arg(long, default_value_t = Limits::default().deadline_seconds)]
    pub deadline: f64,
    /// Work budget of one request: the bytes of results it may hold at once, estimated from the
    /// document before any work starts (samples × numbers per sample × results held).
    #[arg(long, default_value_t = Limits::default().max_result_bytes)]
    pub max_result_bytes: u64,
    /// Campaign jobs kept at once (queued, running, finished and not yet expired); more get 503.
    #[arg(long, default_value_t = Limits::default().max_jobs)]
    pub max_jobs: usize,
    /// Most runs in one campaign.
    #[arg(long, default_value_t = Limits::default().max_campaign_runs)]
    pub max_campaign_runs: usize,
    /// A running campaign's deadline (s).
    #[arg(long, default_value_t = Limits::default().campaign_deadline_seconds)]
    pub campaign_deadline: f64,
    /// Seconds a finished campaign job is kept before it is forgotten.
    #[arg(long, default_value_t = Limits::default().job_ttl_seconds)]
    pub job_ttl: f64,
    /// Connections open at once; one more is answered 503 and closed (default: 1024, or the
    /// descriptor limit less 64 when that is lower; never more than that).
    #[arg(long)]
    pub max_connections: Option<usize>,
    /// Seconds for a request's head to arrive, from the connection's opening or the end of the
    /// previous answer (silent sockets, slow heads and idle keep-alives close then).
    #[arg(long, default_value_t = Limits::default().header_timeout_seconds)]
    pub header_timeout: f64,
    /// Seconds for a request's body to arrive after its head (408 past them).
    #[arg(long, default_value_t = Limits::default().body_timeout_seconds)]
    pub body_timeout: f64,
    /// Seconds an answer's bytes may go untaken by the client before its connection ends.
    #[arg(long, default_value_t = Limits::default().send_timeout_seconds)]
    pub send_timeout: f64,
    /// Bytes of the answers rendered and not yet taken by their clients, all together; one more
    /// is answered 503.
    #[arg(long, default_value_t = Limits::default().max_unsent_bytes)]
    pub max_unsent_bytes: u64,
    /// A file of bearer tokens, one a line: every /v1 route then needs `Authorization: Bearer
    /// <token>`, and a campaign job is visible only to the token that made it.
    #[arg(long)]
    pub token_file: Option<std::path::PathBuf>,
    /// Campaign jobs kept at once for one token (with --token-file).
    #[arg(long, default_value_t = Limits::default().max_jobs_per_token)]
    pub max_jobs_per_token: usize,
}

impl ServeArgs {
    /// The service configuration these options ask for.
    pub fn config(&self) -> Result<Config, Failure> {
        let range = |what: &str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(Failure {
                    code: 2,
                    message: format!("--{what} must be between {lo} and {hi}, found {v}"),
                })
            }
        };
        // Each flag within what the service can honour: a deadline that a `Duration` holds,
        // counts the core's own limits allow, a budget that fits in memory.
        range("deadline", self.deadline, 1e-3, 86_400.0)?;
        range(
            "max-duration",
            self.max_duration,
            1e-3,
            eom_core::document::scenario::MAX_DURATION,
        )?;
        range("workers", self.workers.unwrap_or(1) as f64, 1.0, 1024.0)?;
        range("queue", self.queue.unwrap_or(0) as f64, 0.0, 65_536.0)?;
        range(
            "body-limit",
            self.body_limit as f64,
            1024.0,
            (1u64 << 30) as f64,
        )?;
        range(
            "max-samples",
            self.max_samples as f64,
            2.0,
            eom_core::document::scenario::MAX_SAMPLES as f64,
        )?;
        range("max-steps", self.max_steps as f64, 1.0, 1e9)?;
        range(
            "max-variants",
            self.max_variants as f64,
            1.0,
            eom_core::analysis::compare::MAX_VARIANTS as f64,
        )?;
        range(
            "max-sweep-points",
            self.max_sweep_points as f64,
            2.0,
            eom_core::analysis::danger::MAX_SWEEP_POINTS as f64,
        )?;
        range(
            "max-stability-points",
            self.max_stability_points as f64,
            2.0,
            (eom_core::analysis::stability::MAX_FREQUENCIES
                * (eom_core::analysis::stability::MAX_SLICES + 1)) as f64,
        )?;
        range(
            "max-result-bytes",
            self.max_result_bytes as f64,
            (1u64 << 20) as f64,
            (1u64 << 36) as f64,
        )?;
        range("max-jobs", self.max_jobs as f64, 1.0, 1024.0)?;
        range(
            "max-campaign-runs",
            self.max_campaign_runs as f64,
            1.0,
            eom_core::analysis::campaign::MAX_RUNS as f64,
        )?;
        range("campaign-deadline", self.campaign_deadline, 1e-3, 604_800.0)?;
        range("job-ttl", self.job_ttl, 1.0, 604_800.0)?;
        range("header-timeout", self.header_timeout, 0.01, 3_600.0)?;
        range("body-timeout", self.body_timeout, 0.01, 3_600.0)?;
        range("send-timeout", self.send_timeout, 0.01, 3_600.0)?;
        range(
            "max-unsent-bytes",
            self.max_unsent_bytes as f64,
            (1u64 << 20) as f64,
            (1u64 << 36) as f64,
        )?;
        range(
            "max-jobs-per-token",
            self.max_jobs_per_token as f64,
            1.0,
            self.max_jobs as f64,
        )?;
        let max_connections =
            self.max_connections(crate::service::connections::descriptor_limit())?;
        let defaults = Config::default();
        let workers = self.workers.unwrap_or(defaults.workers);
        Ok(Config {
            workers,
            queue: self.queue.unwrap_or(4 * workers),
            limits: Limits {
                body_bytes: self.body_limit,
                max_samples: self.max_samples,
                max_duration: self.max_duration,
                max_steps: self.max_steps,
                max_variants: self.max_variants,
                max_sweep_points: self.max_sweep_points,
                max_stability_points: self.max_stability_points,
                deadline_seconds: self.deadline,
                max_result_bytes: self.max_result_bytes,
                max_jobs: self.max_jobs,
                max_campaign_runs: self.max_campaign_runs,
                campaign_deadline_seconds: self.campaign_deadline,
                job_ttl_seconds: self.job_ttl,
                max_connections,
                header_timeout_seconds: self.header_timeout,
                body_timeout_seconds: self.body_timeout,
                send_timeout_seconds: self.send_timeout,
                max_unsent_bytes: self.max_unsent_bytes,
                max_jobs_per_token: self.max_jobs_per_token,
            },
        })
    }

    /// The tokens of `--token-file`, if given: exit 2 naming the flag and the file's fault.
    pub fn tokens(&self) -> Result<Option<crate::service::tokens::Tokens>, Failure> {
        let Some(path) = &self.token_file else {
            return Ok(None);
        };
        let fail = |why: String| Failure {
            code: 2,
            message: format!("--token-file {}: {why}", path.display()),
        };
        let text = std::fs::read_to_string(path).map_err(|e| fail(e.to_string()))?;
        crate::service::tokens::Tokens::parse(&text)
            .map(Some)
            .map_err(fail)
    }

    /// `--max-connections`, or its default, below the process's descriptor limit
    /// (`descriptors`, when known) less [`crate::service::connections::RESERVED_DESCRIPTORS`]:
    /// a service out of descriptors cannot even answer `/healthz`.
    pub fn max_connections(&self, descriptors: Option<u64>) -> Result<usize, Failure> {
        use crate::service::connections::RESERVED_DESCRIPTORS;
        let most = descriptors.map_or(65_536, |d| {
            d.saturating_sub(RESERVED_DESCRIPTORS).min(65_536)
        });
        let fail = |message: String| Failure { code: 2, message };
        if most == 0 {
            return Err(fail(format!(
                "--max-connections: the descriptor limit ({}) leaves no room for connections beside the {RESERVED_DESCRIPTORS} the service keeps; raise it (ulimit -n)",
                descriptors.unwrap_or(0)
            )));
        }
        match self.max_connections {
            None => Ok(Limits::default().max_connections.min(most as usize)),
            Some(n) if (1..=most as usize).contains(&n) => Ok(n),
            Some(n) => Err(fail(format!(
                "--max-connections must be between 1 and {most} (the descriptor limit less {RESERVED_DESCRIPTORS}), found {n}"
            ))),
        }
    }
}

/// Output formats of `compare`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CompareFormat {
    /// The answer document.
    Json,
    /// A Markdown table of the variants, largest difference first.
    Table,
}

/// Output formats of `simulate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// The result document.
    Json,
    /// One row per sample.
    Csv,
    /// A short human summary.
    Summary,
}

/// The ablation table of a compare answer (Markdown): each variant's largest relative
/// difference from the baseline, ranked.
pub fn ablation_table(answer: &CompareAnswer) -> String {
    let mut s = String::from(
        "| rank | variant | score | rates | attitude | slosh displacement (worst mode) | slosh moment about c0 (worst mode) |\n|---|---|---|---|---|---|---|\n",
    );
    for (rank, label) in answer.ranking.iter().enumerate() {
        let Some(v) = answer.variants.iter().find(|v| &v.label == label) else {
            continue;
        };
        let d = &v.differences;
        let worst = |f: &dyn Fn(&eom_core::analysis::compare::SloshDifference) -> f64| {
            d.slosh.iter().map(f).fold(0.0, f64::max)
        };
        s.push_str(&format!(
            "| {} | {} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} |\n",
            rank + 1,
            v.label,
            v.score,
            d.rates.max_relative,
            d.attitude.max_relative,
            worst(&|x| x.displacement.max_relative),
            worst(&|x| x.moment.max_relative),
        ));
    }
    s
}

fn write_json<T: serde::Serialize>(output: Option<&PathBuf>, value: &T) -> anyhow::Result<()> {
    write_output(output, |w| {
        serde_json::to_writer(&mut *w, value).map_err(std::io::Error::other)?;
        writeln!(w)
    })
}

fn read_input(file: &str) -> anyhow::Result<String> {
    if file == "-" {
        let mut s = String::new();
        std::io::stdin()
            .read_to_string(&mut s)
            .context("reading stdin")?;
        Ok(s)
    } else {
        std::fs::read_to_string(file).with_context(|| format!("reading {file}"))
    }
}

/// Bytes the output is streamed in: small enough to stay in the cache and never fault in fresh
/// pages, large enough that a multi-megabyte result takes a few dozen `write` calls.
const OUTPUT_CHUNK: usize = 64 * 1024;

/// Where the output is streamed: a [`OUTPUT_CHUNK`] buffer in front of the file or stdout.
/// Concrete, so that the many small writes of the JSON formatter are inlined copies into the
/// buffer; only a full buffer goes through the trait object.
type Sink<'a> = std::io::BufWriter<Box<dyn Write + 'a>>;

/// Streams the output through a [`Sink`]: to `output`, or to stdout.
///
/// Streamed, not rendered whole first: a fresh buffer the size of the document faults in one
/// page per 4 KiB on first touch — about 700 faults for the 2 MB three-tank result with the
/// buffer's doubling growth, ~2 µs each on this project's machines, which cost more than
/// formatting the numbers.
///
/// A file is overwritten in place and then cut to the new length instead of being truncated
/// first: on these machines (ext4 with `discard`) truncating a freshly written multi-megabyte
/// file costs ~2 ms, more than writing it. If rendering or writing fails, the file is emptied,
/// so it never holds a mix of the old and the new document.
fn write_output(
    output: Option<&PathBuf>,
    render: impl FnOnce(&mut Sink<'_>) -> std::io::Result<()>,
) -> anyhow::Result<()> {
    match output {
        Some(path) => {
            let file = std::fs::OpenOptions::new()
                .write(true)
                .create(true)
                .truncate(false)
                .open(path)
                .with_context(|| format!("creating {}", path.display()))?;
            let regular = file
                .metadata()
                .with_context(|| format!("inspecting {}", path.display()))?
                .is_file();
            let mut w: Sink<'_> = std::io::BufWriter::with_capacity(OUTPUT_CHUNK, Box::new(&file));
            let written = render(&mut w).and_then(|()| w.flush()).and_then(|()| {
                if regular {
                    // Written from the start, so the position is the new length.
                    file.set_len((&file).stream_position()?)
                } else {
                    Ok(())
                }
            });
            // Whatever is still buffered after a failure is dropped, not written after the cut.
            drop(w.into_parts());
            if written.is_err() && regular {
                let _ = file.set_len(0);
            }
            written.with_context(|| format!("writing {}", path.display()))
        }
        None => {
            let mut w: Sink<'_> =
                std::io::BufWriter::with_capacity(OUTPUT_CHUNK, Box::new(std::io::stdout().lock()));
            render(&mut w)
                .and_then(|()| w.flush())
                .context("writing stdout")
        }
    }
}

/// The drawing style the `--components` flag asks for.
fn style(components: bool) -> crate::render::history::Style {
    if components {
        crate::render::history::Style::Components
    } else {
        crate::render::history::Style::Magnitudes
    }
}

/// Draws time histories to an SVG file.
fn write_history(
    path: &std::path::Path,
    results: &[(&str, &SimulationResult)],
) -> Result<(), Failure> {
    let style = crate::render::history::Style::Magnitudes;
    write_plot(path, crate::render::history::history_svg(results, style))?;
    Ok(())
}

/// The human summary of a run.
pub fn summary_text(scenario: &Scenario, result: &SimulationResult) -> String {
    let mut s = String::new();
    let name = scenario.name.as_deref().unwrap_or("(unnamed)");
    let duration = result.t.last().copied().unwrap_or(0.0);
    s.push_str(&format!(
        "scenario {name}: {duration} s, {} samples\n",
        result.t.len()
    ));
    if let Some(sum) = &result.summary {
        s.push_str(&format!(
            "model {} ({} terms on), {}: {} steps, {} rejected, {} evaluations\n",
            sum.variant,
            sum.terms.len(),
            sum.method,
            sum.steps,
            sum.rejected,
            sum.evaluations
        ));
        for (j, (mode, peak)) in scenario
            .slosh
            .iter()
            .zip(&sum.peak_displacement)
            .enumerate()
        {
            let kind = match mode {
                eom_core::document::scenario::SloshMode::Msd { .. } => "msd",
                eom_core::document::scenario::SloshMode::Pendulum { .. } => "pendulum",
                eom_core::document::scenario::SloshMode::Mode { .. } => "mode",
            };
            s.push_str(&format!("slosh {j} ({kind}): peak slosh {:.4} m\n", peak));
        }
        let first_tank = scenario.slosh.len();
        for (i, (entry, track)) in scenario.tanks.iter().zip(&result.tanks).enumerate() {
            let first = track.modes.first();
            let peak = sum
                .peak_displacement
                .get(first_tank + scenario.tanks[..i].iter().map(|t| t.modes).sum::<usize>())
                .copied()
                .unwrap_or(0.0);
            let shape = match entry.shape {
                eom_core::document::tank::Shape::Cylinder { .. } => "cylinder",
                eom_core::document::tank::Shape::Sphere { .. } => "sphere",
                eom_core::document::tank::Shape::Capsule { .. } => "capsule",
                eom_core::document::tank::Shape::Profile { .. } => "profile",
            };
            let analogy = match entry.analogy {
                eom_core::document::tank::TankAnalogy::Msd => "msd",
                eom_core::document::tank::TankAnalogy::Pendulum => "pendulum",
            };
            let (m0, m1) = (
                track.liquid_mass.first().copied().unwrap_or(0.0),
                track.liquid_mass.last().copied().unwrap_or(0.0),
            );
            let (w0, w1) = first.map_or((0.0, 0.0), |m| {
                (
                    m.frequency.first().copied().unwrap_or(0.0),
                    m.frequency.last().copied().unwrap_or(0.0),
                )
            });
            s.push_str(&format!(
                "tank {} ({shape}, {analogy}): peak slosh {peak:.4} m; liquid {m0:.1} → {m1:.1} kg ({:.1} kg used); mode 1 at {w0:.3} → {w1:.3} rad/s\n",
                track.name,
                m0 - m1
            ));
        }
        s.push_str(&format!("peak rate {:.4} rad/s\n", sum.peak_rate));
        if let Some(err) = result
            .attitude_error
            .iter()
            .map(|e| (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt())
            .reduce(f64::max)
        {
            let gimbal = result
                .gimbal
                .iter()
                .map(|g| g[0].abs().max(g[1].abs()))
                .fold(0.0, f64::max);
            s.push_str(&format!(
                "control: peak attitude error {err:.4} rad, peak gimbal angle {gimbal:.4} rad\n"
            ));
        }
        if let Some(rcs) = &sum.rcs {
            for (axis, k) in ["roll", "pitch", "yaw"].iter().zip(0..3) {
                if rcs.firings[k] > 0 {
                    s.push_str(&format!(
                        "rcs {axis}: {} firings, {:.2} s on, {:.1} N·m·s\n",
                        rcs.firings[k], rcs.on_time[k], rcs.impulse[k]
                    ));
                }
            }
        }
        let e0 = result.energy.first().copied().unwrap_or(0.0);
        s.push_str(&format!(
            "energy about the CG: {e0:.3} J at start, change {:+.3} J (thrust, torque and damping do work)\n",
            sum.energy_change
        ));
    }
    s
}

/// The campaign's title: its scenario's name.
fn campaign_name(doc: &eom_core::analysis::campaign::CampaignDocument) -> String {
    doc.scenario
        .get("name")
        .and_then(|n| n.as_str())
        .unwrap_or("campaign")
        .to_string()
}

/// Writes a drawn answer (`--plot`) to `path`.
fn write_plot(path: &std::path::Path, svg: Result<String, String>) -> anyhow::Result<()> {
    let svg = svg.map_err(|e| anyhow::anyhow!("drawing the plot: {e}"))?;
    std::fs::write(path, svg).with_context(|| format!("writing {}", path.display()))
}

/// Writes a campaign's picture.
fn write_campaign_plot(
    path: &std::path::Path,
    answer: &eom_core::analysis::campaign::CampaignAnswer,
    title: &str,
) -> Result<(), Failure> {
    let svg = crate::render::campaign::campaign_svg(answer, title).map_err(Failure::invalid)?;
    std::fs::write(path, svg).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Runs one command.
pub fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Simulate {
            file,
            format,
            output,
            plot,
        } => {
            let (text, default_format) = match file.as_deref() {
                Some(f) => (read_input(f)?, Format::Json),
                None => (LANDER_TANKS.to_string(), Format::Summary),
            };
            let scenario = Scenario::from_json(&text)?;
            let system = scenario.validate()?;
            let mut result = simulate(&system, None)?;
            result.name = scenario.name.clone();
            let format = format.unwrap_or(default_format);
            write_output(output.as_ref(), |w| match format {
                Format::Json => {
                    crate::render::write_result(&mut *w, &result)?;
                    writeln!(w)
                }
                Format::Csv => w.write_all(result.to_csv().as_bytes()),
                Format::Summary => w.write_all(summary_text(&scenario, &result).as_bytes()),
            })?;
            if let Some(path) = plot {
                write_history(&path, &[("result", &result)])?;
            }
            Ok(())
        }
        Command::MonteCarlo {
            merge:
                Some(CampaignCommand::Merge {
                    parts,
                    output,
                    plot,
                    table,
                    histories,
                    part_histories,
                }),
            ..
        } => campaign::merge(
            &parts,
            &part_histories,
            campaign::Outputs {
                answer: output.as_ref(),
                table: table.as_deref(),
                histories: histories.as_deref(),
                plot: plot.as_deref(),
            },
        ),
        Command::MonteCarlo {
            merge: Some(CampaignCommand::Scripts { dir }),
            ..
        } => campaign::scripts(&dir),
        Command::MonteCarlo {
            merge: None,
            file,
            threads,
            shard,
            output,
            plot,
            table,
            histories,
        } => {
            let Some(file) = file else {
                return Err(Failure::invalid(
                    "monte-carlo: give a campaign document, or `merge` and its parts".into(),
                ));
            };
            campaign::run(
                &file,
                threads,
                shard.as_deref(),
                campaign::Outputs {
                    answer: output.as_ref(),
                    table: table.as_deref(),
                    histories: histories.as_deref(),
                    plot: plot.as_deref(),
                },
            )
        }
        Command::Fmu {
            file,
            output,
            library,
            effector,
        } => fmu::write(
            &read_input(&file)?,
            &output,
            library.as_deref(),
            if effector {
                eom_core::solve::fmu::FmuKind::Effector
            } else {
                eom_core::solve::fmu::FmuKind::Lander
            },
        ),
        Command::Plot {
            file,
            output,
            components,
        } => {
            let value: serde_json::Value = serde_json::from_str(&read_input(&file)?)
                .map_err(|e| Failure::invalid(format!("{file}: not JSON: {e}")))?;
            if value.get("statistics").is_some() && value.get("failures").is_some() {
                let answer: eom_core::analysis::campaign::CampaignAnswer =
                    serde_json::from_value(value).map_err(|e| {
                        Failure::invalid(format!("{file}: not a campaign answer: {e}"))
                    })?;
                write_campaign_plot(&output, &answer, "campaign")?;
            } else if value.get("variants").is_some() {
                let answer: CompareAnswer = serde_json::from_value(value)
                    .map_err(|e| Failure::invalid(format!("{file}: not a compare answer: {e}")))?;
                let svg = crate::render::history::compare_svg(&answer, style(components))
                    .map_err(|e| Failure::invalid(format!("{file}: {e}")))?;
                std::fs::write(&output, svg)
                    .with_context(|| format!("writing {}", output.display()))?;
            } else {
                let result: SimulationResult = serde_json::from_value(value)
                    .map_err(|e| Failure::invalid(format!("{file}: not a result document: {e}")))?;
                write_history(&output, &[("result", &result)])?;
            }
            Ok(())
        }
        Command::Compare {
            file,
            format,
            output,
            plot,
            components,
        } => {
            let mut doc = match file.as_deref() {
                Some(f) => CompareDocument::from_json(&read_input(f)?)?,
                None => compare::ablation(&Scenario::from_json(LANDER_TANKS)?),
            };
            // A plot needs the results; the answer keeps them only if it was asked to.
            let asked = doc.output_choice().0;
            if plot.is_some() {
                doc.output
                    .get_or_insert(compare::CompareOutput {
                        results: true,
                        interval: None,
                    })
                    .results = true;
            }
            let mut answer = compare::compare(&doc, None)?;
            if let Some(path) = plot {
                let svg = crate::render::history::compare_svg(&answer, style(components));
                write_plot(&path, svg)?;
            }
            if !asked {
                answer.variants.iter_mut().for_each(|v| v.result = None);
            }
            match format {
                CompareFormat::Json => write_json(output.as_ref(), &answer)?,
                CompareFormat::Table => write_output(output.as_ref(), |w| {
                    w.write_all(ablation_table(&answer).as_bytes())
                })?,
            }
            Ok(())
        }
        Command::DangerZone { file, plot, output } => {
            let text = match file.as_deref() {
                Some(f) => read_input(f)?,
                None => {
                    format!(r#"{{"scenario": {LANDER_TANKS}, "time": 0, "plane": "pitch"}}"#)
                }
            };
            let answer = danger::danger_zone_json(&text, None)?;
            if let Some(path) = plot {
                write_plot(&path, crate::render::danger::danger_zone_svg(&answer))?;
            }
            write_json(output.as_ref(), &answer)?;
            Ok(())
        }
        Command::Stability { file, plot, output } => {
            let text = match file.as_deref() {
                Some(f) => read_input(f)?,
                None => format!(
                    r#"{{"scenario": {}, "time": 12, "loop": "pitch"}}"#,
                    eom_core::bundled::LANDER_CLOSED_LOOP
                ),
            };
            let answer = eom_core::analysis::stability::stability_json(&text, None)?;
            if let Some(path) = plot {
                write_plot(&path, crate::render::stability::stability_svg(&answer))?;
            }
            write_json(output.as_ref(), &answer)?;
            Ok(())
        }
        Command::Tank { file, plot, output } => {
            let text = match file.as_deref() {
                Some(f) => read_input(f)?,
                None => eom_core::bundled::TANK_SPHERE.to_string(),
            };
            let answer = eom_core::analysis::tank::tank_json(&text, None)?;
            if let Some(path) = plot {
                let title = match file.as_deref() {
                    Some(f) if f != "-" => format!("{f}: slosh parameters against fill"),
                    _ => "slosh parameters against fill".to_string(),
                };
                write_plot(&path, crate::render::tank::tank_svg(&answer, &title))?;
            }
            write_json(output.as_ref(), &answer)?;
            Ok(())
        }
        Command::Serve(args) => {
            let config = args.config()?;
            let tokens = args.tokens()?;
            tracing_subscriber::fmt()
                .with_env_filter(
                    tracing_subscriber::EnvFilter::try_from_default_env()
                        .unwrap_or_else(|_| "info".into()),
                )
                .with_writer(std::io::stderr)
                .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
                .init();
            let runtime = tokio::runtime::Builder::new_multi_thread()
                .enable_all()
                .build()
                .context("starting the async runtime")?;
            runtime.block_on(async move {
                let listener = tokio::net::TcpListener::bind(args.addr)
                    .await
                    .with_context(|| format!("binding {}", args.addr))?;
                let addr = listener.local_addr().context("reading the bound address")?;
                tracing::info!(%addr, workers = config.workers, queue = config.queue, "listening on http://{addr}");
                let state = match tokens {
                    Some(tokens) => AppState::with_tokens(config, tokens),
                    None => AppState::new(config),
                };
                crate::service::serve(listener, state, crate::service::shutdown_signal())
                    .await
                    .context("serving")?;
                Ok::<(), anyhow::Error>(())
            })?;
            Ok(())
        }
        Command::Example { kind, comments } => {
            let text = if comments {
                crate::schema::commented(kind)
            } else {
                // A `Value` always serialises.
                serde_json::to_string_pretty(&kind.example()).unwrap_or_default() + "\n"
            };
            write_output(None, |w| w.write_all(text.as_bytes()))?;
            Ok(())
        }
        Command::Schema { kind } => {
            let text =
                serde_json::to_string_pretty(&crate::schema::of(kind)).unwrap_or_default() + "\n";
            write_output(None, |w| w.write_all(text.as_bytes()))?;
            Ok(())
        }
        Command::Terms => {
            let doc = serde_json::json!({
                "model": slosh::MODEL_NAME,
                "terms": slosh::TERMS,
                "variants": slosh::VARIANTS,
            });
            write_output(None, |w| {
                serde_json::to_writer_pretty(&mut *w, &doc).map_err(std::io::Error::other)?;
                writeln!(w)
            })?;
            Ok(())
        }
    }
}
