//! `plenosim slurm render` and `plenosim reproduce --slurm`: the work as Slurm jobs.
//!
//! plenosim uses Slurm as it is, through `sbatch`, `squeue` and `scontrol` (nothing of Slurm is
//! linked; the library does not know about it). Each command writes its batch scripts into a
//! directory (`OUT.slurm/` beside a render's output, `DIR/slurm/` for reproduce) and, unless
//! `--dry-run`, submits:
//! - a **job array** (one task per shard of the render, `render --shard K/N --resume`; for
//!   reproduce, one task per setup × measurement image, `reproduce --image SETUP:K`, then after it
//!   a second array with one task per setup, `reproduce --setup NAME`, both filling the shared
//!   cache). A task that fails is retried once in place (from its checkpoint or the cache); a
//!   failed first attempt leaves `retried/TASK` (named as retried when the retry succeeds), a
//!   second failure `failed/TASK` and a non-zero exit;
//! - an **`afterok`** job on the last array (`merge` of the shards, or the whole `reproduce` that
//!   then loads every setup from the cache and writes REPORT.md); every dependency has
//!   `--kill-on-invalid-dep=yes`, so a failed task cancels the jobs after it instead of leaving
//!   them pending forever.
//!
//! Then it prints the job ids and polls `squeue` with a progress bar until both jobs have left the
//! queue (`--no-wait`: return at once), reads the tasks' final states with `scontrol show job`
//! (no accounting database needed) and names any failed task with its log. Rerunning the same
//! command resumes: finished shards (their EXR present, with the same inputs hash) are not
//! submitted again, unfinished ones continue from their checkpoints, reproduce's setups load from
//! the cache. The nodes must see the same file system paths as the submitting host (all paths in
//! the scripts are absolute) and run the same `plenosim` binary.
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use plenosim::render::{output::sidecar_path, Job, JobSettings, SceneChoice, Shard};

use crate::render::RenderArgs;

/// Slurm options shared by `slurm render` and `reproduce --slurm`.
#[derive(Args, Clone, Debug, Default)]
pub struct SlurmOptions {
    /// Slurm partition (`sbatch --partition`); default: the cluster's default partition.
    #[arg(long)]
    pub partition: Option<String>,
    /// Time limit per task (`sbatch --time`, e.g. `02:00:00`).
    #[arg(long)]
    pub time: Option<String>,
    /// CPUs per task (`sbatch --cpus-per-task`; each task renders with that many threads).
    #[arg(long)]
    pub cpus: Option<u32>,
    /// Extra sbatch option for every job (repeatable), e.g. `--sbatch-arg=--account=lab`.
    #[arg(long = "sbatch-arg", value_name = "OPTION", allow_hyphen_values = true)]
    pub sbatch_args: Vec<String>,
    /// Write the scripts (and print how to submit them) without submitting.
    #[arg(long)]
    pub dry_run: bool,
    /// Submit and print the job ids, then return without waiting.
    #[arg(long)]
    pub no_wait: bool,
    /// The plenosim executable the jobs run (default: this one). For nodes that see the binary
    /// under another path, or a wrapper script that sets up the node's environment and then runs
    /// plenosim with the arguments it is given.
    #[arg(long, value_name = "PATH")]
    pub plenosim_bin: Option<PathBuf>,
}

/// Arguments of `plenosim slurm render`.
#[derive(Args)]
pub struct SlurmRenderArgs {
    /// Number of shards (array tasks); the output is merged from them.
    #[arg(long)]
    pub shards: u32,
    #[command(flatten)]
    pub slurm: SlurmOptions,
    #[command(flatten)]
    pub render: RenderArgs,
}

/// `plenosim slurm …`.
#[derive(clap::Subcommand)]
pub enum SlurmCommand {
    /// Render in N shards as a Slurm job array, then merge them in an `afterok` job.
    Render(SlurmRenderArgs),
}

/// Runs a `plenosim slurm` subcommand.
pub fn run(cmd: SlurmCommand) -> anyhow::Result<()> {
    match cmd {
        SlurmCommand::Render(args) => render(args),
    }
}

