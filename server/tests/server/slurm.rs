//! The documented Slurm job array run for real: a single-node Slurm cluster (munged,
//! slurmctld and slurmd on loopback, from Debian's `munge` and `slurm-wlm`; `.ci/run` installs
//! them) started by the test in a directory of its own, the campaign submitted with the very
//! scripts `docs/cluster/` holds (`sbatch --array=0-3 slurm-array.sh campaign.json 4`, then
//! `slurm-merge.sh` after them), and the merged answer and table equal to the single-machine
//! ones to the bit. Then a lost shard: its task cancelled before it runs, the merge fails
//! naming its runs and the shard to run again, the one shard re-submitted alone gives the same
//! bits, and the merge succeeds. Every process the test started is stopped when it ends.

use crate::common::{required, root};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The daemons and the directory, stopped and removed when dropped (also on a failure).
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
    daemons: Vec<Child>,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = self.command("scancel").arg("--user=root").status();
        // slurmd first (it ends its job steps), then the controller, then munged.
        for child in self.daemons.iter_mut().rev() {
            let _ = Command::new("kill")
                .args(["-TERM", &child.id().to_string()])
                .status();
            let deadline = Instant::now() + Duration::from_secs(10);
            while child.try_wait().ok().flatten().is_none() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = child.kill();
            let _ = child.wait();
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// A loopback port free now.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

impl Cluster {
    /// A Slurm command of this cluster.
    fn command(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    /// Starts munged, slurmctld and slurmd, and waits for the node to be idle.
    fn start() -> Cluster {
        let dir = std::env::temp_dir().join(format!("slosh-slurm-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        for sub in ["run", "state", "spool", "log", "work"] {
            std::fs::create_dir_all(dir.join(sub)).unwrap();
        }
        let host = String::from_utf8(Command::new("hostname").arg("-s").output().unwrap().stdout)
            .unwrap()
            .trim()
            .to_string();
        let path = |p: &str| dir.join(p).to_str().unwrap().to_string();
        let mut cluster = Cluster {
            conf: dir.join("slurm.conf"),
            dir: dir.clone(),
            daemons: Vec::new(),
        };
        // munge: a key of the test's own, on a socket of its own.
        let key: Vec<u8> = (0..1024).map(|i| (i * 7919 % 251) as u8 ^ 0x5a).collect();
        std::fs::write(dir.join("munge.key"), key).unwrap();
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(
            dir.join("munge.key"),
            std::fs::Permissions::from_mode(0o600),
        )
        .unwrap();
        std::fs::set_permissions(dir.join("run"), std::fs::Permissions::from_mode(0o755)).unwrap();
        let socket = path("run/munge.sock");
        let log = |name: &str| std::fs::File::create(dir.join("log").join(name)).unwrap();
        cluster.daemons.push(
            Command::new("munged")
                .args(["-F", "-f"])
                .arg(format!("--key-file={}", path("munge.key")))
                .arg(format!("--socket={socket}"))
                .arg(format!("--pid-file={}", path("run/munged.pid")))
                .arg(format!("--seed-file={}", path("run/munged.seed")))
                .arg(format!("--log-file={}", path("log/munged.log")))
                .stdout(log("munged.out"))
                .stderr(log("munged.err"))
                .spawn()
                .expect("munged starts"),
        );
        wait_for("munged's socket", Duration::from_secs(10), || {
            Path::new(&socket).exists()
        });
        let conf = format!(
            "ClusterName=slosh-test
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={ctld}
SlurmdPort={slurmd}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket={socket}
CredType=cred/munge
StateSaveLocation={state}
SlurmdSpoolDir={spool}
SlurmctldPidFile={run}/slurmctld.pid
SlurmdPidFile={run}/slurmd.pid
SlurmctldLogFile={logs}/slurmctld.log
SlurmdLogFile={logs}/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/builtin
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SwitchType=switch/none
NodeName={host} NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
",
            ctld = free_port(),
            slurmd = free_port(),
            state = path("state"),
            spool = path("spool"),
            run = path("run"),
            logs = path("log"),
        );
        std::fs::write(&cluster.conf, conf).unwrap();
        for (daemon, extra) in [
            ("slurmctld", vec!["-i"]),
            ("slurmd", vec!["-N", host.as_str()]),
        ] {
            let child = cluster
                .command(daemon)
                .arg("-D")
                .args(extra)
                .stdout(log(&format!("{daemon}.out")))
                .stderr(log(&format!("{daemon}.err")))
                .spawn()
                .unwrap_or_else(|e| panic!("{daemon} starts: {e}"));
            cluster.daemons.push(child);
        }
        wait_for("the node to be idle", Duration::from_secs(60), || {
            let out = cluster.command("sinfo").args(["-h", "-o", "%t"]).output();
            out.is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "idle")
        });
        cluster
    }

    /// `sbatch --parsable ARGS` in the work directory, with `slosh` the one under test; the
    /// job's id.
    fn sbatch(&self, args: &[&str]) -> String {
        let out = self
            .command("sbatch")
            .arg("--parsable")
            .args(args)
            .current_dir(self.dir.join("work"))
            .env("SLOSH", env!("CARGO_BIN_EXE_slosh"))
            .stderr(Stdio::inherit())
            .output()
            .unwrap();
        assert!(out.status.success(), "sbatch {args:?}");
        String::from_utf8(out.stdout).unwrap().trim().to_string()
    }

    /// Waits until no job of the cluster is queued or running.
    fn drain(&self) {
        wait_for("the jobs to end", Duration::from_secs(180), || {
            let out = self
                .command("squeue")
                .args(["-h", "-o", "%i"])
                .output()
                .unwrap();
            String::from_utf8_lossy(&out.stdout).trim().is_empty()
        });
    }

    fn work(&self, name: &str) -> PathBuf {
        self.dir.join("work").join(name)
    }
}

/// Polls `ready` every 100 ms until it holds, or fails after `limit` naming `what`.
fn wait_for(what: &str, limit: Duration, mut ready: impl FnMut() -> bool) {
    let start = Instant::now();
    while !ready() {
        assert!(start.elapsed() < limit, "waited {limit:?} for {what}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn the_documented_slurm_array_runs_merges_and_reruns_a_lost_shard() {
    let installed = ["munged", "slurmctld", "slurmd", "sbatch"].iter().all(|p| {
        Command::new("sh")
            .args(["-c", &format!("command -v {p}")])
            .output()
            .is_ok_and(|o| o.status.success())
    });
    if required(
        installed,
        Path::new("/usr/sbin/slurmctld"),
        "Slurm (slurm-wlm, munge)",
    )
    .is_none()
    {
        return;
    }
    let cluster = Cluster::start();
    let mut doc = crate::tables::campaign();
    doc["output"].as_object_mut().unwrap().remove("histories");
    std::fs::write(cluster.work("campaign.json"), doc.to_string()).unwrap();
    let scripts = root().join("docs/cluster");
    let (array, merge) = (
        scripts.join("slurm-array.sh"),
        scripts.join("slurm-merge.sh"),
    );
    let (array, merge) = (array.to_str().unwrap(), merge.to_str().unwrap());

    // The single-machine answer and table.
    let single = crate::cli::slosh(
        &[
            "monte-carlo",
            cluster.work("campaign.json").to_str().unwrap(),
            "--table",
            cluster.work("single-runs.parquet").to_str().unwrap(),
        ],
        None,
    );
    assert!(single.status.success());
    let single_table = std::fs::read(cluster.work("single-runs.parquet")).unwrap();

    // The array, and the merge after it.
    let job = cluster.sbatch(&["--array=0-3", array, "campaign.json", "4"]);
    cluster.sbatch(&[&format!("--dependency=afterany:{job}"), merge]);
    cluster.drain();
    let answer = std::fs::read(cluster.work("answer.json")).unwrap();
    assert!(
        answer == single.stdout,
        "the merged answer is the single machine's"
    );
    assert!(std::fs::read(cluster.work("answer-runs.parquet")).unwrap() == single_table);
    let first = std::fs::read(cluster.work("parts/part-2.json")).unwrap();

    // Shard 2 lost: the array held, its task cancelled, the rest released.
    for f in ["answer.json", "answer-runs.parquet"] {
        std::fs::remove_file(cluster.work(f)).unwrap();
    }
    std::fs::remove_dir_all(cluster.work("parts")).unwrap();
    let job = cluster.sbatch(&["--hold", "--array=0-3", array, "campaign.json", "4"]);
    let status = |mut c: Command| assert!(c.status().unwrap().success());
    let mut cancel = cluster.command("scancel");
    cancel.arg(format!("{job}_2"));
    status(cancel);
    let mut release = cluster.command("scontrol");
    release.args(["release", &job]);
    status(release);
    let merge_job = cluster.sbatch(&[&format!("--dependency=afterany:{job}"), merge]);
    cluster.drain();
    assert!(!cluster.work("answer.json").exists());
    assert!(!cluster.work("parts/part-2.json").exists());
    let said =
        std::fs::read_to_string(cluster.work(&format!("slosh-merge-{merge_job}.out"))).unwrap();
    assert!(
        said.contains("runs 4-5 are missing (shard 2/4 not given): run `--shard 2/4` again"),
        "{said}"
    );

    // The one shard again, alone: the same bits; then the merge.
    cluster.sbatch(&["--array=2", array, "campaign.json", "4"]);
    cluster.drain();
    assert!(std::fs::read(cluster.work("parts/part-2.json")).unwrap() == first);
    cluster.sbatch(&[merge]);
    cluster.drain();
    assert!(std::fs::read(cluster.work("answer.json")).unwrap() == single.stdout);
    assert!(std::fs::read(cluster.work("answer-runs.parquet")).unwrap() == single_table);
}
