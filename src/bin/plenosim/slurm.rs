//! `plenosim slurm render` and `plenosim reproduce --slurm`: the work as Slurm jobs.
//!
//! plenosim uses Slurm as it is, through `sbatch`, `squeue` and `scontrol` (nothing of Slurm is
//! linked; the library does not know about it). Each command writes its batch scripts into a
//! directory (`OUT.slurm/` beside a render's output, `DIR/slurm/` for reproduce) and, unless
//! `--dry-run`, submits:
//! - a **job array** (one task per shard of the render, `render --shard K/N --resume`; or one task
//!   per setup of reproduce, `reproduce --setup NAME`, which fills the shared cache). A task that
//!   fails is retried once in place (from its checkpoint or the cache); a task that fails twice
//!   leaves `failed/TASK` and exits non-zero;
//! - an **`afterok`** job on the array (`merge` of the shards, or the whole `reproduce` that
//!   then loads every setup from the cache and writes REPORT.md), with `--kill-on-invalid-dep=yes`
//!   so a failed task cancels it instead of leaving it pending forever.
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

/// The body of an array task: `command` (with `$TASK` set), retried once, `failed/TASK` after
/// the second failure.
fn retried(command: &str, failed_dir: &Path) -> String {
    format!(
        r#"set -u
status=1
for attempt in 1 2; do
    if {command}; then status=0; break; fi
    echo "plenosim: task $TASK attempt $attempt failed" >&2
done
if [ "$status" -ne 0 ]; then
    mkdir -p {failed}
    date > {failed}/"$TASK"
fi
exit "$status"
"#,
        failed = sh(failed_dir)
    )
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

/// Polls `squeue` until the jobs have left the queue; `done` counts finished units for the bar.
fn wait(
    sub: &Submitted,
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
    let mut ids: Vec<&str> = sub.array.iter().map(String::as_str).collect();
    ids.push(&sub.last);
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
fn failed_tasks(array: Option<&str>, failed_dir: &Path, expected: &[u32]) -> Vec<(u32, String)> {
    let states = array.map(job_states).unwrap_or_default();
    let mut out = Vec::new();
    for &t in expected {
        let marker = failed_dir.join(t.to_string()).is_file();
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

fn exe() -> anyhow::Result<String> {
    Ok(std::env::current_exe()
        .context("the plenosim executable's path")?
        .display()
        .to_string())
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
    let failed_dir = dir.join("failed");
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    // A rerun starts with a clean slate of failure markers (their tasks run again).
    let _ = std::fs::remove_dir_all(&failed_dir);
    let exe = exe()?;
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
        &failed_dir,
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
    let failed = failed_tasks(sub.array.as_deref(), &failed_dir, &todo);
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

/// `plenosim reproduce --slurm`: one array task per setup (`reproduce … --setup NAME`, filling the
/// cache), then the whole run after them (everything from the cache; REPORT.md).
pub fn reproduce(
    opts: &SlurmOptions,
    scale_flag: &str,
    setups: &[String],
    passthrough: &[String],
    out: &Path,
) -> anyhow::Result<()> {
    if setups.is_empty() {
        bail!("no setups selected");
    }
    let out = abs(out)?;
    let dir = out.join("slurm");
    let logs = dir.join("logs");
    let failed_dir = dir.join("failed");
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    let _ = std::fs::remove_dir_all(&failed_dir);
    let exe = exe()?;
    let mut base = vec![exe, "reproduce".into(), scale_flag.into()];
    base.extend(passthrough.iter().cloned());
    base.extend(["--out".into(), out.display().to_string()]);

    let tasks: Vec<u32> = (1..=setups.len() as u32).collect();
    let array = array_spec(&tasks);
    let setups_script = dir.join("setups.sbatch");
    let mut text = header(
        "plenosim-reproduce-setup",
        &logs.join("setup-%a.log"),
        opts,
        Some(&array),
    );
    let names: Vec<String> = setups.iter().map(sh).collect();
    let _ = writeln!(
        text,
        "# Written by `plenosim reproduce --slurm`: task K measures setup K (into the shared cache; retried once, resuming from it).\nSETUPS=(\"\" {})\nTASK=$SLURM_ARRAY_TASK_ID",
        names.join(" ")
    );
    text.push_str(&retried(
        &format!(
            "{} --no-fpc --setup \"${{SETUPS[$TASK]}}\" > /dev/null",
            sh_join(&base)
        ),
        &failed_dir,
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
    write_script(
        &dir.join("submit.sh"),
        &submit_script(Some(&setups_script), &report_script),
    )?;
    println!(
        "reproduce {scale_flag} on Slurm: {} setup task(s) ({}), then the report",
        setups.len(),
        setups.join(", ")
    );
    if opts.dry_run {
        print_dry_run(&dir, Some(&setups_script), &report_script);
        return Ok(());
    }
    let sub = submit(Some(&setups_script), &report_script)?;
    println!(
        "submitted setup array {} (tasks {array}), report {} (afterok:{})",
        sub.array.as_deref().unwrap_or(""),
        sub.last,
        sub.array.as_deref().unwrap_or("")
    );
    if opts.no_wait {
        println!("not waiting; logs in {}", logs.display());
        return Ok(());
    }
    let report = out.join("REPORT.md");
    let before = std::fs::metadata(&report).and_then(|m| m.modified()).ok();
    let states = || {
        sub.array
            .as_deref()
            .map(job_states)
            .unwrap_or_default()
            .values()
            .filter(|s| s.as_str() == "COMPLETED")
            .count() as u64
    };
    let waited = wait(&sub, setups.len() as u64, "setups measured", &states)?;
    let failed = failed_tasks(sub.array.as_deref(), &failed_dir, &tasks);
    if !failed.is_empty() {
        let names: Vec<String> = failed
            .iter()
            .map(|(k, s)| {
                format!(
                    "setup {} {s} (log {})",
                    setups[*k as usize - 1],
                    logs.join(format!("setup-{k}.log")).display()
                )
            })
            .collect();
        bail!(
            "{} of {} setup tasks failed twice: {}; the report job was cancelled. Rerun the same command: finished setups load from the cache",
            failed.len(),
            setups.len(),
            names.join("; ")
        );
    }
    let after = std::fs::metadata(&report).and_then(|m| m.modified()).ok();
    let state = job_states(&sub.last).remove(&0).unwrap_or("unknown".into());
    if after.is_none() || after == before || state != "COMPLETED" {
        bail!(
            "the report job {} ended {state} without a new {} (log {})",
            sub.last,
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