/// Absolute form of a path (not resolving links; the file need not exist).
fn abs(p: &Path) -> anyhow::Result<PathBuf> {
    std::path::absolute(p).with_context(|| format!("{}: cannot make absolute", p.display()))
}

/// Single-quoted for bash.
fn sh(s: impl AsRef<std::ffi::OsStr>) -> String {
    let s = s.as_ref().to_string_lossy();
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-=:,+@%".contains(c))
    {
        return s.into_owned();
    }
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn sh_join(args: &[String]) -> String {
    args.iter().map(sh).collect::<Vec<_>>().join(" ")
}

/// `#SBATCH` header lines.
fn header(name: &str, log: &Path, opts: &SlurmOptions, array: Option<&str>) -> String {
    let mut s = String::from("#!/bin/bash\n");
    let _ = writeln!(s, "#SBATCH --job-name={}", sh(name));
    let _ = writeln!(s, "#SBATCH --output={}", sh(log));
    if let Some(a) = array {
        let _ = writeln!(s, "#SBATCH --array={a}");
    }
    if let Some(p) = &opts.partition {
        let _ = writeln!(s, "#SBATCH --partition={}", sh(p));
    }
    if let Some(t) = &opts.time {
        let _ = writeln!(s, "#SBATCH --time={}", sh(t));
    }
    if let Some(c) = opts.cpus {
        let _ = writeln!(s, "#SBATCH --cpus-per-task={c}");
    }
    for a in &opts.sbatch_args {
        let _ = writeln!(s, "#SBATCH {a}");
    }
    s
}

/// The body of an array task: `command` (with `$TASK` set), retried once; `retried/TASK` after a
/// failed first attempt, `failed/TASK` after the second failure (both under `markers`).
fn retried(command: &str, markers: &Path) -> String {
    format!(
        r#"set -u
status=1
for attempt in 1 2; do
    if {command}; then status=0; break; fi
    echo "plenosim: task $TASK attempt $attempt failed" >&2
    mkdir -p {retried}
    date > {retried}/"$TASK"
done
if [ "$status" -ne 0 ]; then
    mkdir -p {failed}
    date > {failed}/"$TASK"
fi
exit "$status"
"#,
        retried = sh(markers.join("retried")),
        failed = sh(markers.join("failed")),
    )
}

/// Tasks of `expected` whose first attempt failed and whose retry succeeded (a `retried/TASK`
/// marker under `markers` and no `failed/TASK`).
fn retried_tasks(markers: &Path, expected: &[u32]) -> Vec<u32> {
    expected
        .iter()
        .copied()
        .filter(|t| {
            markers.join("retried").join(t.to_string()).is_file()
                && !markers.join("failed").join(t.to_string()).is_file()
        })
        .collect()
}

fn write_script(path: &Path, text: &str) -> anyhow::Result<()> {
    plenosim::fsutil::write_atomic(path, text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

/// Array ranges in sbatch's syntax: `1-3,5,7-8`.
fn array_spec(ids: &[u32]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < ids.len() {
        let mut j = i;
        while j + 1 < ids.len() && ids[j + 1] == ids[j] + 1 {
            j += 1;
        }
        parts.push(if i == j {
            ids[i].to_string()
        } else {
            format!("{}-{}", ids[i], ids[j])
        });
        i = j + 1;
    }
    parts.join(",")
}

/// `sbatch --parsable ARGS SCRIPT`, returning the job id.
fn sbatch(extra: &[String], script: &Path) -> anyhow::Result<String> {
    let out = Command::new("sbatch")
        .arg("--parsable")
        .args(extra)
        .arg(script)
        .output()
        .context("running sbatch (is Slurm installed and on PATH?)")?;
    if !out.status.success() {
        bail!(
            "sbatch {} failed: {}",
            script.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        bail!("sbatch {} printed no job id: {text:?}", script.display());
    }
    Ok(id)
}

/// The jobs of one submission: the array (if any) and the `afterok` job.
struct Submitted {
    array: Option<String>,
    last: String,
}

/// Submits the array (if `array` is given) and the final job after it.
fn submit(array: Option<&Path>, last: &Path) -> anyhow::Result<Submitted> {
    let array = array.map(|a| sbatch(&[], a)).transpose()?;
    let dep = match &array {
        Some(id) => vec![
            format!("--dependency=afterok:{id}"),
            "--kill-on-invalid-dep=yes".into(),
        ],
        None => vec![],
    };
    let last = sbatch(&dep, last)?;
    Ok(Submitted { array, last })
}

/// `JobState` per array task (and of a plain job, key 0) from `scontrol show job ID`.
fn job_states(id: &str) -> BTreeMap<u32, String> {
    let mut states = BTreeMap::new();
    let Ok(out) = Command::new("scontrol")
        .args(["show", "job", "-o", id])
        .output()
    else {
        return states;
    };
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let field = |name: &str| {
            line.split_whitespace()
                .find_map(|w| w.strip_prefix(name).map(str::to_string))
        };
        let task = field("ArrayTaskId=")
            .and_then(|t| t.parse().ok())
            .unwrap_or(0);
        if let Some(state) = field("JobState=") {
            states.insert(task, state);
        }
    }
    states
}

/// Jobs of `ids` still in the queue, with their states (`squeue`), or `None` if squeue failed
/// (e.g. the jobs have been purged).
fn queued(ids: &[&str]) -> Option<Vec<(String, String)>> {
    let out = Command::new("squeue")
        .args(["-h", "-o", "%i %T", "-j", &ids.join(",")])
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    Some(
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .filter_map(|l| {
                let (a, b) = l.split_once(' ')?;
                Some((a.to_string(), b.trim().to_string()))
            })
            .collect(),
    )
}

/// Polls `squeue` until the jobs of `sub` have left the queue (see [`wait_for`]).
fn wait(
    sub: &Submitted,
    units: u64,
    what: &str,
    done: &dyn Fn() -> u64,
) -> anyhow::Result<Duration> {
    let mut ids: Vec<String> = sub.array.iter().cloned().collect();
    ids.push(sub.last.clone());
    wait_for(&ids, units, what, done)
}

/// Polls `squeue` until the jobs `ids` have left the queue; `done` counts finished units for the
/// bar.
fn wait_for(
    ids: &[String],
    units: u64,
    what: &str,
    done: &dyn Fn() -> u64,
) -> anyhow::Result<Duration> {
    let started = Instant::now();
    let bar = ProgressBar::new(units);
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} {msg}")
            .expect("valid template"),
    );
    let ids: Vec<&str> = ids.iter().map(String::as_str).collect();
    loop {
        bar.set_position(done());
        let Some(q) = queued(&ids) else { break };
        if q.is_empty() {
            break;
        }
        let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
        for (_, state) in &q {
            *counts.entry(state.as_str()).or_default() += 1;
        }
        let summary: Vec<String> = counts
            .iter()
            .map(|(s, n)| format!("{n} {}", s.to_lowercase()))
            .collect();
        bar.set_message(format!("{what}; in queue: {}", summary.join(", ")));
        std::thread::sleep(Duration::from_millis(500));
    }
    bar.set_position(done());
    bar.finish_and_clear();
    Ok(started.elapsed())
}

/// Failed array tasks: `failed/TASK` markers and non-COMPLETED task states.
fn failed_tasks(array: Option<&str>, markers: &Path, expected: &[u32]) -> Vec<(u32, String)> {
    let states = array.map(job_states).unwrap_or_default();
    let mut out = Vec::new();
    for &t in expected {
        let marker = markers.join("failed").join(t.to_string()).is_file();
        match states.get(&t) {
            Some(s) if s != "COMPLETED" => out.push((t, s.clone())),
            _ if marker => out.push((t, "FAILED".into())),
            _ => {}
        }
    }
    out
}

fn print_dry_run(dir: &Path, array: Option<&Path>, last: &Path) {
    println!("dry run: scripts in {}; submit with", dir.display());
    match array {
        Some(a) => {
            println!("  jid=$(sbatch --parsable {})", sh(a));
            println!(
                "  sbatch --dependency=afterok:${{jid%%;*}} --kill-on-invalid-dep=yes {}",
                sh(last)
            );
        }
        None => println!("  sbatch {}", sh(last)),
    }
    println!("  (or: bash {})", sh(dir.join("submit.sh")));
}

/// `submit.sh`: the two sbatch calls, for submitting by hand.
fn submit_script(array: Option<&Path>, last: &Path) -> String {
    let mut s = String::from("#!/bin/bash\n# Written by plenosim: submits the array and the job after it.\nset -euo pipefail\n");
    match array {
        Some(a) => {
            let _ = writeln!(s, "jid=$(sbatch --parsable {})\njid=${{jid%%;*}}", sh(a));
            let _ = writeln!(
                s,
                "sbatch --parsable --dependency=afterok:$jid --kill-on-invalid-dep=yes {}",
                sh(last)
            );
            s.push_str("echo \"array $jid\"\n");
        }
        None => {
            let _ = writeln!(s, "sbatch --parsable {}", sh(last));
        }
    }
    s
}

/// The inputs hash of a shard's sidecar, if it is there.
fn sidecar_hash(exr: &Path) -> Option<String> {
    let text = std::fs::read(sidecar_path(exr)).ok()?;
    let v: serde_json::Value = serde_json::from_slice(&text).ok()?;
    Some(v.get("inputs_hash")?.as_str()?.to_string())
}

/// The `plenosim render` arguments of a render (absolute paths), without output and shard.
fn render_argv(r: &RenderArgs) -> anyhow::Result<Vec<String>> {
    let mut a = vec![
        "render".to_string(),
        "--camera".into(),
        abs(&r.camera)?.display().to_string(),
    ];
    if let Some(s) = &r.scene {
        a.extend(["--scene".into(), abs(s)?.display().to_string()]);
    }
    if r.white {
        a.push("--white".into());
    }
    if let Some(h) = &r.housing {
        a.extend(["--housing".into(), abs(h)?.display().to_string()]);
    }
    if r.dispersion {
        a.push("--dispersion".into());
    }
    let precision = match r.trace_precision() {
        crate::render::TracePrecision::F64 => "f64",
        crate::render::TracePrecision::F32 => "f32",
    };
    a.extend([
        "--spp".into(),
        r.spp().to_string(),
        "--seed".into(),
        r.seed.to_string(),
        "--trace-precision".into(),
        precision.into(),
        "--checkpoint-every-s".into(),
        r.checkpoint_every_s.to_string(),
    ]);
    Ok(a)
}

/// The executable the jobs run: `--plenosim-bin` (made absolute) or this one.
fn exe(opts: &SlurmOptions) -> anyhow::Result<String> {
    let path = match &opts.plenosim_bin {
        Some(p) => abs(p)?,
        None => std::env::current_exe().context("the plenosim executable's path")?,
    };
    Ok(path.display().to_string())
}

/// Clears a previous run's task markers (their tasks run again).
fn clear_markers(markers: &Path) {
    for m in ["failed", "retried"] {
        let _ = std::fs::remove_dir_all(markers.join(m));
    }
}

/// `plenosim slurm render`.
fn render(args: SlurmRenderArgs) -> anyhow::Result<()> {
    let r = &args.render;
    let n = args.shards;
    if n == 0 {
        bail!("--shards must be ≥ 1");
    }
    if r.shard.is_some() {
        bail!("--shard is set per task by `plenosim slurm render`; give --shards N instead");
    }
    if r.tolerance.tolerance_px.is_some() || r.microlens.is_some() {
        bail!("--tolerance-px and --microlens are not passed to the shards yet: plan with `plenosim render --tolerance-px` and give its choices (--spp, --trace-precision, ...) here");
    }
    let out = abs(&r.output)?;
    // Load shard 1 as its task will (every input read and checked, outputs writable) before
    // anything is submitted; its inputs hash tells finished shards from stale ones.
    let scene = match (&r.scene, r.white) {
        (_, true) => SceneChoice::White,
        (Some(s), false) => SceneChoice::File(s.clone()),
        (None, false) => bail!("--scene is required unless --white is given"),
    };
    let probe = JobSettings {
        housing: r.housing.clone(),
        spp: r.spp(),
        seed: r.seed,
        dispersion: r.dispersion,
        trace_precision: r.trace_precision().into(),
        output: Some(out.clone()),
        checkpoint_interval_s: Some(r.checkpoint_every_s),
        resume: true,
        shard: Some(Shard::new(1, n)?),
        ..JobSettings::new(&r.camera, scene)
    };
    let hash = Job::load(&probe)?
        .inputs_hash()
        .map(str::to_string)
        .unwrap_or_default();
    let shard_files: Vec<PathBuf> = (1..=n)
        .map(|k| Shard { index: k, count: n }.output_path(&out))
        .collect();
    if out.is_file() && sidecar_hash(&out).as_deref() == Some(hash.as_str()) {
        println!(
            "{} is complete (same inputs hash): nothing to submit",
            out.display()
        );
        return Ok(());
    }
    let todo: Vec<u32> = (1..=n)
        .filter(|&k| {
            let f = &shard_files[k as usize - 1];
            !(f.is_file() && sidecar_hash(f).as_deref() == Some(hash.as_str()))
        })
        .collect();

    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "render".into());
    let dir = out.with_file_name(format!("{stem}.slurm"));
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    // A rerun starts with a clean slate of failure markers (their tasks run again).
    clear_markers(&dir);
    let exe = exe(&args.slurm)?;
    let mut argv = vec![exe.clone()];
    argv.extend(render_argv(r)?);
    argv.extend(["-o".into(), out.display().to_string()]);
    let threads = "${SLURM_CPUS_PER_TASK:+--threads $SLURM_CPUS_PER_TASK}";

    let render_script = dir.join("render.sbatch");
    let array = (!todo.is_empty()).then(|| array_spec(&todo));
    let mut text = header(
        &format!("plenosim-render-{stem}"),
        &logs.join("render-%a.log"),
        &args.slurm,
        array.as_deref(),
    );
    let _ = writeln!(
        text,
        "# Written by `plenosim slurm render`: task K renders shard K/{n} of {} (retried once from its checkpoint).\nTASK=$SLURM_ARRAY_TASK_ID",
        out.display()
    );
    text.push_str(&retried(
        &format!(
            "{} --shard \"$TASK/{n}\" --resume --quiet {threads}",
            sh_join(&argv)
        ),
        &dir,
    ));
    write_script(&render_script, &text)?;

    let merge_script = dir.join("merge.sbatch");
    let mut text = header(
        &format!("plenosim-merge-{stem}"),
        &logs.join("merge.log"),
        &SlurmOptions {
            cpus: None,
            ..args.slurm.clone()
        },
        None,
    );
    let _ = writeln!(
        text,
        "# Written by `plenosim slurm render`: joins the {n} shards (after every task succeeded).\nset -eu"
    );
    let mut merge_argv = vec![exe, "merge".into(), "-o".into(), out.display().to_string()];
    merge_argv.extend(shard_files.iter().map(|f| f.display().to_string()));
    let _ = writeln!(text, "{}", sh_join(&merge_argv));
    write_script(&merge_script, &text)?;
    let array_path = array.as_ref().map(|_| render_script.as_path());
    write_script(
        &dir.join("submit.sh"),
        &submit_script(array_path, &merge_script),
    )?;

    println!(
        "{n} shards of {}: {} to render{}",
        out.display(),
        todo.len(),
        if todo.len() < n as usize {
            format!(" ({} finished earlier, kept)", n as usize - todo.len())
        } else {
            String::new()
        }
    );
    if args.slurm.dry_run {
        print_dry_run(&dir, array_path, &merge_script);
        return Ok(());
    }
    let sub = submit(array_path, &merge_script)?;
    match &sub.array {
        Some(a) => println!(
            "submitted render array {a} (tasks {}), merge {} (afterok:{a})",
            array.as_deref().unwrap_or(""),
            sub.last
        ),
        None => println!("submitted merge {}", sub.last),
    }
    if args.slurm.no_wait {
        println!("not waiting; logs in {}", logs.display());
        return Ok(());
    }
    let all = n as u64;
    let count = || {
        shard_files
            .iter()
            .filter(|f| f.is_file() && sidecar_hash(f).as_deref() == Some(hash.as_str()))
            .count() as u64
    };
    let waited = wait(&sub, all, "shards rendered", &count)?;
    for k in retried_tasks(&dir, &todo) {
        println!(
            "retried   shard {k}/{n}: its first attempt failed, the retry succeeded (log {})",
            logs.join(format!("render-{k}.log")).display()
        );
    }
    let failed = failed_tasks(sub.array.as_deref(), &dir, &todo);
    if !failed.is_empty() {
        let names: Vec<String> = failed
            .iter()
            .map(|(k, s)| {
                format!(
                    "shard {k}/{n} {s} (log {})",
                    logs.join(format!("render-{k}.log")).display()
                )
            })
            .collect();
        bail!(
            "{} of {} tasks failed twice: {}; the merge was cancelled. Fix the cause and rerun the same command: finished shards are kept, the others resume from their checkpoints",
            failed.len(),
            todo.len(),
            names.join("; ")
        );
    }
    if !(out.is_file() && sidecar_hash(&out).as_deref() == Some(hash.as_str())) {
        let state = job_states(&sub.last).remove(&0).unwrap_or("unknown".into());
        bail!(
            "the merge job {} ended {state} without writing {} (log {})",
            sub.last,
            out.display(),
            logs.join("merge.log").display()
        );
    }
    println!(
        "wrote {} from {n} shards in {:.1} s on the cluster (merge log {})",
        out.display(),
        waited.as_secs_f64(),
        logs.join("merge.log").display()
    );
    Ok(())
}

/// Submits `scripts` in order, each after the one before (`afterok`, `--kill-on-invalid-dep=yes`);
/// returns their job ids.
fn submit_chain(scripts: &[&Path]) -> anyhow::Result<Vec<String>> {
    let mut ids: Vec<String> = Vec::new();
    for script in scripts {
        let dep = match ids.last() {
            Some(id) => vec![
                format!("--dependency=afterok:{id}"),
                "--kill-on-invalid-dep=yes".into(),
            ],
            None => vec![],
        };
        ids.push(sbatch(&dep, script)?);
    }
    Ok(ids)
}

/// `submit.sh` for a chain of jobs, each after the one before.
fn submit_chain_script(scripts: &[&Path]) -> String {
    let mut s = String::from(
        "#!/bin/bash\n# Written by plenosim: submits the jobs, each after the one before.\nset -euo pipefail\ndep=()\n",
    );
    for script in scripts {
        let _ = writeln!(
            s,
            "jid=$(sbatch --parsable \"${{dep[@]}}\" {})\njid=${{jid%%;*}}\necho \"{} $jid\"\ndep=(--dependency=afterok:$jid --kill-on-invalid-dep=yes)",
            sh(script),
            script.file_name().unwrap_or_default().to_string_lossy()
        );
    }
    s
}

/// `plenosim reproduce --slurm`: the measurement images as one array (a task per setup × image:
/// the white image and the star at each target distance, `reproduce --image SETUP:K`, into the
/// shared cache); after it one task per setup (`reproduce --setup NAME`: Experiment I, the
/// measurement from the cached images, the setup's studies); after those the whole run (everything
/// from the cache; REPORT.md). Images already cached, and every image of a setup whose
/// measurement is cached, are not submitted again.
pub fn reproduce(
    opts: &SlurmOptions,
    run: &plenosim::experiments::reproduce::ReproduceOptions,
    scale_flag: &str,
    setups: &[String],
    passthrough: &[String],
    out: &Path,
) -> anyhow::Result<()> {
    use plenosim::experiments::reproduce::{measurement_images, pending_images};
    if setups.is_empty() {
        bail!("no setups selected");
    }
    let out = abs(out)?;
    let dir = out.join("slurm");
    let logs = dir.join("logs");
    let (image_markers, setup_markers) = (dir.join("images"), dir.join("setups"));
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    clear_markers(&image_markers);
    clear_markers(&setup_markers);
    let exe = exe(opts)?;
    let mut base = vec![exe, "reproduce".into(), scale_flag.into()];
    base.extend(passthrough.iter().cloned());
    base.extend(["--out".into(), out.display().to_string()]);

    // Array tasks 1… over every setup × image (stable numbers); only the pending ones submitted.
    let per_setup = measurement_images(run);
    let mut images: Vec<(String, usize)> = Vec::new();
    let mut image_todo = Vec::new();
    for s in setups {
        let pending = pending_images(run, s).with_context(|| format!("setup {s}"))?;
        for k in 0..per_setup {
            images.push((s.clone(), k));
            if pending.contains(&k) {
                image_todo.push(images.len() as u32);
            }
        }
    }
    let images_script = dir.join("images.sbatch");
    let image_array = (!image_todo.is_empty()).then(|| array_spec(&image_todo));
    if let Some(array) = &image_array {
        let mut text = header(
            "plenosim-reproduce-image",
            &logs.join("image-%a.log"),
            opts,
            Some(array.as_str()),
        );
        let names: Vec<String> = images.iter().map(|(s, _)| sh(s)).collect();
        let ks: Vec<String> = images.iter().map(|(_, k)| k.to_string()).collect();
        let _ = writeln!(
            text,
            "# Written by `plenosim reproduce --slurm`: task T renders image IMAGES[T] of setup SETUPS[T] (0 = white, K = the star at the K-th distance) into the shared cache; retried once.\nSETUPS=(\"\" {})\nIMAGES=(\"\" {})\nTASK=$SLURM_ARRAY_TASK_ID",
            names.join(" "),
            ks.join(" ")
        );
        text.push_str(&retried(
            &format!(
                "{} --image \"${{SETUPS[$TASK]}}:${{IMAGES[$TASK]}}\" > /dev/null",
                sh_join(&base)
            ),
            &image_markers,
        ));
        write_script(&images_script, &text)?;
    }

    let setup_tasks: Vec<u32> = (1..=setups.len() as u32).collect();
    let setups_script = dir.join("setups.sbatch");
    let mut text = header(
        "plenosim-reproduce-setup",
        &logs.join("setup-%a.log"),
        opts,
        Some(array_spec(&setup_tasks).as_str()),
    );
    let names: Vec<String> = setups.iter().map(sh).collect();
    let _ = writeln!(
        text,
        "# Written by `plenosim reproduce --slurm`: task K measures setup K from its cached images, with its Experiment I and studies (into the shared cache; retried once, resuming from it).\nSETUPS=(\"\" {})\nTASK=$SLURM_ARRAY_TASK_ID",
        names.join(" ")
    );
    text.push_str(&retried(
        &format!(
            "{} --no-fpc --setup \"${{SETUPS[$TASK]}}\" > /dev/null",
            sh_join(&base)
        ),
        &setup_markers,
    ));
    write_script(&setups_script, &text)?;

    let report_script = dir.join("report.sbatch");
    let mut text = header(
        "plenosim-reproduce-report",
        &logs.join("report.log"),
        opts,
        None,
    );
    text.push_str("# Written by `plenosim reproduce --slurm`: the whole run after every setup's task (loads them from the cache, writes REPORT.md).\nset -eu\n");
    let mut all = base.clone();
    for s in setups {
        all.extend(["--setup".into(), s.clone()]);
    }
    let _ = writeln!(text, "{}", sh_join(&all));
    write_script(&report_script, &text)?;
    let mut chain: Vec<&Path> = Vec::new();
    if image_array.is_some() {
        chain.push(&images_script);
    }
    chain.push(&setups_script);
    chain.push(&report_script);
    write_script(&dir.join("submit.sh"), &submit_chain_script(&chain))?;
    println!(
        "reproduce {scale_flag} on Slurm: {} image task(s) of {} ({} setup(s) × {per_setup}: white + {} distances{}), then {} setup task(s) ({}), then the report",
        image_todo.len(),
        images.len(),
        setups.len(),
        per_setup - 1,
        if image_todo.len() < images.len() {
            format!("; {} cached earlier", images.len() - image_todo.len())
        } else {
            String::new()
        },
        setups.len(),
        setups.join(", ")
    );
    if opts.dry_run {
        println!("dry run: scripts in {}; submit with", dir.display());
        println!("  bash {}", sh(dir.join("submit.sh")));
        return Ok(());
    }
    let ids = submit_chain(&chain)?;
    let (image_id, setup_id, report_id) = match ids.as_slice() {
        [i, s, r] => (Some(i.clone()), s.clone(), r.clone()),
        [s, r] => (None, s.clone(), r.clone()),
        _ => unreachable!("two or three jobs submitted"),
    };
    println!(
        "submitted {}setup array {setup_id} (tasks {}), report {report_id}, each after the one before",
        image_id
            .as_ref()
            .map(|i| format!(
                "image array {i} (tasks {}), ",
                image_array.as_deref().unwrap_or("")
            ))
            .unwrap_or_default(),
        array_spec(&setup_tasks)
    );
    if opts.no_wait {
        println!("not waiting; logs in {}", logs.display());
        return Ok(());
    }
    let report = out.join("REPORT.md");
    let before = std::fs::metadata(&report).and_then(|m| m.modified()).ok();
    let completed = |id: Option<&str>| {
        id.map(job_states)
            .unwrap_or_default()
            .values()
            .filter(|s| s.as_str() == "COMPLETED")
            .count() as u64
    };
    let states = || completed(image_id.as_deref()) + completed(Some(setup_id.as_str()));
    let units = (image_todo.len() + setups.len()) as u64;
    let waited = wait_for(&ids, units, "tasks done", &states)?;
    let image_name = |t: u32| {
        let (s, k) = &images[t as usize - 1];
        if *k == 0 {
            format!("image {s}:0 (white)")
        } else {
            format!("image {s}:{k} (star {k}/{})", per_setup - 1)
        }
    };
    for t in retried_tasks(&image_markers, &image_todo) {
        println!(
            "retried   {}: its first attempt failed, the retry succeeded (log {})",
            image_name(t),
            logs.join(format!("image-{t}.log")).display()
        );
    }
    for t in retried_tasks(&setup_markers, &setup_tasks) {
        println!(
            "retried   setup {}: its first attempt failed, the retry succeeded (log {})",
            setups[t as usize - 1],
            logs.join(format!("setup-{t}.log")).display()
        );
    }
    let mut failed: Vec<String> = failed_tasks(image_id.as_deref(), &image_markers, &image_todo)
        .into_iter()
        .map(|(t, st)| {
            format!(
                "{} {st} (log {})",
                image_name(t),
                logs.join(format!("image-{t}.log")).display()
            )
        })
        .collect();
    if failed.is_empty() {
        failed = failed_tasks(Some(setup_id.as_str()), &setup_markers, &setup_tasks)
            .into_iter()
            .map(|(t, st)| {
                format!(
                    "setup {} {st} (log {})",
                    setups[t as usize - 1],
                    logs.join(format!("setup-{t}.log")).display()
                )
            })
            .collect();
    }
    if !failed.is_empty() {
        bail!(
            "{} task(s) failed twice: {}; the jobs after them were cancelled. Rerun the same command: finished images and setups load from the cache",
            failed.len(),
            failed.join("; ")
        );
    }
    let after = std::fs::metadata(&report).and_then(|m| m.modified()).ok();
    let state = job_states(&report_id)
        .remove(&0)
        .unwrap_or("unknown".into());
    if after.is_none() || after == before || state != "COMPLETED" {
        bail!(
            "the report job {report_id} ended {state} without a new {} (log {})",
            report.display(),
            logs.join("report.log").display()
        );
    }
    println!(
        "report    {} ({:.1} s on the cluster; summary in {})",
        report.display(),
        waited.as_secs_f64(),
        logs.join("report.log").display()
    );
    Ok(())
}
